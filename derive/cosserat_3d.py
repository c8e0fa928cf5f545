"""Plane waves in a 3-D Cosserat (micropolar) continuum: the dynamical matrix whose eigenvalues are omega^2.

Unknowns: the displacement ``u = (u1, u2, u3)`` and the micro-rotation ``phi = (phi1, phi2, phi3)`` (an axial
vector, positive by the right-hand rule like the spheres' rotations ``w``).  Energy density::

    W = 1/2 e.C.e + r.F.e + 1/2 r.kappa.r + 1/2 phi_i,j B_ijkl phi_k,l,
    e = sym(grad u) as (e11, e22, e33, 2 e23, 2 e13, 2 e12),   r = omega - phi,   omega_i = 1/2 eps_ijk u_k,j,

with ``C`` [6, 6] on the strain (the conventions' 3-D Voigt C^M form), ``F`` [3, 6] the coupling of the
relative rotation ``r`` with the strain (``r.F.e = r_i F_iJ e_J``, ``e_J`` Voigt with engineering shears),
``kappa`` [3, 3] the rotational (cut-off) stiffness and ``B`` [9, 9] the curvature stiffness over
``phi_i,j`` in the row-major order ``11, 12, 13, 21, 22, 23, 31, 32, 33``.  ``omega`` is the axial vector of
the skew part of ``grad u`` (half the curl); along ``e3`` it is the plane's ``1/2 (u2,1 - u1,2)``.  As in
the plane, the couplings odd under ``x -> -x`` (``e`` and ``r`` with ``grad phi``) are left out, and ``W``
depends on ``grad u`` and ``phi`` only through ``e`` and ``omega - phi``: a rigid rotation with
``phi = omega`` costs nothing.  Kinetic energy ``1/2 rho |u_t|^2 + 1/2 rho j |phi_t|^2`` (``rho j`` the
isotropic rotary inertia per volume: a sphere's ``I = 2/5 m R^2`` is the same about every axis).

Plane wave ``u = a exp(i(k.x - omega t))``, ``phi = b exp(i(k.x - omega t))``; with ``b = i b'`` every term
is real: ``e = i e'`` with ``e'_ij = (a_i k_j + a_j k_i)/2``, ``r = i ((k x a)/2 - b')``,
``phi_i,j = -b'_i k_j``.  ``K(k)`` is the Hessian of the plane-wave energy in ``(a1, a2, a3, b'1, b'2,
b'3)``, ``M = rho diag(1, 1, 1, j, j, j)``, and the generated function returns ``M^-1/2 K(k) M^-1/2``
(real symmetric).  Only the part of ``B_ijkl`` symmetric under ``j <-> l`` enters ``K(k)`` (its rotation
block is ``B_ijkl k_j k_l`` symmetrised in ``i, k``): the other part is a null Lagrangian for plane waves.

Units: C, F, kappa in GPa (kN/mm^2), B in kN, k in 1/mm, ``rho`` in kg/m^3, ``j`` in mm^2; the unit
``kN s^2/mm^4 = 1e15 kg/m^3`` makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.

The module is printed by :mod:`grainmech.derive.codegen`'s printer and rendered with the template
``templates/dispersion.tmpl.py`` (that of :mod:`grainmech.derive.continuum` and :mod:`grainmech.derive.cosserat`):
the wrapper takes ``C_M`` [..., 6, 6], ``kappa`` [..., 3, 3] and ``B`` [..., 9, 9] (symmetrised), ``F`` [..., 3, 6],
``k`` [..., 3].
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive.cosserat import UNIT, symmetric_symbols

TEMPLATE = "dispersion.tmpl.py"
MODULE = "cosserat_3d"
#: the one function of the module
FUNCTION = "cosserat"

k = sp.symbols("k1 k2 k3", real=True)
rho = sp.Symbol("rho", positive=True)
j = sp.Symbol("j", positive=True)
a = sp.symbols("a1 a2 a3", real=True)
bp = sp.symbols("bp1 bp2 bp3", real=True)      # b' of b = i b'

#: Voigt pairs of the strain (11, 22, 33, 23, 13, 12), conventions "3-D discrete model"
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
#: the curvature components phi_i,j in B's order: row-major (i, j)
CURVATURE = tuple((i, jj) for i in range(3) for jj in range(3))

C, C_entries = symmetric_symbols("C_M", 6)
kappa, kappa_entries = symmetric_symbols("kappa", 3)
B, B_entries = symmetric_symbols("B", 9)
F = sp.Matrix(3, 6, lambda r, c: sp.Symbol(f"F_{r + 1}{c + 1}", real=True))
F_entries = [(F[r, c], r, c) for r in range(3) for c in range(6)]


def strain() -> sp.Matrix:
    """``e'`` [6]: ``e = i e'`` of the plane wave, Voigt ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)``,
    ``e'_ii = a_i k_i``, ``2 e'_ij = a_i k_j + a_j k_i``."""
    return sp.Matrix([a[p] * k[q] if p == q else a[p] * k[q] + a[q] * k[p] for p, q in VOIGT])


def relative_rotation() -> sp.Matrix:
    """``r'`` [3] ``= (k x a)/2 - b'``: ``omega_i = 1/2 eps_ijk u_k,j = i (k x a)_i / 2``, ``r = omega - phi = i r'``."""
    ka = sp.Matrix(k).cross(sp.Matrix(a))
    return sp.Matrix([ka[i] / 2 - bp[i] for i in range(3)])


def curvature() -> sp.Matrix:
    """``phi_i,j = i k_j b_i = -k_j b'_i`` [9] in :data:`CURVATURE` order."""
    return sp.Matrix([-k[jj] * bp[i] for i, jj in CURVATURE])


def energy() -> sp.Expr:
    """The plane-wave energy ``W`` (real after ``b = i b'``): the common factor ``|i|^2 = 1`` taken out."""
    e, r, g = strain(), relative_rotation(), curvature()
    return (sp.Rational(1, 2) * (e.T * C * e)[0, 0] + (r.T * F * e)[0, 0]
            + sp.Rational(1, 2) * (r.T * kappa * r)[0, 0] + sp.Rational(1, 2) * (g.T * B * g)[0, 0])


#: the plane-wave amplitudes in the matrix's order
UNKNOWNS = tuple(a) + tuple(bp)


@lru_cache(maxsize=None)
def stiffness_matrix() -> sp.Matrix:
    """``K(k)`` [6, 6] over ``(a1, a2, a3, b'1, b'2, b'3)``: the Hessian of :func:`energy`."""
    W = sp.expand(energy())
    return sp.Matrix([[sp.expand(sp.diff(W, p, q)) for q in UNKNOWNS] for p in UNKNOWNS])


@lru_cache(maxsize=None)
def dynamical_matrix() -> sp.Matrix:
    """``M^-1/2 K(k) M^-1/2``, (rad/s)^2 for rho in kg/m^3, j in mm^2 (eigenvalues omega^2)."""
    K = stiffness_matrix()
    scale = [1, 1, 1, 1 / sp.sqrt(j), 1 / sp.sqrt(j), 1 / sp.sqrt(j)]
    return sp.Matrix(6, 6, lambda r, c: sp.expand(UNIT / rho * scale[r] * scale[c] * K[r, c]))


DOC = ("3-D Cosserat continuum: ``M^-1/2 K(k) M^-1/2`` [..., 6, 6] over (u1, u2, u3, phi'1, phi'2, phi'3),\n"
       "``phi = i phi'``, ``M = rho diag(1, 1, 1, j, j, j)``; energy\n"
       "``1/2 e.C.e + r.F.e + 1/2 r.kappa.r + 1/2 phi_i,j B_ijkl phi_k,l`` with ``r = omega - phi``,\n"
       "``omega_i = 1/2 eps_ijk u_k,j``.  C_M [..., 6, 6] GPa on (e11, e22, e33, 2 e23, 2 e13, 2 e12),\n"
       "F [..., 3, 6] GPa, kappa [..., 3, 3] GPa, B [..., 9, 9] kN over phi_i,j row-major (11, 12, ..., 33),\n"
       "k [..., 3] 1/mm, rho kg/m^3, j mm^2.")


def _sources() -> tuple[list[str], list[dict], list[tuple[sp.Symbol, str]]]:
    """Wrapper parameters, argument checks and ``(kernel symbol, source expression)`` in kernel order."""
    params = ["C_M", "F", "kappa", "B", "k", "rho", "j"]
    checks = [{"name": "C_M", "shape": (6, 6), "symmetric": True}, {"name": "F", "shape": (3, 6), "symmetric": False},
              {"name": "kappa", "shape": (3, 3), "symmetric": True}, {"name": "B", "shape": (9, 9), "symmetric": True},
              {"name": "k", "shape": (3,), "symmetric": False}]
    pairs = [(s, f"C_M[..., {r}, {c}]") for s, r, c in C_entries]
    pairs += [(s, f"F[..., {r}, {c}]") for s, r, c in F_entries]
    pairs += [(s, f"kappa[..., {r}, {c}]") for s, r, c in kappa_entries]
    pairs += [(s, f"B[..., {r}, {c}]") for s, r, c in B_entries]
    pairs += [(k[i], f"k[..., {i}]") for i in range(3)]
    pairs += [(rho, "rho"), (j, "j")]
    return params, checks, pairs


def module_spec(command: str = "grainmech derive"):
    """The :class:`grainmech.derive.codegen.ModuleSpec` of ``generated/cosserat_3d.py``."""
    from grainmech.derive.codegen import FunctionSpec, ModuleSpec, matrix_entries

    D = dynamical_matrix()
    params, checks, pairs = _sources()
    function = FunctionSpec(name=FUNCTION, doc=DOC, args=tuple(str(s) for s, _ in pairs), shape=D.shape,
                            entries=matrix_entries(D))
    wrappers = {FUNCTION: {"params": params, "checks": [dict(c, shape=list(c["shape"])) for c in checks],
                           "sources": [src for _, src in pairs]}}
    title = "Plane-wave dispersion of a 3-D Cosserat (micropolar) continuum identified from sphere assemblies."
    description = __doc__.split("\n\n", 1)[1].split("The module is printed")[0].rstrip()
    return ModuleSpec(name=MODULE, command=command, title=title, description=description,
                      density_kind="cosserat_3d", density_text="", functions=(function,),
                      extra={"template": TEMPLATE, "wrappers": wrappers})


def render() -> str:
    """The text of ``generated/cosserat_3d.py``: the plane-wave modules' rendering (derive/continuum.py)."""
    from grainmech.derive.continuum import render_spec

    return render_spec(module_spec())


def check_matrix(C_num, F_num, kappa_num, B_num, k_num, rho_num, j_num) -> np.ndarray:
    """The sympy matrix evaluated at numbers (a regression check of the generated function)."""
    subs = {rho: rho_num, j: j_num}
    subs.update({k[i]: k_num[i] for i in range(3)})
    subs.update({s: C_num[r][c] for s, r, c in C_entries})
    subs.update({s: F_num[r][c] for s, r, c in F_entries})
    subs.update({s: kappa_num[r][c] for s, r, c in kappa_entries})
    subs.update({s: B_num[r][c] for s, r, c in B_entries})
    return np.array(dynamical_matrix().xreplace(subs).evalf(), dtype=float)
