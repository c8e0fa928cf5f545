"""Plane waves in a 2-D Cosserat (micropolar) continuum: the dynamical matrix whose eigenvalues are omega^2.

Unknowns: the displacement ``u = (u1, u2)`` and the micro-rotation ``phi`` (about e3, positive
counter-clockwise like the grains' rotation ``w`` of the discrete model).  Energy density::

    W = 1/2 e.C.e + r F.e + 1/2 kappa r^2 + 1/2 phi_,i B_ij phi_,j,
    e = sym(grad u) as (e11, e22, 2 e12),   r = omega - phi,   omega = 1/2 (u2,1 - u1,2),

with ``C`` [3, 3] on the strain (the conventions' C^M form), ``F = (F11, F22, F12)`` the coupling
of the relative rotation ``r`` with the strain (``F.e = F11 e11 + F22 e22 + 2 F12 e12``), ``kappa``
the rotational (cut-off) stiffness and ``B`` [2, 2] the curvature stiffness.  It is the most general
quadratic energy of ``(e, r, grad phi)`` without the couplings odd under ``x -> -x`` (``e`` with
``grad phi`` and ``r`` with ``grad phi``, absent in centrosymmetric media); ``[[C, F], [F^T, kappa]]``
is the 4x4 Cosserat tensor on the non-symmetric relative deformation ``grad u - phi eps`` written in
its symmetric and skew parts.  ``W`` depends on ``grad u`` and ``phi`` only through ``e`` and
``omega - phi``: a rigid rotation with ``phi = omega`` costs nothing.  Kinetic energy
``1/2 rho |u_t|^2 + 1/2 rho j phi_t^2`` (``rho j`` the rotary inertia per volume).

Plane wave ``u = a exp(i(k.x - omega t))``, ``phi = b exp(i(k.x - omega t))``; with ``b = i b'``
(the rotation a quarter period behind the displacement, as ``psi = i psi'`` of the micromorphic
model) every term is real: ``e = i (a1 k1, a2 k2, a1 k2 + a2 k1)``, ``r = i ((a2 k1 - a1 k2)/2 - b')``,
``phi_,i = -k_i b'``.  ``K(k)`` is the Hessian of the plane-wave energy in ``(a1, a2, b')``, ``M =
rho diag(1, 1, j)``, and the generated function returns ``M^-1/2 K(k) M^-1/2`` (real symmetric).

Units: C, F, kappa in GPa (kN/mm^2), B in kN, k in 1/mm, ``rho`` in kg/m^3, ``j`` in mm^2; the unit
``kN s^2/mm^4 = 1e15 kg/m^3`` makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.

The module is printed by :mod:`grainmech.derive.codegen`'s printer and rendered with the template
``templates/dispersion.tmpl.py`` (that of :mod:`grainmech.derive.continuum`): the wrapper takes
``C_M`` [..., 3, 3] and ``B`` [..., 2, 2] (symmetrised), ``F`` [..., 3], ``k`` [..., 2].
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

#: kN s^2/mm^4 in kg/m^3: omega^2 = UNIT * stiffness / rho.
UNIT = sp.Integer(10) ** 15
TEMPLATE = "dispersion.tmpl.py"
MODULE = "cosserat_2d"
#: the one function of the module
FUNCTION = "cosserat"

k1, k2 = sp.symbols("k1 k2", real=True)
rho = sp.Symbol("rho", positive=True)
j = sp.Symbol("j", positive=True)
kappa = sp.Symbol("kappa", real=True)
a = sp.symbols("a1 a2", real=True)
bp = sp.Symbol("bp", real=True)      # b' of b = i b'


def symmetric_symbols(prefix: str, n: int) -> tuple[sp.Matrix, list[tuple[sp.Symbol, int, int]]]:
    """A symmetric n x n matrix of symbols ``prefix_ij`` (i <= j, 1-based) and the list ``(symbol, i, j)``."""
    M = sp.zeros(n, n)
    entries = []
    for r in range(n):
        for c in range(r, n):
            s = sp.Symbol(f"{prefix}_{r + 1}{c + 1}", real=True)
            M[r, c] = M[c, r] = s
            entries.append((s, r, c))
    return M, entries


C, C_entries = symmetric_symbols("C_M", 3)
B, B_entries = symmetric_symbols("B", 2)
F = sp.Matrix(sp.symbols("F_1 F_2 F_3", real=True))      # (F11, F22, F12)


def strain() -> sp.Matrix:
    """``e' = (a1 k1, a2 k2, a1 k2 + a2 k1)``: ``e = i e'`` of the plane wave, Voigt (e11, e22, 2 e12)."""
    return sp.Matrix([a[0] * k1, a[1] * k2, a[0] * k2 + a[1] * k1])


def relative_rotation() -> sp.Expr:
    """``r' = (a2 k1 - a1 k2)/2 - b'``: ``r = omega - phi = i r'``."""
    return (a[1] * k1 - a[0] * k2) / 2 - bp


def curvature() -> sp.Matrix:
    """``phi_,i = i k_i b = -k_i b'``."""
    return sp.Matrix([-k1 * bp, -k2 * bp])


def energy() -> sp.Expr:
    """The plane-wave energy ``W`` (real after ``b = i b'``): the common factor ``|i|^2 = 1`` taken out."""
    e, r, g = strain(), relative_rotation(), curvature()
    voigt_F = sp.Matrix([F[0], F[1], F[2]])     # F.e = F11 e11 + F22 e22 + F12 (2 e12)
    return (sp.Rational(1, 2) * (e.T * C * e)[0, 0] + r * (voigt_F.T * e)[0, 0]
            + sp.Rational(1, 2) * kappa * r**2 + sp.Rational(1, 2) * (g.T * B * g)[0, 0])


@lru_cache(maxsize=None)
def stiffness_matrix() -> sp.Matrix:
    """``K(k)`` [3, 3] over ``(a1, a2, b')``: the Hessian of :func:`energy`."""
    W = energy()
    z = [a[0], a[1], bp]
    return sp.Matrix([[sp.expand(sp.diff(W, p, q)) for q in z] for p in z])


@lru_cache(maxsize=None)
def dynamical_matrix() -> sp.Matrix:
    """``M^-1/2 K(k) M^-1/2``, (rad/s)^2 for rho in kg/m^3, j in mm^2 (eigenvalues omega^2)."""
    K = stiffness_matrix()
    scale = [1, 1, 1 / sp.sqrt(j)]
    return sp.Matrix(3, 3, lambda r, c: sp.expand(UNIT / rho * scale[r] * scale[c] * K[r, c]))


DOC = ("2-D Cosserat continuum: ``M^-1/2 K(k) M^-1/2`` [..., 3, 3] over (u1, u2, phi'), ``phi = i phi'``,\n"
       "``M = rho diag(1, 1, j)``; energy ``1/2 e.C.e + r F.e + 1/2 kappa r^2 + 1/2 phi_,i B_ij phi_,j`` with\n"
       "``r = omega - phi``.  C_M [..., 3, 3] GPa on (e11, e22, 2 e12), F [..., 3] GPa (F11, F22, F12),\n"
       "kappa GPa, B [..., 2, 2] kN, k [..., 2] 1/mm, rho kg/m^3, j mm^2.")


def _sources() -> tuple[list[str], list[dict], list[tuple[sp.Symbol, str]]]:
    """Wrapper parameters, argument checks and ``(kernel symbol, source expression)`` in kernel order."""
    params = ["C_M", "F", "kappa", "B", "k", "rho", "j"]
    checks = [{"name": "C_M", "shape": (3, 3), "symmetric": True}, {"name": "F", "shape": (3,), "symmetric": False},
              {"name": "B", "shape": (2, 2), "symmetric": True}, {"name": "k", "shape": (2,), "symmetric": False}]
    pairs = [(s, f"C_M[..., {r}, {c}]") for s, r, c in C_entries]
    pairs += [(F[n], f"F[..., {n}]") for n in range(3)]
    pairs.append((kappa, "kappa"))
    pairs += [(s, f"B[..., {r}, {c}]") for s, r, c in B_entries]
    pairs += [(k1, "k[..., 0]"), (k2, "k[..., 1]"), (rho, "rho"), (j, "j")]
    return params, checks, pairs


def module_spec(command: str = "grainmech derive"):
    """The :class:`grainmech.derive.codegen.ModuleSpec` of ``generated/cosserat_2d.py``."""
    from grainmech.derive.codegen import FunctionSpec, ModuleSpec, matrix_entries

    D = dynamical_matrix()
    params, checks, pairs = _sources()
    function = FunctionSpec(name=FUNCTION, doc=DOC, args=tuple(str(s) for s, _ in pairs), shape=D.shape,
                            entries=matrix_entries(D))
    wrappers = {FUNCTION: {"params": params, "checks": [dict(c, shape=list(c["shape"])) for c in checks],
                           "sources": [src for _, src in pairs]}}
    title = "Plane-wave dispersion of a 2-D Cosserat (micropolar) continuum identified from grain assemblies."
    description = __doc__.split("\n\n", 1)[1].split("The module is printed")[0].rstrip()
    return ModuleSpec(name=MODULE, command=command, title=title, description=description,
                      density_kind="cosserat", density_text="", functions=(function,),
                      extra={"template": TEMPLATE, "wrappers": wrappers})


def render() -> str:
    """The text of ``generated/cosserat_2d.py``: the plane-wave modules' rendering (derive/continuum.py)."""
    from grainmech.derive.continuum import render_spec

    return render_spec(module_spec())


def check_matrix(C_num, F_num, kappa_num, B_num, k_num, rho_num, j_num) -> np.ndarray:
    """The sympy matrix evaluated at numbers (a regression check of the generated function)."""
    subs = {k1: k_num[0], k2: k_num[1], rho: rho_num, j: j_num, kappa: kappa_num}
    subs.update({s: C_num[r][c] for s, r, c in C_entries})
    subs.update({s: B_num[r][c] for s, r, c in B_entries})
    subs.update({F[n]: F_num[n] for n in range(3)})
    return np.array(dynamical_matrix().xreplace(subs).evalf(), dtype=float)
