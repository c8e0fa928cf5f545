"""The consistent long-wave closed form: granular micromechanics expanded to every term of order k^4.

Eq. (31a) keeps the second-order relative displacement ``delta^g = 1/2 u_i,jk l_j l_k`` (``J = l l/2``)
and drops the third-order one.  In a plane wave that term couples with the first-order one at
the same order, ``k^4``, as ``delta^g`` squared.  This module derives the closed form that keeps
both, averaged over any density ``xi(t)`` exactly like eqs. (29)-(31) (``grainmech.derive.average``).

Kinematics (the paper's affine grain-centre kinematics, eq. 3 continued; conventions' discrete
model with ``n = l/|l|``, eq. 28, and ``K`` of eq. 34).  For a contact of branch vector ``l``

    delta_i = u_i,j l_j + 1/2 u_i,jk l_j l_k + 1/6 u_i,jkl l_j l_k l_l + ...

and for the plane wave ``u = U exp(i k.x)`` the series sums to ``delta = U (exp(i k.l) - 1)``, so
per contact ``delta^H K delta = 2 (1 - cos k.l) U^H K U``.  With ``theta = k.l``::

    order k^2:  |delta_1|^2 = theta^2,
    order k^4:  |delta_2|^2 + 2 Re(delta_1^* delta_3) = theta^4/4 - theta^4/3 = -theta^4/12
                (delta_1 = i theta U, delta_2 = -theta^2 U/2, delta_3 = -i theta^3 U/6),

which is the ``k^4`` term of ``2 (1 - cos theta)``.  Summed over the contacts per unit area
(``(1/V) sum_c f = N_p <f>_xi`` at one branch length ``l``; with the measured fabric ``l^p N_p ->
sum |l|^p / V``, conventions) the plane-wave equation of the translations is

    rho omega^2 U_i = (C_ijlm k_j k_m + A^c_ijklmn k_j k_k k_m k_n) U_l + O(k^6),
    C_ijlm   = l^2 N_p <K_il n_j n_m>                          (eq. 29, the full-index tensor),
    A^c      = A^g + A^x = -(l^4 N_p / 12) <K_il n_j n_k n_m n_n> = -(1/3) A^g,
    A^g      =  (l^4 N_p / 4)  <K_il n_j n_k n_m n_n>          (eq. 31a: delta_2 squared),
    A^x      = -(l^4 N_p / 3)  <K_il n_j n_k n_m n_n>          (delta_1 with delta_3).

As an energy density the coupling is ``u_i,j B_ijlkmn u_l,kmn`` with ``B = (l^4 N_p/6) <K n n n n>``;
one integration by parts (``B`` is symmetric in ``j, k, m, n``) makes it ``-u_i,jk (l^4 N_p/6)
<K n n n n> u_l,mn``, i.e. ``1/2 u_i,jk A^x u_l,mn``: ``A^c`` is the second-gradient tensor, in the
index order of eq. (31a) and of ``grainmech.derive.notation``, that the lattice's long waves have.
It is negative semi-definite wherever ``A^g`` is positive semi-definite: the discrete lattice
softens, ``d = a.Lambda.a <= 0`` with ``Lambda_il(k) = A^c_ijklmn k_j k_k k_m k_n``.  The integrand
has degree 6: the harmonics a2..b6 of xi enter, exactly, as in eq. (31a).

Rotating grains (Bravais lattice of equal touching disks, ``R = l/2``).  With the rotation ``w``
of the conventions' discrete model, ``delta = U (e^{i theta} - 1) - (l/2) w (1 + e^{i theta}) s``
and ``theta_rel = w (e^{i theta} - 1)``.  The Hermitian plane-wave matrix over ``(U, w)``, per
unit area, has the blocks ``H_UU = N_p <2 (1 - cos theta) K>``, ``H_Uw = i N_p <l sin theta K s>``,
``H_ww = N_p <(l^2/2)(1 + cos theta) s.K.s + 2 G (1 - cos theta)>``, and the rotational inertia per
unit area is ``rho_bar l^2 / 8`` (``I = m R^2/2``).  Expanding ``sin`` and ``cos``::

    a_1 = l^2 N_p <(k.n) K s>,  a_3 = -(l^4 N_p/6) <(k.n)^3 K s>,        (H_Uw = i (a_1 + a_3))
    r_0 = l^2 N_p <s.K.s> = l^2 N_p k_s,
    r_2 = -(l^4 N_p/4) <(k.n)^2 s.K.s> + G l^2 N_p <(k.n)^2>,           (H_ww = r_0 + r_2 + O(k^4))

and eliminating ``w`` exactly (Schur complement, ``omega^2 = O(k^2)``) gives the acoustic problem
``(Gamma^r(k) + Lambda^r(k) - (rho omega^2) J^r(k)) U = rho omega^2 U + O(k^6)`` with

    Gamma^r  = Gamma^a - a_1 a_1^T / r_0,                  Gamma^a_il  = C_ijlm k_j k_m,
    Lambda^r = Lambda^c - (a_1 a_3^T + a_3 a_1^T)/r_0 + a_1 a_1^T r_2 / r_0^2,
    J^r      = (l^2/8) a_1 a_1^T / r_0^2,                  Lambda^c_il = A^c_ijklmn k_j k_k k_m k_n.

For unit ``k`` the branches are ``rho omega^2 = c_b k^2 + d_b k^4`` with ``c_b``, ``a_b`` the
eigenpairs of ``Gamma`` and ``d_b = a_b.(Lambda - c_b J).a_b`` (first order; no ``k^3`` term on a
Bravais lattice).  Needs ``k_s > 0``: with ``k_s = k_ns = 0`` the rotations decouple and the
translational form (``J = 0``) is exact.  Functions of ``k`` return homogeneous polynomials
(``Gamma`` quadratic, ``Lambda`` quartic, ``J`` quadratic).
"""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive import notation
from grainmech.derive.average import EVEN_ORDERS, average, c, s
from grainmech.derive.tensors import G, K_matrix, N_p, k_n, k_ns, k_s, l, n_vec, s_vec

MODULE = "longwave_2d"
k1, k2 = sp.symbols("k1 k2", real=True)
#: ``k.n`` of a contact direction n = (c, s).
kn = k1 * c + k2 * s

ARGS_K = ("k_n", "k_s", "k_ns", "l", "N_p")
ARGS_KW = ARGS_K + ("k1", "k2")
ARGS_ROT = ("k_n", "k_s", "k_ns", "G", "l", "N_p", "k1", "k2")


def _tensor(rank: int, entry) -> np.ndarray:
    out = np.empty((2,) * rank, dtype=object)
    for idx in itertools.product(range(2), repeat=rank):
        out[idx] = entry(*idx)
    return out


def _moment_tensor(factor, orders) -> np.ndarray:
    """``factor * l^4 N_p <K_il n_j n_k n_m n_n>`` as a [2]*6 object array (indices i, j, k, l, m, n)."""
    K = K_matrix()
    return _tensor(6, lambda i, j, k, m, p, q: sp.factor_terms(sp.expand(
        factor * l**4 * N_p * average(K[i][m] * n_vec[j] * n_vec[k] * n_vec[p] * n_vec[q], orders))))


@lru_cache(maxsize=None)
def A_consistent_tensor(orders: tuple[int, ...] = EVEN_ORDERS) -> np.ndarray:
    """``A^c_ijklmn = -(l^4 N_p/12) <K_il n_j n_k n_m n_n>``: the k^4 term of ``sum_c 2 (1 - cos k.l) K``."""
    return _moment_tensor(sp.Rational(-1, 12), orders)


@lru_cache(maxsize=None)
def A_coupling_tensor(orders: tuple[int, ...] = EVEN_ORDERS) -> np.ndarray:
    """``A^x_ijklmn = -(l^4 N_p/3) <K_il n_j n_k n_m n_n>``: the first-order with the third-order term."""
    return _moment_tensor(sp.Rational(-1, 3), orders)


def _mat(f) -> sp.Matrix:
    return sp.Matrix(2, 2, lambda i, j: sp.factor_terms(sp.expand(f(i, j))))


@lru_cache(maxsize=None)
def christoffel_affine(orders: tuple[int, ...] = EVEN_ORDERS) -> sp.Matrix:
    """``Gamma^a_il(k) = l^2 N_p <K_il (k.n)^2>``: eq. (29)'s full-index tensor, ``C_ijlm k_j k_m``."""
    K = K_matrix()
    return _mat(lambda i, j: l**2 * N_p * average(K[i][j] * kn**2, orders))


@lru_cache(maxsize=None)
def lambda_consistent(orders: tuple[int, ...] = EVEN_ORDERS) -> sp.Matrix:
    """``Lambda^c_il(k) = A^c_ijklmn k_j k_k k_m k_n = -(l^4 N_p/12) <K_il (k.n)^4>``."""
    K = K_matrix()
    return _mat(lambda i, j: -sp.Rational(1, 12) * l**4 * N_p * average(K[i][j] * kn**4, orders))


@lru_cache(maxsize=None)
def lambda_eq31a(orders: tuple[int, ...] = EVEN_ORDERS) -> sp.Matrix:
    """``Lambda^g_il(k) = A^g_ijklmn k_j k_k k_m k_n = (l^4 N_p/4) <K_il (k.n)^4>`` (eq. 31a)."""
    K = K_matrix()
    return _mat(lambda i, j: sp.Rational(1, 4) * l**4 * N_p * average(K[i][j] * kn**4, orders))


@lru_cache(maxsize=None)
def rotation_terms(orders: tuple[int, ...] = EVEN_ORDERS) -> dict[str, sp.Expr | sp.Matrix]:
    """``a_1``, ``a_3`` [2, 1], ``r_0``, ``r_2`` of the module docstring (rotating grains, R = l/2)."""
    K = K_matrix()
    Ks = [sum(K[i][j] * s_vec[j] for j in range(2)) for i in range(2)]
    sKs = sp.expand(sum(s_vec[i] * Ks[i] for i in range(2)))
    a1 = sp.Matrix([sp.expand(l**2 * N_p * average(kn * Ks[i], orders)) for i in range(2)])
    a3 = sp.Matrix([sp.expand(-sp.Rational(1, 6) * l**4 * N_p * average(kn**3 * Ks[i], orders)) for i in range(2)])
    r0 = sp.expand(l**2 * N_p * average(sKs, orders))
    r2 = sp.expand(-sp.Rational(1, 4) * l**4 * N_p * average(kn**2 * sKs, orders)
                   + G * l**2 * N_p * average(kn**2, orders))
    return {"a1": a1, "a3": a3, "r0": r0, "r2": r2}


def _rational(e: sp.Expr) -> sp.Expr:
    return sp.factor_terms(sp.cancel(sp.together(e)))


@lru_cache(maxsize=None)
def rotating_forms(orders: tuple[int, ...] = EVEN_ORDERS) -> dict[str, sp.Matrix]:
    """``Gamma^r``, ``Lambda^r``, ``J^r`` (module docstring) for a Bravais lattice of equal touching disks."""
    t = rotation_terms(orders)
    a1, a3, r0, r2 = t["a1"], t["a3"], t["r0"], t["r2"]
    Ga, Lc = christoffel_affine(orders), lambda_consistent(orders)
    Gr = Ga - a1 * a1.T / r0
    Lr = Lc - (a1 * a3.T + a3 * a1.T) / r0 + a1 * a1.T * r2 / r0**2
    Jr = sp.Rational(1, 8) * l**2 * a1 * a1.T / r0**2
    return {name: M.applyfunc(_rational) for name, M in (("Gamma", Gr), ("Lambda", Lr), ("J", Jr))}


# --------------------------------------------------------------------------- generated module

DOCS = {
    "A_consistent": "The consistent k^4 tensor A^c = A^g + A^x = -(l^4 N_p/12) <K_il n_j n_k n_m n_n> = -(1/3) A^g\n"
                    "(module docstring) as the 8x8 matrix of eq. (37)'s order: rows (ijk), columns (lmn), 111..222.",
    "A_coupling": "The coupling part A^x = -(l^4 N_p/3) <K_il n_j n_k n_m n_n> (first-order with third-order relative\n"
                  "displacement) as the 8x8 matrix, rows (ijk), columns (lmn): A^c = A^g (eq. 31a) + A^x.",
    "A_consistent_tensor": "The full-index A^c_ijklmn = -(l^4 N_p/12) <K_il n_j n_k n_m n_n>, [2]*6 (0-based).",
    "christoffel_affine": "Gamma^a_il(k) = l^2 N_p <K_il (k.n)^2> = C_ijlm k_j k_m with eq. (29)'s full-index C: the\n"
                          "k^2 term of translating grains, [2, 2] for the wave vector (k1, k2).",
    "lambda_consistent": "Lambda^c_il(k) = -(l^4 N_p/12) <K_il (k.n)^4> = A^c_ijklmn k_j k_k k_m k_n: the k^4 term of\n"
                         "translating grains, [2, 2] for the wave vector (k1, k2).",
    "lambda_eq31a": "Lambda^g_il(k) = (l^4 N_p/4) <K_il (k.n)^4> = A^g_ijklmn k_j k_k k_m k_n (eq. 31a), [2, 2].",
    "christoffel_rotating": "Gamma^r = Gamma^a - a_1 a_1^T / r_0: the k^2 term with the grain rotations eliminated\n"
                            "(Bravais lattice of equal touching disks, R = l/2; needs k_s > 0), [2, 2].",
    "lambda_rotating": "Lambda^r = Lambda^c - (a_1 a_3^T + a_3 a_1^T)/r_0 + a_1 a_1^T r_2/r_0^2: the k^4 stiffness term with\n"
                       "the grain rotations eliminated (R = l/2; needs k_s > 0), [2, 2].",
    "inertia_rotating": "J^r = (l^2/8) a_1 a_1^T / r_0^2: the rotational inertia of the eliminated rotations (I = m R^2/2,\n"
                        "R = l/2); a branch is d_b = a_b.(Lambda^r - c_b J^r).a_b, [2, 2].",
}

DESCRIPTION = """\
The plane-wave coefficients of granular micromechanics with the relative displacement
expanded to every term of order k^4 (grainmech.derive.longwave): delta = U (exp(i k.l) - 1),
whose k^4 term keeps the second-order term squared (eq. 31a) and the product of the first- and
third-order terms.  rho omega^2 U = (Gamma(k) + Lambda(k)) U + O(k^6), with
Gamma_il = l^2 N_p <K_il (k.n)^2> (eq. 29) and Lambda_il = -(l^4 N_p/12) <K_il (k.n)^4>, i.e.
the gradient tensor A^c = -(l^4 N_p/12) <K n n n n> = -(1/3) A^g of eq. (31a).  With rotating
grains (Bravais lattice of equal touching disks, R = l/2) the rotations are eliminated exactly:
rho omega^2 = c_b k^2 + d_b k^4 with c_b, a_b the eigenpairs of christoffel_rotating and
d_b = a_b.(lambda_rotating - c_b inertia_rotating).a_b.  With n = (cos t, sin t),
s = (-sin t, cos t) (eq. 28), K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j)
(eq. 34); the density of contact directions in its Fourier form (eq. 17a generalised)

    xi(t) = (1/2pi) [1 + sum_m (a_m cos m t + b_m sin m t)],

keyword-only arguments a2, b2, a4, b4, a6, b6 (default 0: isotropic).  The integrands are even
trigonometric polynomials of degree <= 6, so these forms are exact for every density, as the
closed forms of eqs. (29)-(31) are."""

SHAPES_DOC = """\
Every function takes numbers or arrays that broadcast together and returns a float array of
shape ``np.broadcast(*arguments).shape + shape``: ``A_consistent``, ``A_coupling`` [..., 8, 8]
(rows (ijk), columns (lmn), 111..222, grainmech.derive.notation), ``A_consistent_tensor``
[..., 2, 2, 2, 2, 2, 2] (indices 0-based), the functions of the wave vector (k1, k2) [..., 2, 2]
(homogeneous in k: quadratic for Gamma and J, quartic for Lambda).  Units as eqs. (29)-(31):
k_n, k_s, k_ns in kN/mm, G in kN mm, l in mm, N_p in 1/mm^2, k in 1/mm."""


@lru_cache(maxsize=None)
def function_specs():
    from grainmech.derive.codegen import FunctionSpec, matrix_entries

    rot = rotating_forms()
    parts = [("A_consistent", ARGS_K, notation.A_matrix(A_consistent_tensor()), (8, 8)),
             ("A_coupling", ARGS_K, notation.A_matrix(A_coupling_tensor()), (8, 8)),
             ("A_consistent_tensor", ARGS_K, A_consistent_tensor(), (2,) * 6),
             ("christoffel_affine", ARGS_KW, christoffel_affine(), (2, 2)),
             ("lambda_consistent", ARGS_KW, lambda_consistent(), (2, 2)),
             ("lambda_eq31a", ARGS_KW, lambda_eq31a(), (2, 2)),
             ("christoffel_rotating", ARGS_ROT, rot["Gamma"], (2, 2)),
             ("lambda_rotating", ARGS_ROT, rot["Lambda"], (2, 2)),
             ("inertia_rotating", ARGS_ROT, rot["J"], (2, 2))]
    return tuple(FunctionSpec(name, DOCS[name], args, shape, matrix_entries(a)) for name, args, a, shape in parts)


def module_spec():
    """The :class:`grainmech.derive.codegen.ModuleSpec` of ``generated/longwave_2d.py``."""
    from grainmech.derive.codegen import PACKAGE_COMMAND, ModuleSpec

    return ModuleSpec(
        name=MODULE, command=PACKAGE_COMMAND,
        title="Consistent long-wave closed form of granular micromechanics (k^4 terms of the relative displacement), "
              "any density.",
        description=DESCRIPTION, density_kind="fourier",
        density_text="(1/(2*pi))*(1 + a2*cos(2*t) + b2*sin(2*t) + a4*cos(4*t) + b4*sin(4*t) + a6*cos(6*t) + b6*sin(6*t))",
        functions=function_specs(), harmonics="arguments", extra={"shapes_doc": SHAPES_DOC})


def render() -> str:
    """The text of ``generated/longwave_2d.py`` (codegen's template, printer and hash)."""
    from grainmech.derive.codegen import render as render_spec

    return render_spec(module_spec())
