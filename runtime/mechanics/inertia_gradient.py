"""The inertia-gradient continuum, identified from the assembly's long waves and fitted to its branches.

Model (derive/continuum.py (d), generated/dispersion_2d.py ``strain_gradient`` and ``gradient_inertia``;
dynamically consistent gradient elasticity, Metrikine & Askes 2002, Askes et al. 2008):

    K(k) a = omega^2 M(k) a,   K(k) = C^M_ijlm k_j k_m + A_ijklmn k_j k_k k_m k_n,
    M(k) / rho_bar = I + L_ijlm k_j k_m + J_ijklmn k_j k_k k_m k_n,

with the strain-gradient tensor ``A`` [8, 8] kN, the inertia gradients ``L`` [4, 4] mm^2 (velocity
gradient, order of C^m) and ``J`` [8, 8] mm^4 (order of A).  Along ``n`` the acoustic branches are

    rho_bar omega_b^2 = c_b k^2 + d_b k^4 + O(k^6),   d_b = a_b.(Lambda(n) - c_b L(n)).a_b,

(``c_b``, ``a_b`` the eigenpairs of the Christoffel matrix of ``C^M``, ``Lambda(n) = A n n n n``,
``L(n) = L n n``), so a positive semi-definite ``A`` with a positive semi-definite ``L`` softens
(``d < 0``) without an indefinite energy.

What the assembly determines and what is fitted (decision):

* ``C^M``: the periodic identification (the exact ``k -> 0`` limit); ``rho_bar``: the grains' mass
  per cell volume.  Determined.
* ``d_b(n)``: the exact long-wave coefficient of :mod:`grainmech.runtime.mechanics.longwave` over
  ``N_D_DIRECTIONS`` directions.  Determined; imposed on the model with the weight ``D_WEIGHT``
  (its residual is reported: a quartic ``Lambda`` and quadratic ``L`` need not represent it exactly).
* how ``d`` splits into ``A`` and ``L``, and ``J`` (order ``k^6``): not determined by the long
  waves; fitted to the discrete acoustic branches (followed by their modes,
  :mod:`grainmech.runtime.mechanics.branches`) at the training wave vectors only.

Positive definiteness is built into the parametrisation: ``A = s_A R_A R_A^T``, ``L = s_L R_L R_L^T``,
``J = s_J R_J R_J^T`` with lower-triangular ``R`` (the scales ``s`` from the mean diameter and ``d``
make the parameters of order one), so every fitted model has a positive semi-definite energy and a
positive definite inertia (``M >= rho_bar I``): it is stable by construction, and :attr:`stable` checks it
on the result.  The least-squares problem (``scipy.optimize.least_squares``, from a deterministic
start) minimises the relative frequency errors at the training points, the weighted ``d`` residual
and a small ridge ``RIDGE |theta|^2`` that fixes the parts of the tensors plane waves do not see; the
frequency residuals pass through a soft-l1 loss (:func:`soft_l1`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.generated import dispersion_2d as gen

#: directions (over half a turn) at which the exact long-wave d is imposed
N_D_DIRECTIONS = 36
#: weight of the relative d residual against one relative frequency residual
D_WEIGHT = 10.0
#: ridge on the parameters (fixes what plane waves do not determine)
RIDGE = 1e-3
#: robust loss of the frequency residuals (soft l1): beyond ``F_SCALE`` (a 1 % frequency error) they weigh
#: linearly, so short waves that no such continuum follows do not pull the fit away from the waves it can
#: follow; the d residual keeps the plain square (d is determined, not fitted)
F_SCALE = 0.01


def soft_l1(r: np.ndarray, f: float = F_SCALE) -> np.ndarray:
    """Residuals whose squares are the soft-l1 costs ``2 f^2 (sqrt(1 + (r/f)^2) - 1)`` (sign kept)."""
    return np.sign(r) * np.sqrt(2.0 * f * f * (np.sqrt(1.0 + (r / f) ** 2) - 1.0))


def _tril(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(n)


SIZES = {"A": 8, "L": 4, "J": 8}
PARTS = ("A", "L", "J")


def unpack(theta: np.ndarray, scales: dict) -> dict:
    """``{"A", "L", "J"}``: the PSD tensors ``s R R^T`` of the parameters ``theta`` (lower triangles in PARTS' order)."""
    out, i = {}, 0
    for p in PARTS:
        n = SIZES[p]
        t = n * (n + 1) // 2
        R = np.zeros((n, n))
        R[_tril(n)] = theta[i:i + t]
        out[p] = scales[p] * (R @ R.T)
        i += t
    return out


def branch_omega2(K_over_rho: np.ndarray, M_over_rho: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues [..., 2] of ``M^-1 K`` for 2x2 symmetric ``K`` and positive definite ``M``:
    the roots of ``det(K - lambda M) = 0`` (a quadratic; real for a positive definite ``M``)."""
    K, M = K_over_rho, M_over_rho
    a = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] ** 2
    b = K[..., 0, 0] * M[..., 1, 1] + K[..., 1, 1] * M[..., 0, 0] - 2.0 * K[..., 0, 1] * M[..., 0, 1]
    c = K[..., 0, 0] * K[..., 1, 1] - K[..., 0, 1] ** 2
    disc = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
    # the smaller root as c / q (no cancellation), the larger as q / a
    q = 0.5 * (b + disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(q > 0, c / q, 0.0)
    return np.stack([lo, q / a], axis=-1)


@dataclass(frozen=True)
class InertiaGradient:
    """An identified inertia-gradient continuum (units of generated/dispersion_2d.py).

    ``C_M`` [3, 3] GPa, ``A`` [8, 8] kN, ``L`` [4, 4] mm^2, ``J`` [8, 8] mm^4, ``rho_bar`` kg/m^3;
    ``determined`` / ``fitted``: which constants came from where; ``fit``: the training set, residuals.
    """

    C_M: np.ndarray
    A: np.ndarray
    L: np.ndarray
    J: np.ndarray
    rho_bar: float
    determined: tuple[str, ...] = ("C_M", "rho_bar", "d(n)")
    fitted: tuple[str, ...] = ("A", "L", "J")
    fit: dict = field(default_factory=dict)

    def omega(self, wavevectors: np.ndarray) -> np.ndarray:
        """Acoustic branches ``omega`` [m, 2] rad/s (ascending) at ``wavevectors`` [m, 2] 1/mm."""
        k = np.asarray(wavevectors, dtype=float)
        K = gen.strain_gradient(self.C_M, self.A, k, self.rho_bar)
        M = gen.gradient_inertia(self.L, self.J, k)
        return np.sqrt(np.maximum(branch_omega2(K, M), 0.0))

    def d(self, n: np.ndarray) -> np.ndarray:
        """The model's ``k^4`` coefficients ``d_b(n)`` [m, 2] kN along unit directions ``n`` [m, 2]."""
        return model_d(self.C_M, self.A, self.L, n)

    @property
    def stable(self) -> bool:
        """Energy and inertia positive: ``C^M`` positive definite, ``A``, ``L``, ``J`` positive semi-definite."""
        return tensors_stable(self.C_M, self.A, self.L, self.J)

    def to_dict(self) -> dict:
        return {"model": "inertia_gradient", "units": {"C_M": "GPa", "A": "kN", "L": "mm^2", "J": "mm^4",
                                                       "rho_bar": "kg/m^3"},
                "C_M": self.C_M.tolist(), "A": self.A.tolist(), "L": self.L.tolist(), "J": self.J.tolist(),
                "rho_bar": self.rho_bar, "stable": self.stable, "determined": list(self.determined),
                "fitted": list(self.fitted), "fit": self.fit}


def tensors_stable(C_M, A, L, J) -> bool:
    """``C^M`` positive definite and ``A``, ``L``, ``J`` positive semi-definite (:mod:`.definite`)."""
    from grainmech.runtime.mechanics.definite import positive_definite, positive_semidefinite

    return positive_definite(C_M) and all(positive_semidefinite(T) for T in (A, L, J))


def model_d(C_M, A, L, n) -> np.ndarray:
    """``d_b(n) = a_b.(Lambda(n) - c_b L(n)).a_b`` [m, 2] kN (first-order perturbation, module docstring)."""
    n = np.asarray(n, dtype=float)
    unit = 1.0  # rho = 1 kg/m^3 in the generated K / rho: the factor 1e15 divided out below
    G = gen.cauchy(C_M, n, unit) / 1e15
    Lam = gen.strain_gradient(C_M, A, n, unit) / 1e15 - G
    Ln = gen.gradient_inertia(L, np.zeros((8, 8)), n) - np.eye(2)
    c, a = np.linalg.eigh(G)
    lam = np.einsum("mkb,mkl,mlb->mb", a, Lam, a)
    ell = np.einsum("mkb,mkl,mlb->mb", a, Ln, a)
    return lam - c * ell


def training_points(wavevectors, omega, model: str) -> tuple[np.ndarray, np.ndarray]:
    """``(k [m, 2], omega [m, 2])`` of a fit's training set, or a ValueError naming what is wrong with it."""
    k = np.asarray(wavevectors, dtype=float)
    w = np.asarray(omega, dtype=float)
    if k.ndim != 2 or k.shape[1] != 2 or w.shape != (k.shape[0], 2):
        raise ValueError(f"training wavevectors [m, 2] and omega [m, 2] expected, got {list(k.shape)}, {list(w.shape)}")
    if k.shape[0] == 0:
        raise ValueError(f"the {model} fit needs at least one training wave vector")
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise ValueError("training frequencies must be finite and positive (wave vectors with |k| > 0)")
    return k, w


def d_directions() -> np.ndarray:
    th = np.linspace(0.0, np.pi, N_D_DIRECTIONS + 1)[:-1]
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def fit_inertia_gradient(C_M: np.ndarray, rho_bar: float, d_exact: np.ndarray, wavevectors: np.ndarray,
                         omega: np.ndarray, *, diameter: float, max_nfev: int = 100) -> InertiaGradient:
    """Fit ``A``, ``L``, ``J`` (module docstring) with ``C^M`` and ``rho_bar`` fixed.

    ``d_exact`` [N_D_DIRECTIONS, 2] kN: the exact long-wave ``d`` at :func:`d_directions` (ascending c);
    ``wavevectors`` [m, 2] 1/mm and ``omega`` [m, 2] rad/s: the training points (the discrete acoustic
    branches followed by their modes, ascending pair); ``diameter`` mm sets the parameter scales.
    """
    from scipy.optimize import least_squares

    k, w = training_points(wavevectors, omega, "inertia-gradient")
    nd = d_directions()
    d_exact = np.asarray(d_exact, dtype=float)
    d_scale = float(np.max(np.abs(d_exact)))
    if not d_scale > 0:
        raise ValueError("the exact long-wave d vanishes in every direction: nothing to identify L from")
    c_scale = float(np.max(np.linalg.eigvalsh(gen.cauchy(C_M, nd, 1.0) / 1e15)))
    scales = {"A": d_scale, "L": diameter ** 2, "J": diameter ** 4}
    theta0 = start(scales)
    K_static = gen.cauchy(C_M, k, rho_bar)  # the k^2 part, reused: only A changes the stiffness

    def residuals(theta):
        T = unpack(theta, scales)
        K = K_static + (gen.strain_gradient(np.zeros((3, 3)), T["A"], k, rho_bar))
        M = gen.gradient_inertia(T["L"], T["J"], k)
        wm = np.sqrt(np.maximum(branch_omega2(K, M), 0.0))
        r_w = soft_l1((wm / w - 1.0).ravel())
        r_d = D_WEIGHT * (model_d(C_M, T["A"], T["L"], nd) - d_exact).ravel() / d_scale
        return np.concatenate([r_w, r_d, RIDGE * theta])

    sol = least_squares(residuals, theta0, method="trf", x_scale="jac", max_nfev=max_nfev)
    T = unpack(sol.x, scales)
    d_model = model_d(C_M, T["A"], T["L"], nd)
    wm = InertiaGradient(C_M, T["A"], T["L"], T["J"], rho_bar).omega(k)
    fit = {"training_points": int(k.shape[0]), "d_directions": N_D_DIRECTIONS, "d_weight": D_WEIGHT, "ridge": RIDGE,
           "max_relative_omega_error_training": float(np.max(np.abs(wm / w - 1.0))),
           "max_relative_d_residual": float(np.max(np.abs(d_model - d_exact)) / d_scale),
           "c_scale_GPa": c_scale, "evaluations": int(sol.nfev), "status": int(sol.status)}
    return InertiaGradient(np.asarray(C_M, dtype=float), T["A"], T["L"], T["J"], float(rho_bar), fit=fit)


def start(scales: dict) -> np.ndarray:
    """The deterministic start: ``L = d^2/12 I`` (the chain's inertia gradient), ``A``, ``J`` small multiples of I."""
    parts = []
    for p, f in (("A", 0.1), ("L", 1.0 / 12.0), ("J", 0.01)):
        n = SIZES[p]
        R = np.sqrt(f) * np.eye(n)
        parts.append(R[_tril(n)])
    return np.concatenate(parts)
