"""The specs of the committed 2-D modules (eqs. 29-31 on the circle, Appendix I).

The functions of one set of closed forms (:func:`function_specs`, with the pruned ``*_no_kns``
kernels) and the two committed modules ``generated/closed_forms_2d.py`` (isotropic) and
``generated/fourier_2d.py`` (any density by its even harmonics a2..b6).  They are printed,
hashed and rendered by the one pipeline of ``grainmech.derive.codegen``; the 3-D specs are
``grainmech.derive.codegen_3d``'s, a user's 2-D density is ``grainmech.derive.user_density``'s.
"""

from __future__ import annotations

from functools import lru_cache

from grainmech.derive import tensors
from grainmech.derive.codegen import PACKAGE_COMMAND, FunctionSpec, ModuleSpec, matrix_entries, render

ARGS_K = ("k_n", "k_s", "k_ns", "l", "N_p")
ARGS_U = ("G", "l", "N_p")
#: Signature of the pruned kernels ``*_no_kns``: the closed forms with k_ns = 0 substituted, so a
#: scene with no normal-tangential coupling evaluates none of its terms (issue: skip what is not needed).
ARGS_K0 = ("k_n", "k_s", "l", "N_p")


FUNCTION_DOCS = {
    "C_M": "Eqs. (29), (35): C^M as the 3x3 matrix over (11, 22, 12) acting on (e11, e22, 2 e12).\n\n"
           "The matrix of the minor-symmetric projection of ``l^2 N_p <K_ik n_j n_l>`` (``grainmech.derive.notation``).",
    "C_m": "Eqs. (30), (36): C^m as the 4x4 matrix over (11, 22, 12, 21) acting on gamma_ij.",
    "A_g": "Eqs. (31a), (37): A^g as the 8x8 matrix, rows (ijk), columns (lmn), order 111..222.",
    "A_u": "Eqs. (31b), (37): A^u as the 8x8 matrix, rows (ijk), columns (lmn), order 111..222.",
    "C_M_tensor": "Eq. (29): the full-index (unsymmetrised) C^M_ijkl = l^2 N_p <K_ik n_j n_l>, [2, 2, 2, 2].",
    "A_g_tensor": "Eq. (31a): the full-index A^g_ijklmn = (l^4 N_p / 4) <K_il n_j n_k n_m n_n>, [2]*6.",
    "A_u_tensor": "Eq. (31b): the full-index A^u_ijklmn = l^2 N_p <G e_lm3 e_ij3 n_k n_n>, [2]*6.",
}


def function_specs(cf: tensors.ClosedForms) -> tuple[FunctionSpec, ...]:
    """The eight generated functions of one set of closed forms, in module order."""
    mats = cf.matrices()
    parts = [("C_M", ARGS_K, mats["C_M"], (3, 3)), ("C_m", ARGS_K, mats["C_m"], (4, 4)),
             ("A_g", ARGS_K, mats["A_g"], (8, 8)), ("A_u", ARGS_U, mats["A_u"], (8, 8)),
             ("C_M_tensor", ARGS_K, cf.C_tensor, (2,) * 4),
             ("A_g_tensor", ARGS_K, cf.A_g_tensor, (2,) * 6), ("A_u_tensor", ARGS_U, cf.A_u_tensor, (2,) * 6)]
    specs = [FunctionSpec(name, FUNCTION_DOCS[name], args, shape, matrix_entries(a)) for name, args, a, shape in parts]
    # pruned kernels: k_ns = 0 substituted before printing, so their terms are never computed
    kns = tensors.k_ns
    for name, a, shape in (("C_M", mats["C_M"], (3, 3)), ("C_m", mats["C_m"], (4, 4)), ("A_g", mats["A_g"], (8, 8))):
        pruned = a.subs(kns, 0)
        doc = FUNCTION_DOCS[name] + "\n\nPruned kernel: the same closed form with k_ns = 0 substituted (no k_ns terms)."
        specs.append(FunctionSpec(f"{name}_no_kns", doc, ARGS_K0, shape, matrix_entries(pruned)))
    return tuple(specs)


@lru_cache(maxsize=None)
def fourier_forms() -> tensors.ClosedForms:
    """Closed forms in the symbols a2..b6 (cached for the run)."""
    return tensors.closed_forms(None)


@lru_cache(maxsize=None)
def isotropic_forms() -> tensors.ClosedForms:
    """Closed forms of the isotropic density (cached for the run)."""
    return tensors.closed_forms(tensors.isotropic_harmonics())



ISOTROPIC_DESCRIPTION = """\
The density of contact directions is uniform, xi(t) = 1/(2 pi) (eq. 17a), and the
directional averages of eqs. (29)-(31) are done exactly (``grainmech.derive.average``): these are the
closed forms of eqs. (35)-(37).  With n = (cos t, sin t), s = (-sin t, cos t) (eq. 28) and
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34), one set
(k_n, k_s, k_ns) per kind M, m, g, and the moment stiffness G for A^u."""

FOURIER_DESCRIPTION = """\
The density of contact directions is written in its Fourier form (eq. 17a generalised)

    xi(t) = (1/2pi) [1 + sum_m (a_m cos m t + b_m sin m t)],  a_m = 2 int xi cos(m t) dt,
                                                              b_m = 2 int xi sin(m t) dt,

and the keyword-only arguments a2, b2, a4, b4, a6, b6 (default 0: isotropic) are its
harmonics of order 2, 4, 6.  These closed forms are exact for *every* normalised density, not
an approximation: the integrands of eqs. (29)-(31) are even trigonometric polynomials of degree
<= 6 (K n n has degree 4, K n n n n degree 6, n n degree 2; each a product of an even number of
cos t / sin t factors), so by orthogonality only the constant and the harmonics 2, 4, 6 of xi
survive the integral; odd harmonics and harmonics above 6 never contribute.  With
n = (cos t, sin t), s = (-sin t, cos t) (eq. 28) and
K_ij = k_n n_i n_j + k_s s_i s_j + k_ns (n_i s_j + s_i n_j) (eq. 34)."""


def isotropic_spec() -> ModuleSpec:
    """The committed module ``generated/closed_forms_2d.py``."""
    return ModuleSpec(
        name="closed_forms_2d", command=PACKAGE_COMMAND,
        title="Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, isotropic density.",
        description=ISOTROPIC_DESCRIPTION, density_kind="isotropic", density_text="1/(2*pi)",
        functions=function_specs(isotropic_forms()))


def fourier_spec() -> ModuleSpec:
    """The committed module ``generated/fourier_2d.py``."""
    return ModuleSpec(
        name="fourier_2d", command=PACKAGE_COMMAND,
        title="Closed forms of eqs. (29)-(31), Misra & Poorsolhjouy (2015) Appendix I, any density "
              "(even Fourier form, exact).",
        description=FOURIER_DESCRIPTION, density_kind="fourier",
        density_text="(1/(2*pi))*(1 + a2*cos(2*t) + b2*sin(2*t) + a4*cos(4*t) + b4*sin(4*t) + a6*cos(6*t) + b6*sin(6*t))",
        functions=function_specs(fourier_forms()), harmonics="arguments")


def package_modules() -> dict[str, str]:
    """``{file name: text}`` of the committed 2-D modules of ``generated/``."""
    return {f"{spec.name}.py": render(spec) for spec in (isotropic_spec(), fourier_spec())}
