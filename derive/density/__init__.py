"""The density ``xi(t)`` of contact directions, eq. (17a), and its harmonics.

Eq. (17a) requires ``xi(t) >= 0`` and ``int_0^{2pi} xi dt = 1``.  The averages
``<f> = int f xi dt`` of eqs. (29)-(31) only see a finite part of xi: their
integrands are even trigonometric polynomials of degree <= 6, so by
orthogonality only the harmonics ``a_m, b_m`` of xi with even ``m <= 6``
contribute (odd harmonics and harmonics above 6 never do, whatever xi is).

Harmonic convention (fixed; the one of ``grainmech.derive.average`` / ``grainmech.derive.tensors``)::

    xi(t) = (1/2pi) [A0 + sum_{m>=1} (a_m cos m t + b_m sin m t)]
    A0  = int_0^{2pi} xi dt                 (1 when xi is normalised)
    a_m = 2 int_0^{2pi} xi cos(m t) dt,     b_m = 2 int_0^{2pi} xi sin(m t) dt.

``grainmech.derive.tensors.closed_forms(density.harmonics().coeffs)`` gives the closed
forms of (29)-(31) for the density; they assume ``A0 = 1`` (use
:func:`normalized` first).

Sources of a density:

* :func:`isotropic` -- ``xi = 1/(2 pi)``;
* :func:`fourier` -- ``xi = (1/2pi)[1 + sum a_m cos mt + b_m sin mt]`` from numbers;
* :func:`parse_density` -- user text, parsed SAFELY: the text is parsed with
  :mod:`ast` and the tree is walked against a whitelist (numbers, names,
  ``+ - * / **``, unary ``+ -``, calls of ``sin cos tan exp log sqrt abs cosh
  sinh tanh besseli``); the sympy expression is built node by node, the text
  is never ``eval``-ed nor ``sympify``-ed.  ``t`` is the angle, ``pi`` is pi,
  and EVERY other identifier is a real free parameter -- in particular ``e``
  is a parameter (an eccentricity, say), NOT Euler's number (write
  ``exp(1)`` for that), and ``E``, ``I`` are parameters too.  Float literals
  are read as the exact decimal rationals they print as (``0.3`` -> 3/10).

Harmonics (:meth:`Density.harmonics`) are EXACT (sympy expressions in the
parameters, ``method="exact"``, ``error_bound=0``) for

(a) trigonometric polynomials, with any symbolic coefficients and phases
    (``(1 + e*cos(2*(t - t0)))/(2*pi)``): every ``cos(k t + c)``/``sin(k t + c)``
    is written as ``(z^k e^{ic} +- z^{-k} e^{-ic})/2(i)`` with ``z = e^{it}``
    and the Laurent polynomial in ``z`` is multiplied out; ``int z^j dt = 2 pi
    delta_j0`` reads the harmonics off.  No ``sympy.integrate``.
(b) von Mises-type densities ``P(t) C exp(B cos(k t + c))`` (any ``k``, ``P`` a
    trigonometric polynomial, e.g. the normalised
    ``exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))``), by the
    Jacobi-Anger expansion ``exp(B cos th) = sum_n I_n(B) e^{i n th}``; for
    ``P = 1`` this is ``int exp(B cos(k(t - t0))) cos(j t) dt = 2 pi I_{j/k}(B)
    cos(j t0)`` when ``k | j``, 0 otherwise (sin: ``sin(j t0)``).

The exact reduction has a size budget (:data:`MAX_WORK` term products,
harmonics up to :data:`MAX_DEGREE`) so that hostile input such as
``((1 + cos(t))**64)**64`` costs at most a couple of seconds before it falls
back to the numeric path.

Anything else is NUMERIC (``method="numeric"``) when it has no free
parameters: the trapezoid rule on ``N`` equispaced points (exponentially
convergent for smooth periodic integrands), ``N`` doubled from 64 until the
``N`` and ``N/2`` estimates (the latter uses every other sample) agree to
``1e-13`` relative, at most ``2**20``.  ``error_bound`` is that difference:
it bounds the error of the ``N/2`` estimate and, for geometric convergence,
over-estimates the error of the returned ``N`` estimate.  A non-reducible
density WITH free parameters has no exact harmonics: :meth:`harmonics`
raises ValueError and :meth:`harmonics_numeric` needs parameter values.

Huge concentrations (``kappa`` up to 1e4 and beyond) never overflow: every
``besseli(nu, x)`` is evaluated as ``exp(|x|) ive(nu, x)`` with the
exponentials combined symbolically before numpy sees them, and
:func:`von_mises_harmonics` gives the ratios ``I_j(k)/I_0(k)`` as
``ive(j, k)/ive(0, k)``.
"""

from __future__ import annotations

from grainmech.derive.density.checks import (pretty, check_integrable, check_nonnegative, check_normalisation,  # noqa: F401
                                             nonnegativity_condition, normalized)
from grainmech.derive.density.model import Density, Harmonics, fourier, isotropic  # noqa: F401
from grainmech.derive.density.parser import FUNCTIONS, MAX_EXPONENT, MAX_TEXT, parse_density  # noqa: F401
from grainmech.derive.density.symbols import harmonic_symbol, t  # noqa: F401
from grainmech.derive.numerics import (IVE_ASYMPTOTIC_FROM, N_MAX, N_START, NUMERIC_RTOL, ive,  # noqa: F401
                                       von_mises_harmonics)
