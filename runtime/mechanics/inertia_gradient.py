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

Positive definiteness is built into the parametrisation: ``A = s_A W R_A R_A^T W^T``, ``L = s_L R_L R_L^T``, ``J =
s_J W R_J R_J^T W^T`` with lower-triangular ``R`` (6x6, 4x4, 6x6) and ``W`` the embedding of the tensors symmetric
in the second and third index (:mod:`.plane_wave_fit`: the part odd in them no plane wave sees: the plain 8x8
factors have 82 parameters for the 39 combinations plane waves see, the reduced ones 52). The scales ``s`` from the
mean diameter and ``d`` make the parameters of order one, so every fitted model has a positive semi-definite energy
and a positive definite inertia (``M >= rho_bar I``): it is stable by construction, and :attr:`stable` checks it on
the result. The least-squares problem (``scipy.optimize.least_squares``, trust region, from a deterministic start,
with the analytic Jacobian: the branches' Hellmann-Feynman derivatives) minimises the relative frequency errors at
the training points, the weighted ``d`` residual and a small ridge ``RIDGE |theta|^2`` that fixes the 13
combinations plane waves do not see; the frequency residuals pass through a soft-l1 loss (:func:`soft_l1`). It runs
to a convergence test (``TOLERANCES``; the record's ``status`` says which), not to an evaluation bound: where the
optimum is a point (assembly B) its end point does not depend on the BLAS kernels' round-off; where the cost is
flat along a family of tensors that fit the training points alike (assembly A) the end point still moves along that
family (docs/dispersion.md, "Reproducibility"). Convergence takes thousands of steps: the fitted ``A`` lies on the
boundary of the positive semi-definite cone (singular), where columns of its factor vanish and the Gauss-Newton
model of the problem sees only the ridge in those directions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.mechanics import plane_wave_fit as pwf
from grainmech.runtime.mechanics.plane_wave_fit import F_SCALE, soft_l1  # noqa: F401  (re-exported)

#: directions (over half a turn) at which the exact long-wave d is imposed
N_D_DIRECTIONS = 36
#: weight of the relative d residual against one relative frequency residual
D_WEIGHT = 10.0
#: ridge on the parameters (fixes what plane waves do not determine)
RIDGE = 1e-3
#: the parameters: lower-triangular factors of the 6x6 (j, k)-symmetric A and J (plane_wave_fit: the part odd in
#: (j, k) no plane wave sees) and of the 4x4 L
SIZES = {"A": 6, "L": 4, "J": 6}
PARTS = ("A", "L", "J")
#: stopping tolerances of the least-squares problem (scipy's ftol, xtol, gtol), and the evaluation bound, which a
#: converged fit never reaches (its ``status`` is recorded; 0 would mean it stopped at the bound)
TOLERANCES = {"ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
MAX_NFEV = 20000


def unpack(theta: np.ndarray, scales: dict) -> dict:
    """``{"A", "L", "J"}``: the PSD tensors of the parameters ``theta`` (lower triangles in PARTS' order):
    ``A = s_A W R_A R_A^T W^T`` [8, 8], ``L = s_L R_L R_L^T`` [4, 4], ``J = s_J W R_J R_J^T W^T`` [8, 8]."""
    return {p: T for p, (_, T) in _factors(theta, scales).items()}


def _factors(theta: np.ndarray, scales: dict) -> dict:
    out, i = {}, 0
    for p in PARTS:
        n = SIZES[p]
        t = n * (n + 1) // 2
        R, T = pwf.from_factor(theta[i:i + t], n, scales[p])
        out[p] = (R, T if n == 4 else pwf.W @ T @ pwf.W.T)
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
    # k = 0 has no branch to fit (omega = 0 there), and on a line through it the relaxed fit would follow the pair
    # from its degenerate k = 0 modes, not in the ascending order of the data
    if not (np.all(np.isfinite(k)) and np.all(np.hypot(k[:, 0], k[:, 1]) > 0)):
        raise ValueError("training wave vectors must be finite with |k| > 0")
    return k, w


def d_directions() -> np.ndarray:
    th = np.linspace(0.0, np.pi, N_D_DIRECTIONS + 1)[:-1]
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def fit_inertia_gradient(C_M: np.ndarray, rho_bar: float, d_exact: np.ndarray, wavevectors: np.ndarray,
                         omega: np.ndarray, *, diameter: float, max_nfev: int = MAX_NFEV) -> InertiaGradient:
    """Fit ``A``, ``L``, ``J`` (module docstring) with ``C^M`` and ``rho_bar`` fixed.

    ``d_exact`` [N_D_DIRECTIONS, 2] kN: the exact long-wave ``d`` at :func:`d_directions` (ascending c);
    ``wavevectors`` [m, 2] 1/mm and ``omega`` [m, 2] rad/s: the training points (the discrete acoustic
    branches followed by their modes, ascending pair); ``diameter`` mm sets the parameter scales.
    The Jacobian is analytic (:class:`FitProblem`); the fit record says how it stopped
    (``status`` 1-4: a convergence test of :data:`TOLERANCES`; 0: the evaluation bound).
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
    problem = FitProblem(np.asarray(C_M, dtype=float), float(rho_bar), d_exact, d_scale, k, w, scales)
    # the scales s make every parameter of order one (A ~ d, L ~ diameter^2, J ~ diameter^4), so the
    # variables are scaled alike (x_scale = 1) rather than by the Jacobian's columns, which vanish in the
    # directions the ridge alone fixes and would make the trust region huge there
    sol = least_squares(problem.residuals, start(scales), jac=problem.jacobian, method="trf", x_scale=1.0,
                        max_nfev=max_nfev, **TOLERANCES)
    T = unpack(sol.x, scales)
    d_model = model_d(C_M, T["A"], T["L"], nd)
    wm = InertiaGradient(C_M, T["A"], T["L"], T["J"], rho_bar).omega(k)
    fit = {"training_points": int(k.shape[0]), "d_directions": N_D_DIRECTIONS, "d_weight": D_WEIGHT, "ridge": RIDGE,
           "parameters": int(sol.x.size), "max_relative_omega_error_training": float(np.max(np.abs(wm / w - 1.0))),
           "max_relative_d_residual": float(np.max(np.abs(d_model - d_exact)) / d_scale),
           "c_scale_GPa": c_scale, "evaluations": int(sol.nfev), "jacobian_evaluations": int(sol.njev),
           "status": int(sol.status), "stopped": STATUS.get(int(sol.status), sol.message), "cost": float(sol.cost),
           "optimality": float(sol.optimality), "tolerances": dict(TOLERANCES), "max_nfev": int(max_nfev)}
    return InertiaGradient(np.asarray(C_M, dtype=float), T["A"], T["L"], T["J"], float(rho_bar), fit=fit)


#: scipy's least_squares status, in the fit record
STATUS = {0: "the evaluation bound max_nfev (not converged)", 1: "gtol (gradient)", 2: "ftol (cost)",
          3: "xtol (step)", 4: "ftol and xtol"}


class FitProblem:
    """The residuals of the fit (soft-l1 relative frequency errors, weighted relative ``d`` residuals, the ridge)
    and their analytic Jacobian: the branches' Hellmann-Feynman derivatives (plane_wave_fit) through the linear
    maps ``A -> K``, ``(L, J) -> M`` and the Cholesky factors."""

    def __init__(self, C_M, rho_bar, d_exact, d_scale, k, w, scales):
        self.C_M, self.rho_bar, self.d_exact, self.d_scale = C_M, rho_bar, d_exact, d_scale
        self.k, self.w, self.scales = k, w, scales
        self.unit = 1e15 / rho_bar
        self.K_static = gen.cauchy(C_M, k, rho_bar)  # the k^2 part, reused: only A changes the stiffness
        # the plane-wave maps of the tensors (plane_wave_fit), fixed by the training wave vectors
        self.Z, self.U = pwf.second_gradient_maps(k), pwf.velocity_gradient_maps(k)
        nd = d_directions()
        # the d residual is linear in A and L: the Christoffel pairs of C^M along nd are fixed
        c, a = np.linalg.eigh(gen.cauchy(C_M, nd, 1.0) / 1e15)
        self.c_nd = c
        self.z_nd = np.swapaxes(pwf.second_gradient_maps(nd) @ a, 1, 2)        # [n, b, 6]
        self.u_nd = np.swapaxes(pwf.velocity_gradient_maps(nd) @ a, 1, 2)      # [n, b, 4]
        self._at = None

    def _branches(self, theta):
        if self._at is not None and np.array_equal(self._at[0], theta):
            return self._at[1]
        R = _cholesky_factors(theta)
        s = self.scales
        A6, L, J6 = (s[p] * (R[p] @ R[p].T) for p in PARTS)
        K = self.K_static + self.unit * pwf.quadratic_maps(self.Z, A6)
        M = np.eye(2) + pwf.quadratic_maps(self.U, L) + pwf.quadratic_maps(self.Z, J6)
        lam = branch_omega2(K, M)
        a = pwf.eigenpairs_2x2(K, M, lam)
        out = (R, (A6, L, J6), np.sqrt(np.maximum(lam, 0.0)), lam, a)
        self._at = (theta.copy(), out)
        return out

    def residuals(self, theta):
        _, (A6, L, _), wm, _, _ = self._branches(theta)
        r_w = soft_l1((wm / self.w - 1.0).ravel())
        lam = np.einsum("nbp,pq,nbq->nb", self.z_nd, A6, self.z_nd)
        ell = np.einsum("nbp,pq,nbq->nb", self.u_nd, L, self.u_nd)
        r_d = D_WEIGHT * (lam - self.c_nd * ell - self.d_exact).ravel() / self.d_scale
        return np.concatenate([r_w, r_d, RIDGE * theta])

    def jacobian(self, theta):
        R, _, wm, lam, a = self._branches(theta)
        s = self.scales
        z = np.swapaxes(self.Z @ a, 1, 2)        # [m, b, 6]
        u = np.swapaxes(self.U @ a, 1, 2)        # [m, b, 4]
        # d lambda = a.(dK - lambda dM).a with K = K_static + unit z.A6.z, M = 1 + u.L.u + z.J6.z
        dlam = np.concatenate([self.unit * pwf.cholesky_gradient(z, R["A"], s["A"]),
                               -lam[..., None] * pwf.cholesky_gradient(u, R["L"], s["L"]),
                               -lam[..., None] * pwf.cholesky_gradient(z, R["J"], s["J"])], axis=-1)
        e = wm / self.w - 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            dw = np.where(wm > 0, 1.0 / (2.0 * wm * self.w), 0.0)   # d(omega/w)/d lambda
        J_w = (pwf.soft_l1_slope(e) * dw)[..., None] * dlam
        f = D_WEIGHT / self.d_scale
        J_d = np.concatenate([f * pwf.cholesky_gradient(self.z_nd, R["A"], s["A"]),
                              -f * self.c_nd[..., None] * pwf.cholesky_gradient(self.u_nd, R["L"], s["L"]),
                              np.zeros(self.z_nd.shape[:2] + (21,))], axis=-1)
        return np.concatenate([J_w.reshape(-1, theta.size), J_d.reshape(-1, theta.size),
                               RIDGE * np.eye(theta.size)])


def _cholesky_factors(theta: np.ndarray) -> dict:
    """``{"A", "L", "J"}``: the lower-triangular factors of the parameters (PARTS' order)."""
    out, i = {}, 0
    for p in PARTS:
        n = SIZES[p]
        t = n * (n + 1) // 2
        out[p] = pwf.from_factor(theta[i:i + t], n, 1.0)[0]
        i += t
    return out


def start(scales: dict) -> np.ndarray:
    """The deterministic start: ``L = d^2/12 I`` (the chain's inertia gradient), ``A``, ``J`` small multiples of
    the 6x6 identity (``W W^T`` in the 8x8 order)."""
    parts = []
    for p, f in (("A", 0.1), ("L", 1.0 / 12.0), ("J", 0.01)):
        n = SIZES[p]
        R = np.sqrt(f) * np.eye(n)
        parts.append(R[np.tril_indices(n)])
    return np.concatenate(parts)
