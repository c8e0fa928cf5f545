"""Jammed periodic packings: the tridisperse disk assemblies of Section 4.2 (:func:`tridisperse`)
and polydisperse sphere assemblies in a cubic cell (:func:`spheres`, the same protocol in 3-D;
radii from a given discrete distribution, by default Section 4.2's sizes as spheres).

"52% of grains have a radius of 19 um, 26% have a radius of 22 um, and 22% have
[28 um]" (Section 4.2), periodic unit cells, mechanically stable.  The paper
does not say how its packings were made; here (conventions, 'Assemblies of
Section 4'):

* Soft disks with a harmonic repulsion of uniform stiffness ``k``: a contact
  of overlap ``delta = R_a + R_b - |l| > 0`` pushes the two grains apart with
  ``f = k delta`` along ``n`` (the normal law of eq. (19) with a uniform
  ``K_n``), energy ``U = sum k delta^2 / 2``.
* Random centres in a square periodic cell at packing fraction 0.88 (above
  jamming), quenched by L-BFGS energy minimisation (Nocedal & Wright 2006,
  Alg. 7.4; a line search that trusts the gradient where the energy is below
  its round-off).  Then, instead of stages of decompression and relaxation,
  one L-BFGS minimisation of the enthalpy ``U + P A`` over the positions and
  the cell size (the fixed-pressure protocol of jamming studies, e.g.
  Dagois-Bohy et al. 2012, PRL 109 095703): the cell grows to the pressure
  ``P`` that gives a mean overlap ``<delta / (R_a + R_b)>`` near ``overlap``
  (default 1e-4, "just above jamming"; ``P`` is rescaled and the minimisation
  repeated until the overlap is within a factor 1.25).  The last state is
  relaxed in the fixed cell until the net force on every grain is below
  ``tol`` times the mean contact force: Newton steps on the sparse stiffness
  (``splu``) once the contact network has settled, L-BFGS in between
  (``solver="preconditioned"``: L-BFGS preconditioned with the factorised
  Gauss-Newton contact stiffness instead); a finish that leaves the overlap window
  goes back to the pressure stage (at most ``jammed.FINISH_ROUNDS`` rounds).  Method and measured speed:
  docs/packing.md.
* With ``phi_target``: the quench at max(0.88, phi_target), an affine
  decompression to ``phi_target`` and the same fixed-cell relaxation.
* ``protocol="ladder"`` (an option; the default ``"direct"`` keeps every
  packing as it was): the pressure search down from the quench's virial
  pressure in stages of x0.1, each relaxed to a residual of 1e-2, then the
  same last relaxation and finish (docs/packing.md).
* ``quench_tol=`` (an option; None keeps ``jammed.QUENCH_TOL``, 1e-2): the residual at
  which the quench stops; 0.1 measured 1.3-1.5x fewer iterations in 3-D at overlap
  1e-2, 1.1-1.2x at 1e-4, none in 2-D (docs/packing.md, "The quench tolerance").
* Vectorised: forces by ``np.bincount`` over a ``cKDTree`` (periodic box)
  neighbour list that is rebuilt only when a pair outside it could touch.
  No Python loop over grains or contacts; no BLAS calls on the hot path.
  ``kernel="numba"`` (optional extra ``grainmech[fast-packing]``): the same steps in
  compiled loops (``kernels``: force pass, cell list, L-BFGS recursion), other
  round-off and so other packings of the same statistics; the default ``"numpy"``
  keeps every packing as it was.

Modules: ``sizes`` (Section 4.2's radii and fractions, the one source of truth:
``TRIDISPERSE_RADII``, ``TRIDISPERSE_FRACTIONS``, :func:`tridisperse_counts`, :func:`size_counts`), ``soft``
(neighbour list, forces, stiffness), ``kernels`` (the optional compiled loops), ``relax`` (minimisers),
``precondition``, ``jammed`` (the protocol, :func:`tridisperse`, :func:`spheres`), ``diagnostics``
(:func:`packing_diagnostics`).

Reproducible: the same ``(n_grains, seed)`` gives bit-identical arrays
(``numpy.random.Generator(PCG64(seed))``, deterministic arithmetic).
"""

from __future__ import annotations

from grainmech.runtime.packing.diagnostics import JamReport, packing_diagnostics
from grainmech.runtime.packing.jammed import box_side, spheres, tridisperse
from grainmech.runtime.packing.sizes import TRIDISPERSE_FRACTIONS, TRIDISPERSE_RADII, size_counts, tridisperse_counts
from grainmech.runtime.packing.soft import Soft

__all__ = ["JamReport", "TRIDISPERSE_FRACTIONS", "TRIDISPERSE_RADII", "packing_diagnostics", "size_counts",
           "spheres", "tridisperse", "tridisperse_counts"]
