"""From tensors to material constants (Section 4.2-4.3): exact rotation averages (Voigt, Reuss, Hill) and the least-squares inversion to grain-pair constants, in 2-D and 3-D."""
