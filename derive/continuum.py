"""Plane waves in the three continua of the paper: dynamical matrices whose eigenvalues are omega^2.

Plane wave ``u = a exp(i(k.x - omega t))`` (and ``psi = b exp(i(k.x - omega t))`` in the
micromorphic medium).  Each model's energy density (eq. 24 with the conventions' ``W = 1/2 ...``)
is a Hermitian form in the amplitudes; ``K(k)`` is its matrix, ``M`` the kinetic one, and the
generated functions return ``M^-1/2 K(k) M^-1/2`` (real symmetric), whose eigenvalues are
``omega^2``:

(a) Cauchy, C^M (eq. 14): ``W = 1/2 e.C^M.e``, ``e = sym(grad u)`` as ``(e11, e22, 2 e12)``.
    With ``grad u = i a k`` this is ``1/2 v.C^M.v``, ``v = (a1 k1, a2 k2, a1 k2 + a2 k1)``.
(b) strain gradient, C^M and A: ``W = 1/2 e.C^M.e + 1/2 u_i,jk A_ijklmn u_l,mn`` (eq. 16 with
    ``phi_i,jk = u_i,jk``); ``u_i,jk = -a_i k_j k_k``.
(c) micromorphic (Section 2): macro displacement ``u``, micro-deformation ``psi_ij``,
    relative deformation ``gamma_ij = u_i,j - psi_ij`` (eq. 1) and micro-deformation gradient
    ``psi_ij,k``: ``W = 1/2 e.C^M.e + 1/2 gamma.C^m.gamma + 1/2 psi_ij,k A psi_lm,n``
    (eqs. 14-16, 24).  With ``b = i b'`` (the micro-deformation a quarter period behind the
    displacement) every term is real: ``gamma = i (a k - b')``, ``psi_ij,k = -b'_ij k_k``.
    Unknowns ``(a1, a2, b'11, b'22, b'12, b'21)``.  Kinetic energy ``1/2 rho |u_t|^2 +
    1/2 rho ell2 |psi_t|^2``: the micro-inertia ``rho ell2`` is the second moment of the
    grains' own mass about their centres, ``ell2 = sum m_g R_g^2/4 / sum m_g`` for disks
    (``runtime.mechanics.dispersion.micro_inertia``), the only choice that makes the kinetic
    energy of a micro-rotation ``psi = w (e2 e1 - e1 e2)`` equal the grains' rotational
    kinetic energy ``sum I w_t^2 / 2`` with ``I = m R^2/2`` (docs/dispersion.md).
(d) inertia gradients (dynamically consistent gradient elasticity, Metrikine & Askes 2002; Askes,
    Metrikine, Pichugin & Bennett 2008): the strain-gradient energy of (b) with the kinetic energy
    ``1/2 rho (|u_t|^2 + u_t i,j L_ijlm u_t l,m + u_t i,jk J_ijklmn u_t l,mn)``.  Its kinetic matrix
    per unit mass is ``M(k)/rho = I + L_ijlm k_j k_m + J_ijklmn k_j k_k k_m k_n`` (:func:`gradient_inertia`),
    and ``omega^2`` are the eigenvalues of ``M^-1 K`` with ``K/rho`` from :func:`strain_gradient`:
    ``rho (1 + l^2 k^2) omega^2 = c k^2 + Lambda k^4`` in one dimension, so ``d = Lambda - c l^2`` and a
    stable model (``A``, ``L``, ``J`` positive semi-definite) can soften.  L [..., 4, 4] mm^2 over the
    velocity gradient ``(11, 22, 12, 21)`` (the order of C^m), J [..., 8, 8] mm^4 over ``ijk`` (the order of A).
(e) relaxed micromorphic (Neff, Ghiba, Madeo, Placidi & Rosi 2014): displacement ``u`` and micro-distortion
    ``P_ij``, ``W = 1/2 sym(grad u - P).C_e.sym(grad u - P) + mu_c |skew(grad u - P)|^2 + 1/2 sym P.C_micro.sym P
    + 1/2 mu_e L_c^2 |Curl P|^2`` with the 2-D Curl of each row ``(Curl P)_i = P_i2,1 - P_i1,2``; ``C_e``,
    ``C_micro`` [..., 3, 3] GPa on ``(11, 22, 2 12)`` as C^M, ``mu_c`` GPa, ``mu_e L_c^2`` GPa mm^2.  With ``P = i P'``
    every term is real: ``grad u - P = i (a k - P')``, ``(Curl P)_i = -(P'_i2 k1 - P'_i1 k2)``; unknowns
    ``(a1, a2, P'11, P'22, P'12, P'21)``.  Kinetic energy ``1/2 rho (|u_t|^2 + P_t.J.P_t)`` with the micro-inertia
    per unit mass ``J`` [..., 4, 4] mm^2 over ``(11, 22, 12, 21)``: ``M/rho = diag(I, J)`` (:func:`relaxed_inertia`),
    and ``omega^2`` are the eigenvalues of ``(M/rho)^-1 K/rho`` with ``K/rho`` from :func:`relaxed_micromorphic`.
    As ``k -> 0`` the micro-distortion relaxes and the acoustic branches are Cauchy's with
    ``C_M = C_micro (C_e + C_micro)^-1 C_e``; at ``k = 0`` the four optical cut-offs are the eigenvalues of
    ``J^-1 K_PP(0) / rho``.

Units: C in GPa (kN/mm^2), A in kN, k in 1/mm, ``rho`` in kg/m^3, ``ell2`` in mm^2; the unit
``kN s^2/mm^4 = 1e15 kg/m^3`` makes ``omega^2 = 1e15 K / rho`` in (rad/s)^2.

The module is printed by :mod:`grainmech.derive.codegen`'s printer and rendered with the
template ``templates/dispersion.tmpl.py``: wrappers take the matrices of the conventions
(``C_M`` [..., 3, 3], ``C_m`` [..., 4, 4], ``A`` [..., 8, 8], symmetrised), ``k`` [..., 2].
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from grainmech.derive import notation

#: kN s^2/mm^4 in kg/m^3: omega^2 = UNIT * stiffness / rho.
UNIT = sp.Integer(10) ** 15
TEMPLATE = "dispersion.tmpl.py"
MODULE = "dispersion_2d"

k1, k2 = sp.symbols("k1 k2", real=True)
rho = sp.Symbol("rho", positive=True)
ell2 = sp.Symbol("ell2", positive=True)


def sym_matrix(prefix: str, labels: tuple[str, ...]) -> tuple[sp.Matrix, list[tuple[sp.Symbol, int, int]]]:
    """A symmetric matrix of symbols ``prefix_LiLj`` (i <= j) and the list ``(symbol, i, j)``."""
    n = len(labels)
    M = sp.zeros(n, n)
    entries = []
    for i in range(n):
        for j in range(i, n):
            s = sp.Symbol(f"{prefix}_{labels[i]}{labels[j]}" if prefix == "A" else f"{prefix}_{i + 1}{j + 1}", real=True)
            M[i, j] = M[j, i] = s
            entries.append((s, i, j))
    return M, entries


C_M, C_M_entries = sym_matrix("C_M", notation.LABELS_M)
C_m, C_m_entries = sym_matrix("C_m", notation.LABELS_m)
A, A_entries = sym_matrix("A", notation.LABELS_A)
L, L_entries = sym_matrix("L", notation.LABELS_m)
J, J_entries = sym_matrix("J", notation.LABELS_A)
C_e, C_e_entries = sym_matrix("C_e", notation.LABELS_M)
C_micro, C_micro_entries = sym_matrix("C_micro", notation.LABELS_M)
Jm, Jm_entries = sym_matrix("Jm", notation.LABELS_m)
mu_c = sp.Symbol("mu_c", real=True)
mu_e_Lc2 = sp.Symbol("mu_e_Lc2", real=True)


def _quadratic(v: sp.Matrix, C: sp.Matrix) -> sp.Expr:
    return sp.Rational(1, 2) * (v.T * C * v)[0, 0]


def _hessian(W: sp.Expr, z: list[sp.Symbol]) -> sp.Matrix:
    return sp.Matrix([[sp.expand(sp.diff(W, p, q)) for q in z] for p in z])


a = sp.symbols("a1 a2", real=True)
b = sp.symbols("b11 b22 b12 b21", real=True)   # b' in the order of C^m: (11, 22, 12, 21)
kvec = (k1, k2)


def strain_voigt() -> sp.Matrix:
    """``(e11, e22, 2 e12)`` of ``grad u = a k`` (the factor i taken out)."""
    return sp.Matrix([a[0] * k1, a[1] * k2, a[0] * k2 + a[1] * k1])


def second_gradient_vector() -> sp.Matrix:
    """``u_i,jk = -a_i k_j k_k`` in the order 111..222 (conventions)."""
    return sp.Matrix([-a[i] * kvec[j] * kvec[k] for (i, j, k) in notation.TRIPLES])


def relative_deformation() -> sp.Matrix:
    """``gamma'_ij = a_i k_j - b'_ij`` in the order (11, 22, 12, 21) (eq. 1, the factor i taken out)."""
    return sp.Matrix([a[i] * kvec[j] - b[n] for n, (i, j) in enumerate(notation.PAIRS_m)])


def micro_gradient() -> sp.Matrix:
    """``psi_ij,k = -b'_ij k_k`` in the order 111..222."""
    index = {p: n for n, p in enumerate(notation.PAIRS_m)}
    return sp.Matrix([-b[index[(i, j)]] * kvec[k] for (i, j, k) in notation.TRIPLES])


def _voigt_of(g: sp.Matrix) -> sp.Matrix:
    """``(g11, g22, g12 + g21)`` of a 2x2 tensor given in the order (11, 22, 12, 21): ``sym g`` as a strain vector."""
    return sp.Matrix([g[0], g[1], g[2] + g[3]])


def relaxed_energy() -> sp.Expr:
    """The relaxed micromorphic plane-wave energy (e) in ``a`` and ``P'`` (the factors i taken out)."""
    g = sp.Matrix([a[i] * kvec[j] - b[n] for n, (i, j) in enumerate(notation.PAIRS_m)])   # grad u - P
    index = {p: n for n, p in enumerate(notation.PAIRS_m)}
    curl = sp.Matrix([b[index[(i, 1)]] * k1 - b[index[(i, 0)]] * k2 for i in range(2)])    # -(Curl P) / i^2
    skew = (g[2] - g[3]) / 2                                                                  # skew(g)_12
    return (_quadratic(_voigt_of(g), C_e) + mu_c * 2 * skew ** 2
            + _quadratic(_voigt_of(sp.Matrix(b)), C_micro) + sp.Rational(1, 2) * mu_e_Lc2 * (curl.T * curl)[0, 0])


@lru_cache(maxsize=None)
def stiffness_matrices() -> dict[str, sp.Matrix]:
    """``K(k)`` of each model (Hessians of the plane-wave energies), units GPa (and GPa mm^2 k^2 terms)."""
    W_M = _quadratic(strain_voigt(), C_M)
    W_g = _quadratic(second_gradient_vector(), A)
    W_m = _quadratic(relative_deformation(), C_m)
    W_A = _quadratic(micro_gradient(), A)
    za = list(a)
    return {"cauchy": _hessian(W_M, za), "strain_gradient": _hessian(W_M + W_g, za),
            "micromorphic": _hessian(W_M + W_m + W_A, za + list(b)),
            "relaxed_micromorphic": _hessian(relaxed_energy(), za + list(b))}


def velocity_gradient() -> sp.Matrix:
    """``u_i,j`` of the amplitude per unit ``omega`` in the order (11, 22, 12, 21): ``a_i k_j`` (factor i out)."""
    return sp.Matrix([a[i] * kvec[j] for (i, j) in notation.PAIRS_m])


@lru_cache(maxsize=None)
def kinetic_matrices() -> dict[str, sp.Matrix]:
    """``M(k)/rho`` of the inertia-gradient model (Hessian of its plane-wave kinetic energy per unit mass)."""
    T = (sp.Rational(1, 2) * sum(x ** 2 for x in a) + _quadratic(velocity_gradient(), L)
         + _quadratic(second_gradient_vector(), J))
    T_r = sp.Rational(1, 2) * sum(x ** 2 for x in a) + _quadratic(sp.Matrix(b), Jm)
    return {"gradient_inertia": _hessian(T, list(a)), "relaxed_inertia": _hessian(T_r, list(a) + list(b))}


@lru_cache(maxsize=None)
def dynamical_matrices() -> dict[str, sp.Matrix]:
    """``M^-1/2 K(k) M^-1/2`` of each model, (rad/s)^2 for rho in kg/m^3 (eigenvalues omega^2)."""
    K = stiffness_matrices()
    out = {name: (UNIT / rho * K[name]).applyfunc(sp.expand) for name in ("cauchy", "strain_gradient")}
    scale = [1] * 2 + [1 / sp.sqrt(ell2)] * 4
    Km = K["micromorphic"]
    out["micromorphic"] = sp.Matrix(6, 6, lambda i, j: sp.expand(UNIT / rho * scale[i] * scale[j] * Km[i, j]))
    out["gradient_inertia"] = kinetic_matrices()["gradient_inertia"].applyfunc(sp.expand)
    out["relaxed_micromorphic"] = (UNIT / rho * K["relaxed_micromorphic"]).applyfunc(sp.expand)
    out["relaxed_inertia"] = kinetic_matrices()["relaxed_inertia"].applyfunc(sp.expand)
    return out


#: the generated functions, in the module's order
MODELS = ("cauchy", "strain_gradient", "micromorphic", "gradient_inertia", "relaxed_micromorphic", "relaxed_inertia")

DOCS = {
    "cauchy": "Cauchy continuum with C^M (eq. 14): ``omega^2`` are the eigenvalues of ``C^M_ijkl k_j k_l / rho``,\n"
              "[..., 2, 2] over (u1, u2).  C_M [..., 3, 3] GPa on (e11, e22, 2 e12), k [..., 2] 1/mm, rho kg/m^3.",
    "strain_gradient": "Strain-gradient continuum with C^M and A (eqs. 14, 16 with phi_i,jk = u_i,jk):\n"
                       "``(C^M_ijkl k_j k_l + A_ijklmn k_j k_k k_m k_n) / rho`` [..., 2, 2].  A [..., 8, 8] kN\n"
                       "(rows ijk, columns lmn, 111..222); C_M, k, rho as in :func:`cauchy`.",
    "micromorphic": "The paper's micromorphic continuum (C^M on e, C^m on gamma = grad u - psi, A on grad psi):\n"
                    "``M^-1/2 K(k) M^-1/2`` [..., 6, 6] over (u1, u2, psi'11, psi'22, psi'12, psi'21),\n"
                    "``psi = i psi'``, ``M = rho diag(1, 1, ell2, ell2, ell2, ell2)``.  C_m [..., 4, 4] GPa over\n"
                    "(11, 22, 12, 21); ell2 mm^2, the micro-inertia per unit mass; the rest as in :func:`strain_gradient`.",
    "gradient_inertia": "Kinetic matrix per unit mass of the inertia-gradient continuum, ``M(k)/rho = I + L_ijlm k_j k_m +\n"
                        "J_ijklmn k_j k_k k_m k_n`` [..., 2, 2] over (u1, u2); with :func:`strain_gradient`'s ``K/rho``,\n"
                        "``omega^2`` are the eigenvalues of ``(M/rho)^-1 (K/rho)``.  L [..., 4, 4] mm^2 over the velocity\n"
                        "gradient (11, 22, 12, 21), J [..., 8, 8] mm^4 over ijk (111..222), k [..., 2] 1/mm.",
    "relaxed_micromorphic": "Stiffness per unit mass ``K(k)/rho`` of the relaxed micromorphic continuum (Neff et al. 2014;\n"
                            "C_e on sym(grad u - P), mu_c on skew(grad u - P), C_micro on sym P, mu_e L_c^2 on Curl P)\n"
                            "[..., 6, 6] over (u1, u2, P'11, P'22, P'12, P'21), ``P = i P'``; with :func:`relaxed_inertia`'s\n"
                            "``M/rho``, ``omega^2`` are the eigenvalues of ``(M/rho)^-1 (K/rho)``.  C_e, C_micro [..., 3, 3] GPa on\n"
                            "(e11, e22, 2 e12), mu_c GPa, mu_e_Lc2 GPa mm^2, k [..., 2] 1/mm, rho kg/m^3.",
    "relaxed_inertia": "Kinetic matrix per unit mass of the relaxed micromorphic continuum, ``M/rho = diag(I, J)``\n"
                       "[..., 6, 6] over (u1, u2, P'11, P'22, P'12, P'21); J [..., 4, 4] mm^2 over (11, 22, 12, 21).",
}


def _sources(name: str) -> tuple[list[str], list[dict], list[tuple[sp.Symbol, str]]]:
    """Wrapper parameters, argument checks and ``(kernel symbol, source expression)`` in kernel order."""
    if name == "gradient_inertia":
        checks = [{"name": "L", "shape": (4, 4), "symmetric": True}, {"name": "J", "shape": (8, 8), "symmetric": True},
                  {"name": "k", "shape": (2,), "symmetric": False}]
        pairs = ([(s, f"L[..., {i}, {j}]") for s, i, j in L_entries] + [(s, f"J[..., {i}, {j}]") for s, i, j in J_entries]
                 + [(k1, "k[..., 0]"), (k2, "k[..., 1]")])
        return ["L", "J", "k"], checks, pairs
    if name == "relaxed_inertia":
        checks = [{"name": "J", "shape": (4, 4), "symmetric": True}]
        return ["J"], checks, [(s, f"J[..., {i}, {j}]") for s, i, j in Jm_entries]
    if name == "relaxed_micromorphic":
        checks = [{"name": "C_e", "shape": (3, 3), "symmetric": True},
                  {"name": "C_micro", "shape": (3, 3), "symmetric": True},
                  {"name": "k", "shape": (2,), "symmetric": False}]
        pairs = ([(s, f"C_e[..., {i}, {j}]") for s, i, j in C_e_entries]
                 + [(s, f"C_micro[..., {i}, {j}]") for s, i, j in C_micro_entries]
                 + [(mu_c, "mu_c"), (mu_e_Lc2, "mu_e_Lc2"), (k1, "k[..., 0]"), (k2, "k[..., 1]"), (rho, "rho")])
        return ["C_e", "C_micro", "mu_c", "mu_e_Lc2", "k", "rho"], checks, pairs
    params = ["C_M"]
    checks = [{"name": "C_M", "shape": (3, 3), "symmetric": True}]
    pairs = [(s, f"C_M[..., {i}, {j}]") for s, i, j in C_M_entries]
    if name == "micromorphic":
        params.append("C_m")
        checks.append({"name": "C_m", "shape": (4, 4), "symmetric": True})
        pairs += [(s, f"C_m[..., {i}, {j}]") for s, i, j in C_m_entries]
    if name in ("strain_gradient", "micromorphic"):
        params.append("A")
        checks.append({"name": "A", "shape": (8, 8), "symmetric": True})
        pairs += [(s, f"A[..., {i}, {j}]") for s, i, j in A_entries]
    params += ["k", "rho"]
    checks.append({"name": "k", "shape": (2,), "symmetric": False})
    pairs += [(k1, "k[..., 0]"), (k2, "k[..., 1]"), (rho, "rho")]
    if name == "micromorphic":
        params.append("ell2")
        pairs.append((ell2, "ell2"))
    return params, checks, pairs


def module_spec(command: str = "grainmech derive"):
    """The :class:`grainmech.derive.codegen.ModuleSpec` of ``generated/dispersion_2d.py``."""
    from grainmech.derive.codegen import FunctionSpec, ModuleSpec, matrix_entries

    D = dynamical_matrices()
    functions, wrappers = [], {}
    for name in MODELS:
        params, checks, pairs = _sources(name)
        used = D[name].free_symbols
        pairs = [(s, src) for s, src in pairs if s in used or s in (k1, k2, rho)]
        functions.append(FunctionSpec(name=name, doc=DOCS[name], args=tuple(str(s) for s, _ in pairs),
                                      shape=D[name].shape, entries=matrix_entries(D[name])))
        wrappers[name] = {"params": params, "checks": [dict(c, shape=list(c["shape"])) for c in checks],
                          "sources": [src for _, src in pairs]}
    title = ("Plane-wave dispersion of the Cauchy, strain-gradient, micromorphic, inertia-gradient and relaxed "
             "micromorphic continua (Misra & Poorsolhjouy 2015; Askes et al. 2008; Neff et al. 2014).")
    description = (__doc__.split("\n\n", 1)[1].split("The module is printed")[0].rstrip())
    return ModuleSpec(name=MODULE, command=command, title=title, description=description,
                      density_kind="dispersion", density_text="", functions=tuple(functions),
                      extra={"template": TEMPLATE, "wrappers": wrappers})


def render() -> str:
    """The text of ``generated/dispersion_2d.py``: codegen's printer and hash, this module's template."""
    return render_spec(module_spec())


def render_spec(spec) -> str:
    """The text of a plane-wave module ``spec`` (its ``extra['template']`` and wrappers; codegen's printer and hash)."""
    from grainmech.derive.codegen import (CHUNK, GrainmechPrinter, environment, print_function, inputs_hash,
                                          template_source)

    name = spec.extra["template"]
    template = environment().get_template(name)
    source = template_source(name)  # with the templates it imports
    printer = GrainmechPrinter()
    printer.require("numpy.asarray", "numpy.zeros", "numpy.broadcast_shapes", "numpy.broadcast_to", "numpy.prod")
    functions = [print_function(f, spec, printer) for f in spec.functions]
    wrappers = {name: dict(w, checks=[dict(c, shape=tuple(c["shape"])) for c in w["checks"]])
                for name, w in spec.extra["wrappers"].items()}
    return template.render(spec=spec, functions=functions, imports=printer.imports(), hash=inputs_hash(spec, source),
                           all_names=[f.name for f in spec.functions], wrappers=wrappers, chunk=CHUNK)


def plane_wave_check_matrix(name: str, C_M_num, C_m_num, A_num, k_num, rho_num, ell2_num) -> np.ndarray:
    """The sympy matrix of ``name`` evaluated at numbers (for tests of the generated functions)."""
    subs = {k1: k_num[0], k2: k_num[1], rho: rho_num, ell2: ell2_num}
    subs.update({s: C_M_num[i][j] for s, i, j in C_M_entries})
    subs.update({s: C_m_num[i][j] for s, i, j in C_m_entries})
    subs.update({s: A_num[i][j] for s, i, j in A_entries})
    return np.array(dynamical_matrices()[name].xreplace(subs).evalf(), dtype=float)
