"""The relaxed micromorphic continuum, identified from the assembly and fitted to its acoustic branches.

Model (derive/continuum.py (e), generated/dispersion_2d.py ``relaxed_micromorphic`` and ``relaxed_inertia``;
Neff, Ghiba, Madeo, Placidi & Rosi 2014, fitted to Bloch spectra of metamaterials by d'Agostino et al. 2020):
the displacement ``u`` and a micro-distortion ``P`` (2x2), the energy::

    W = 1/2 sym(grad u - P).C_e.sym(grad u - P) + mu_c |skew(grad u - P)|^2 + 1/2 sym P.C_micro.sym P
        + 1/2 mu_e L_c^2 |Curl P|^2,

the kinetic energy ``1/2 rho_bar (|u_t|^2 + P_t.J.P_t)`` with a micro-inertia ``J`` [4, 4] mm^2 per unit mass over
``(11, 22, 12, 21)``.  Six branches: two acoustic, four optical with the cut-offs ``omega_c^2 = eig(J^-1 K_PP(0)) /
rho_bar`` at ``k = 0`` (``K_PP(0) = S^T (C_e + C_micro) S + mu_c (skew)``); the acoustic branches bend below the
optical ones, which no two-field continuum can do.

Long waves.  Eliminating ``P`` (a Schur complement) gives ``rho_bar omega^2 = c k^2 + d k^4 + ...`` with ``c`` the
Christoffel eigenvalues of the macro stiffness

    C_M = C_micro (C_e + C_micro)^-1 C_e      (Voigt, strains (11, 22, 2 12); ``mu_c`` drops out),

and, with ``K(n) = [[K_uu, G], [G^T, K0 + K2]]`` the plane-wave matrix at ``k = n``,

    d_b = a_b.(G K0^-1 K2 K0^-1 G^T - c_b G K0^-1 J K0^-1 G^T).a_b       (:func:`model_d`),

a positive semi-definite curl part minus the micro-inertia: a stable model softens (``d < 0``) through ``J``.

What the assembly determines and what is fitted (decision):

* ``C^M`` (the periodic identification) is imposed **exactly**: ``C_micro = C^M + D`` with ``D = s R_D R_D^T``
  positive definite and ``C_e = (C^M^-1 - C_micro^-1)^-1`` (springs in series), both positive definite for
  every ``D``; ``rho_bar`` is the grains' mass per cell volume.
* ``d_b(n)``: the exact long-wave coefficient (:mod:`grainmech.runtime.mechanics.longwave`) at the
  ``inertia_gradient.d_directions()``, a residual with the weight ``D_WEIGHT`` (the model's ``d`` need not
  represent it exactly; its residual is reported).
* the optical cut-offs at ``k = 0`` (:func:`discrete_cutoffs`): of the discrete spectrum at ``k = 0`` the optical
  frequencies whose modes have the largest mass-weighted overlap with the uniform micro-distortions
  ``u_g = P (x_g - x_bar)`` (the four ``P = e_i e_j`` on the grains' translations, ``x_bar`` the cell's centre of
  mass), as many as these fields span (4 on B and C, 2 on a 2-grain cell).  They are imposed **exactly**:
  ``J = (1/rho_bar) K0^1/2 Q Omega^-2 Q^T K0^1/2`` with ``Omega`` the cut-offs and ``Q`` a rotation
  (``Q = expm(skew)``), so ``eig(J^-1 K0) / rho_bar = Omega^2`` for every ``Q``; where the fields span fewer than
  four, the other cut-offs are fitted (positive).
* fitted to the discrete acoustic branches at the training wave vectors: ``D``, ``mu_c``, ``mu_e L_c^2``, ``Q``.

Stable by construction: ``C_e``, ``C_micro`` and ``J`` positive definite, ``mu_c = s t^2 > 0``,
``mu_e L_c^2 = s t^2 >= 0``; :attr:`RelaxedMicromorphic.stable` checks it on the result.  The least-squares problem
is :mod:`inertia_gradient`'s: soft-l1 relative frequency errors, the weighted ``d`` residual, a ridge, from the
deterministic ``STARTS`` (the best kept), with the Jacobian of :class:`_Problem` (Hellmann-Feynman for the
branches), run to a convergence test (``TOLERANCES``; the record's ``status`` says which).  In the fit
(:func:`follow_lines`, the training points grouped into lines by direction) and in :meth:`omega` the model's acoustic pair is the two branches with the largest displacement
share at the first ``|k| > 0``, followed along the line by mode overlap (:mod:`branches`), as the discrete pair is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.mechanics.definite import positive_definite
from grainmech.runtime.mechanics.inertia_gradient import STATUS, d_directions, soft_l1, training_points
from grainmech.runtime.mechanics.plane_wave_fit import soft_l1_slope

#: weight of the relative d residual against one relative frequency residual (as the inertia-gradient fit)
D_WEIGHT = 10.0
#: ridge on the parameters
RIDGE = 1e-3
UNIT = 1e15
#: relative singular value below which a uniform micro-distortion field counts as spanned by the others
SPAN_TOL = 1e-8
#: the deterministic starts (D = f C^M, mu_c / c_scale, mu_e L_c^2 / (c_scale d^2)); the best fit is kept
STARTS = ((1.0, 0.3, 0.1), (0.3, 1.0, 0.01))
#: rotation parameters of the micro-inertia's eigenbasis (``Q = expm(S)``, S skew 4x4)
N_Q = 6
#: stopping tolerances (scipy's ftol, xtol, gtol) and the evaluation bound, which a converged fit does not reach
TOLERANCES = {"ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
MAX_NFEV = 5000
#: relative step of the central differences of the parameter-to-constants map and of the closed-form d
#: (:class:`_Problem`): their error h^2 (truncation, smooth maps of order-one parameters) against eps / h
#: (round-off) is smallest near eps^(1/3) ~ 6e-6
FD_STEP = 6e-6


@dataclass(frozen=True)
class RelaxedMicromorphic:
    """An identified relaxed micromorphic continuum (units of generated/dispersion_2d.py).

    ``C_M``, ``C_e``, ``C_micro`` [3, 3] GPa, ``mu_c`` GPa, ``mu_e_Lc2`` GPa mm^2, ``J`` [4, 4] mm^2, ``rho_bar``
    kg/m^3; ``determined`` / ``fitted``: which constants came from where; ``fit``: the training set, residuals.
    """

    C_M: np.ndarray
    C_e: np.ndarray
    C_micro: np.ndarray
    mu_c: float
    mu_e_Lc2: float
    J: np.ndarray
    rho_bar: float
    determined: tuple[str, ...] = ("C_M", "rho_bar", "d(n)", "cut-offs")
    fitted: tuple[str, ...] = ("C_micro (C_e from C_M)", "mu_c", "mu_e_Lc2", "J eigenbasis")
    fit: dict = field(default_factory=dict)

    def branches(self, wavevectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(omega [m, 6] rad/s ascending, modes [m, 6, 6])``: the modes orthonormal in the mass metric scaled
        to the identity (``y = M^1/2 x``), the first two rows the displacement."""
        return branches_of(self.C_e, self.C_micro, self.mu_c, self.mu_e_Lc2, self.J, self.rho_bar, wavevectors)

    def omega(self, wavevectors: np.ndarray, follow: bool = True) -> np.ndarray:
        """Acoustic pair ``omega`` [m, 2] rad/s at ``wavevectors`` [m, 2] 1/mm: along a line (``follow``) the two
        branches with the largest displacement share at the first ``|k| > 0``, followed by mode overlap;
        otherwise the two with the largest displacement share at each wave vector."""
        from grainmech.runtime.mechanics import branches

        k = np.asarray(wavevectors, dtype=float)
        w, Y = self.branches(k)
        kmag = np.hypot(k[:, 0], k[:, 1])
        if not follow or not np.any(kmag > 0):
            return acoustic_by_share(w, Y)
        return branches.model_pair(w, Y, kmag)

    def cutoffs(self) -> np.ndarray:
        """The four optical cut-offs at ``k = 0``, rad/s ascending."""
        return self.branches(np.zeros((1, 2)))[0][0, 2:]

    def d(self, n: np.ndarray) -> np.ndarray:
        """The model's ``k^4`` coefficients ``d_b(n)`` [m, 2] kN along unit directions ``n`` [m, 2]."""
        return model_d(self.C_e, self.C_micro, self.mu_c, self.mu_e_Lc2, self.J, n)

    @property
    def stable(self) -> bool:
        """Energy and inertia positive: ``C_e``, ``C_micro``, ``J`` positive definite, ``mu_c > 0``,
        ``mu_e L_c^2 >= 0``, and ``C_M`` positive definite."""
        return constants_stable(self.C_e, self.C_micro, self.mu_c, self.mu_e_Lc2, self.J) and bool(
            np.linalg.eigvalsh(self.C_M).min() > 0)

    def to_dict(self) -> dict:
        return {"model": "relaxed_micromorphic",
                "units": {"C_M": "GPa", "C_e": "GPa", "C_micro": "GPa", "mu_c": "GPa", "mu_e_Lc2": "GPa mm^2",
                          "J": "mm^2", "rho_bar": "kg/m^3", "cutoffs": "rad/s"},
                "C_M": self.C_M.tolist(), "C_e": self.C_e.tolist(), "C_micro": self.C_micro.tolist(),
                "mu_c": float(self.mu_c), "mu_e_Lc2": float(self.mu_e_Lc2), "J": self.J.tolist(),
                "rho_bar": float(self.rho_bar), "cutoffs": self.cutoffs().tolist(), "stable": self.stable,
                "determined": list(self.determined), "fitted": list(self.fitted), "fit": self.fit}


def constants_stable(C_e, C_micro, mu_c, mu_e_Lc2, J) -> bool:
    """``C_e``, ``C_micro``, ``J`` positive definite, ``mu_c > 0`` and ``mu_e L_c^2 >= 0``."""
    return all(positive_definite(T) for T in (C_e, C_micro, J)) and bool(mu_c > 0 and mu_e_Lc2 >= 0)


def macro_stiffness(C_e: np.ndarray, C_micro: np.ndarray) -> np.ndarray:
    """``C_M = C_micro (C_e + C_micro)^-1 C_e`` [3, 3] GPa (Voigt, symmetrised)."""
    C = np.asarray(C_micro) @ np.linalg.solve(np.asarray(C_e) + np.asarray(C_micro), np.asarray(C_e))
    return 0.5 * (C + C.T)


def _inv_sqrt(J: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (J + J.T))
    return (V / np.sqrt(w)) @ V.T


def branches_of(C_e, C_micro, mu_c, mu_e_Lc2, J, rho_bar, wavevectors):
    """``(omega [m, 6], modes [m, 6, 6])`` of the constants (:meth:`RelaxedMicromorphic.branches`)."""
    k = np.asarray(wavevectors, dtype=float)
    K = gen.relaxed_micromorphic(C_e, C_micro, mu_c, mu_e_Lc2, k, rho_bar)
    S = np.eye(6)
    S[2:, 2:] = _inv_sqrt(np.asarray(J, dtype=float))
    w2, Y = np.linalg.eigh(S @ K @ S)
    return np.sqrt(np.maximum(w2, 0.0)), Y


def omega_slope(omega, w) -> np.ndarray:
    """The derivative ``d(omega / w) / d lambda`` [broadcast shape] of a branch clipped at zero, ``omega =
    sqrt(max(lambda, 0))`` with ``lambda = omega^2`` the eigenvalue (:func:`branches_of`) and ``w`` the reference
    frequency of the relative residual ``omega / w - 1``; the Jacobian multiplies it with ``d lambda``::

        d(omega / w) / d lambda = 1 / (2 omega w)    where omega > 0
                                = 0                  where omega = 0

    At ``omega = 0`` the rule is the left-hand derivative: ``omega = 0`` comes from ``lambda <= 0``, where the
    clipped ``omega`` is constant, so its residual does not move with ``lambda``; the right-hand one, ``1 / (2
    sqrt(lambda) w)`` as ``lambda -> 0+``, is infinite, and a least-squares step needs a finite Jacobian.  No
    warning is raised there.  ``omega`` must be finite and non-negative (a clipped square root), ``w`` finite and
    positive (a training frequency)."""
    omega, w = np.asarray(omega), np.asarray(w)
    if not np.all(np.isfinite(omega) & (omega >= 0)):
        raise ValueError(f"omega must be finite and >= 0 (a branch clipped at zero), got {omega.tolist()}")
    if not np.all(np.isfinite(w) & (w > 0)):
        raise ValueError(f"the reference frequencies w must be finite and positive, got {w.tolist()}")
    # 1 / 0 = inf where omega = 0 is computed and then discarded by the where: only that division is silenced
    with np.errstate(divide="ignore"):
        return np.where(omega > 0, 1.0 / (2.0 * omega * w), 0.0)


def acoustic_by_share(w: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The two branches [m, 2] with the largest displacement share ``|y_1|^2 + |y_2|^2``, ascending."""
    share = np.sum(Y[..., :2, :] ** 2, axis=-2)
    pick = np.sort(np.argsort(-share, axis=-1, kind="stable")[..., :2], axis=-1)
    return np.take_along_axis(w, pick, axis=-1)


def follow_lines(w: np.ndarray, Y: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The acoustic pair [m, 2] of the model's branches ``w`` [m, 6], modes ``Y`` [m, 6, 6] at wave vectors ``k``
    [m, 2] (all ``|k| > 0``) grouped into lines by direction: on each line the two branches with the largest
    displacement share at the smallest ``|k|``, followed by mode overlap (:mod:`branches`), ascending there."""
    return np.take_along_axis(w, followed_indices(Y, k), axis=1)


def followed_indices(Y: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The indices [m, 2] (into the ascending branches) of :func:`follow_lines`' pair (``branches.model_pair``'s
    rule on each line)."""
    from grainmech.runtime.mechanics import branches

    ang = np.round(np.arctan2(k[:, 1], k[:, 0]), 9)
    kmag = np.hypot(k[:, 0], k[:, 1])
    out = np.empty((k.shape[0], 2), dtype=int)
    nb = Y.shape[-1]
    for a in np.unique(ang):
        idx = np.flatnonzero(ang == a)
        idx = idx[np.argsort(kmag[idx], kind="stable")]
        share = np.sum(np.abs(Y[idx[0], :2, :]) ** 2, axis=0)
        picked = np.sort(np.argsort(-share, kind="stable")[:2])
        order = branches.follow(Y[idx], np.ones(nb), 0).take(np.tile(np.arange(nb), (idx.size, 1)))
        out[idx] = order[:, picked]
    return out


def model_d(C_e, C_micro, mu_c, mu_e_Lc2, J, n) -> np.ndarray:
    """``d_b(n) = a_b.(G K0^-1 K2 K0^-1 G^T - c_b G K0^-1 J K0^-1 G^T).a_b`` [..., m, 2] kN (module docstring), for
    constants with a common leading batch shape ``...`` (none for one model) and directions ``n`` [m, 2]."""
    n = np.asarray(n, dtype=float)
    C_e, C_micro, J = (np.asarray(x, dtype=float) for x in (C_e, C_micro, J))
    mu_c, mu_e_Lc2 = np.asarray(mu_c, dtype=float), np.asarray(mu_e_Lc2, dtype=float)
    K = gen.relaxed_micromorphic(C_e[..., None, :, :], C_micro[..., None, :, :], mu_c[..., None], mu_e_Lc2[..., None],
                                 n, 1.0) / UNIT
    K0 = gen.relaxed_micromorphic(C_e, C_micro, mu_c, mu_e_Lc2, np.zeros(2), 1.0)[..., None, 2:, 2:] / UNIT
    Kuu, G, K2 = K[..., :2, :2], K[..., :2, 2:], K[..., 2:, 2:] - K0
    X = np.linalg.solve(K0, np.swapaxes(G, -1, -2))          # K0^-1 G^T [..., m, 4, 2]
    Ch = Kuu - G @ X
    c, a = np.linalg.eigh(0.5 * (Ch + np.swapaxes(Ch, -1, -2)))
    Xt = np.swapaxes(X, -1, -2)
    Lam = Xt @ K2 @ X
    Lm = Xt @ J[..., None, :, :] @ X
    lam = np.einsum("...kb,...kl,...lb->...b", a, Lam, a)
    ell = np.einsum("...kb,...kl,...lb->...b", a, Lm, a)
    return lam - c * ell


def micro_inertia_from_cutoffs(K0: np.ndarray, cutoffs: np.ndarray, Q: np.ndarray, rho_bar: float) -> np.ndarray:
    """``J = (UNIT / rho_bar) K0^1/2 Q diag(cutoffs^-2) Q^T K0^1/2`` [4, 4] mm^2: positive definite, with the
    cut-offs (rad/s) as the optical frequencies at ``k = 0`` for every rotation ``Q``."""
    w, V = np.linalg.eigh(0.5 * (K0 + K0.T))
    R = (V * np.sqrt(w)) @ V.T
    J = (UNIT / rho_bar) * R @ Q @ np.diag(1.0 / np.asarray(cutoffs, dtype=float) ** 2) @ Q.T @ R
    return 0.5 * (J + J.T)


def _rotation(t: np.ndarray) -> np.ndarray:
    from scipy.linalg import expm

    S = np.zeros((4, 4))
    S[np.triu_indices(4, 1)] = t
    return expm(S - S.T)


def discrete_cutoffs(bs, *, k_n, k_s, k_ns=0.0, G=0.0, method="auto", above: float = 0.0) -> dict:
    """The k = 0 optical cut-offs the assembly determines (module docstring): ``{"omega": [r] rad/s, "weights": [r],
    "spectrum": [...] rad/s, "spectrum_weights": [...]}`` with ``weights`` the modes' overlap (0..1) with the uniform
    micro-distortions ``u_g = P (x_g - x_bar)``; ``r`` the number of independent such fields (at most 4).  Only
    optical frequencies above ``above`` rad/s (the top of the acoustic band the model is to follow) are eligible:
    the model couples every micro-distortion to the displacement, so a cut-off below the acoustic band would
    stop its acoustic branches there."""
    from grainmech.runtime.mechanics.dispersion import dispersion

    nb = bs.n_dofs
    disc = dispersion(None, np.zeros((1, 2)), bloch=bs, n_branches=nb, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G,
                      return_modes=True, method=method)
    U = disc.modes[0]
    s = bs.system
    g = s.dofs // 3
    x = s.centres[g]
    trans = np.flatnonzero(bs.kind == 0)
    xbar = np.average(x[trans], axis=0, weights=bs.mass[trans])
    F = np.zeros((bs.n_dofs, 4))
    for col, (i, j) in enumerate(((0, 0), (1, 1), (0, 1), (1, 0))):
        rows = bs.kind == i
        F[rows, col] = x[rows, j] - xbar[j]
    Mh = np.sqrt(bs.mass)
    Uf, sv, _ = np.linalg.svd(Mh[:, None] * F, full_matrices=False)
    r = int(np.sum(sv > SPAN_TOL * sv.max())) if sv.size and sv.max() > 0 else 0
    basis = Uf[:, :r]
    weight = np.sum(np.abs(basis.T @ (Mh[:, None] * U)) ** 2, axis=0)
    n_ac = bs.n_acoustic
    optical = np.arange(n_ac, disc.omega.shape[1])
    optical = optical[disc.omega[0, optical] > above]
    r = min(r, optical.size, 4)
    top = optical[np.argsort(-weight[optical], kind="stable")[:r]]
    top = np.sort(top)
    return {"omega": disc.omega[0, top].astype(float), "weights": weight[top].astype(float), "above": float(above),
            "spectrum": disc.omega[0].astype(float), "spectrum_weights": weight.astype(float), "span": r}


def fit_relaxed_micromorphic(C_M: np.ndarray, rho_bar: float, d_exact: np.ndarray, cutoffs: np.ndarray,
                             wavevectors: np.ndarray, omega: np.ndarray, *, diameter: float,
                             max_nfev: int = MAX_NFEV) -> RelaxedMicromorphic:
    """Fit the relaxed micromorphic continuum (module docstring) with ``C^M``, ``rho_bar`` and ``cutoffs`` exact.

    ``d_exact`` [N_D_DIRECTIONS, 2] kN at ``inertia_gradient.d_directions()``; ``cutoffs`` [r] rad/s, ``r <= 4``, the
    determined optical frequencies at ``k = 0`` (:func:`discrete_cutoffs`); ``wavevectors`` [m, 2] 1/mm and
    ``omega`` [m, 2] rad/s the training points (the discrete acoustic pair); ``diameter`` mm sets the scales.
    """
    from scipy.optimize import least_squares

    C_M = np.asarray(C_M, dtype=float)
    if C_M.shape != (3, 3):
        raise ValueError(f"the relaxed micromorphic model is 2-D: C_M must be 3x3 (Voigt 11, 22, 12), got "
                         f"{list(C_M.shape)}")
    if not np.all(np.linalg.eigvalsh(0.5 * (C_M + C_M.T)) > 0):
        raise ValueError("C_M must be positive definite: the relaxed model's C_e and C_micro are built from it")
    if not (np.isfinite(rho_bar) and rho_bar > 0):
        raise ValueError(f"rho_bar must be positive, got {rho_bar!r}")
    k, w = training_points(wavevectors, omega, "relaxed micromorphic")
    cut = np.atleast_1d(np.asarray(cutoffs, dtype=float))
    if cut.size > 4 or not np.all(np.isfinite(cut) & (cut > 0)):
        raise ValueError(f"at most four positive finite k = 0 cut-offs expected, got {cut.tolist()}")
    nd = d_directions()
    d_exact = np.asarray(d_exact, dtype=float)
    if d_exact.shape != (nd.shape[0], 2):
        raise ValueError(f"d_exact must be [{nd.shape[0]}, 2] at inertia_gradient.d_directions(), got {list(d_exact.shape)}")
    d_scale = float(np.max(np.abs(d_exact)))
    if not d_scale > 0:
        raise ValueError("the exact long-wave d vanishes in every direction: nothing to identify the micro-inertia from")
    c_scale = float(np.max(np.linalg.eigvalsh(gen.cauchy(C_M, nd, 1.0) / UNIT)))
    n_free = 4 - cut.size
    w_scale = float(cut.max()) if cut.size else float(np.sqrt(UNIT * c_scale / rho_bar) / diameter)
    LM = np.linalg.cholesky(C_M)
    Minv = np.linalg.inv(C_M)

    def unpack(theta):
        R = np.zeros((3, 3))
        R[np.tril_indices(3)] = theta[:6]
        D = LM @ R @ R.T @ LM.T
        C_micro = C_M + D
        C_e = np.linalg.inv(Minv - np.linalg.inv(C_micro))
        C_e = 0.5 * (C_e + C_e.T)
        mu_c = c_scale * theta[6] ** 2
        mu_e_Lc2 = c_scale * diameter ** 2 * theta[7] ** 2
        Q = _rotation(theta[8:8 + N_Q])
        free = w_scale * (0.5 + theta[8 + N_Q:] ** 2)
        K0 = gen.relaxed_micromorphic(C_e, C_micro, mu_c, mu_e_Lc2, np.zeros(2), 1.0)[2:, 2:] / UNIT
        J = micro_inertia_from_cutoffs(K0, np.concatenate([cut, free]), Q, rho_bar)
        return C_e, C_micro, mu_c, mu_e_Lc2, J

    problem = _Problem(unpack, rho_bar, d_exact, d_scale, nd, k, w)
    best = None
    for f_D, f_c, f_L in STARTS:
        R0 = np.sqrt(f_D) * np.eye(3)
        theta0 = np.concatenate([R0[np.tril_indices(3)], [np.sqrt(f_c), np.sqrt(f_L)], np.zeros(N_Q),
                                 np.sqrt(np.arange(1, n_free + 1, dtype=float))])
        # the parameters are of order one by construction (D, mu_c, mu_e L_c^2 scaled by C^M, c_scale and the
        # diameter; Q a rotation; the free cut-offs by w_scale): x_scale = 1
        sol = least_squares(problem.residuals, theta0, jac=problem.jacobian, method="trf", x_scale=1.0,
                            max_nfev=max_nfev, **TOLERANCES)
        if best is None or sol.cost < best.cost:
            best = sol
    C_e, C_micro, mu_c, mu_e_Lc2, J = unpack(best.x)
    wm = follow_lines(*branches_of(C_e, C_micro, mu_c, mu_e_Lc2, J, rho_bar, k), k)
    d_model = model_d(C_e, C_micro, mu_c, mu_e_Lc2, J, nd)
    fit = {"training_points": int(k.shape[0]), "d_directions": int(nd.shape[0]), "d_weight": D_WEIGHT, "ridge": RIDGE,
           "starts": len(STARTS), "cutoffs_determined_rad_s": cut.tolist(), "cutoffs_fitted": n_free,
           "max_relative_omega_error_training": float(np.max(np.abs(wm / w - 1.0))),
           "max_relative_d_residual": float(np.max(np.abs(d_model - d_exact)) / d_scale),
           "max_relative_C_M_residual": float(np.max(np.abs(macro_stiffness(C_e, C_micro) - C_M)) / np.max(np.abs(C_M))),
           "c_scale_GPa": c_scale, "parameters": int(best.x.size), "evaluations": int(best.nfev),
           "jacobian_evaluations": int(best.njev), "status": int(best.status),
           "stopped": STATUS.get(int(best.status), best.message), "cost": float(best.cost),
           "optimality": float(best.optimality), "tolerances": dict(TOLERANCES), "max_nfev": int(max_nfev)}
    return RelaxedMicromorphic(C_M, C_e, C_micro, float(mu_c), float(mu_e_Lc2), J, float(rho_bar), fit=fit)


class _Problem:
    """The residuals of :func:`fit_relaxed_micromorphic` and their Jacobian: the branches' Hellmann-Feynman
    derivatives ``d lambda = x.(dK - lambda dM).x`` (``x.M.x = 1``, ``K`` linear in ``C_e, C_micro, mu_c,
    mu_e L_c^2``, ``M = diag(I, J)``) through the derivatives of the constants with respect to the parameters;
    those (a map of 14-18 parameters to 26 numbers, through a matrix square root and exponential) and the
    closed-form ``d`` rows by central differences with the step ``FD_STEP``; the frequencies' ``d omega / d lambda``
    by :func:`omega_slope` (zero on a branch clipped at ``omega = 0``)."""

    def __init__(self, unpack, rho_bar, d_exact, d_scale, nd, k, w):
        self.unpack, self.rho_bar, self.d_exact, self.d_scale, self.nd = unpack, rho_bar, d_exact, d_scale, nd
        self.k, self.w = k, w

    def _d(self, consts):
        """The d rows [..., 2 n_d] of constants (with a leading batch shape for several parameter sets)."""
        d = model_d(*consts, self.nd) - self.d_exact
        return D_WEIGHT * d.reshape(d.shape[:-2] + (-1,)) / self.d_scale

    def _branches(self, consts):
        C_e, C_micro, mu_c, mu_e_Lc2, J = consts
        K = gen.relaxed_micromorphic(C_e, C_micro, mu_c, mu_e_Lc2, self.k, self.rho_bar)
        S = np.eye(6)
        S[2:, 2:] = _inv_sqrt(np.asarray(J, dtype=float))
        lam, Y = np.linalg.eigh(S @ K @ S)
        idx = followed_indices(Y, self.k)
        return lam, Y, S, idx

    def residuals(self, theta):
        consts = self.unpack(theta)
        lam, _, _, idx = self._branches(consts)
        wm = np.sqrt(np.maximum(np.take_along_axis(lam, idx, axis=1), 0.0))
        return np.concatenate([soft_l1((wm / self.w - 1.0).ravel()), self._d(consts), RIDGE * theta])

    def jacobian(self, theta):
        n = theta.size
        consts = self.unpack(theta)
        lam, Y, S, idx = self._branches(consts)
        h = FD_STEP
        plus = [self.unpack(theta + h * e) for e in np.eye(n)]
        minus = [self.unpack(theta - h * e) for e in np.eye(n)]
        dc = [np.array([(np.asarray(p[i], dtype=float) - np.asarray(m[i], dtype=float)) / (2 * h)
                        for p, m in zip(plus, minus)]) for i in range(5)]          # per constant [n, ...]
        dK = gen.relaxed_micromorphic(dc[0][:, None], dc[1][:, None], dc[2][:, None], dc[3][:, None],
                                      self.k[None], self.rho_bar)                   # [n, m, 6, 6]
        X = np.take_along_axis(S @ Y, idx[:, None, :], axis=2)                        # [m, 6, 2], x.M.x = 1
        lp = np.take_along_axis(lam, idx, axis=1)                                     # [m, 2]
        xKx = np.einsum("mib,pmij,mjb->mbp", X, dK, X)
        xJx = np.einsum("mib,pij,mjb->mbp", X[:, 2:, :], dc[4], X[:, 2:, :])
        dlam = xKx - lp[..., None] * xJx
        wm = np.sqrt(np.maximum(lp, 0.0))
        e = wm / self.w - 1.0
        J_w = ((soft_l1_slope(e) * omega_slope(wm, self.w))[..., None] * dlam).reshape(-1, n)
        stacked = [np.stack([np.asarray(c[i], dtype=float) for c in plus + minus]) for i in range(5)]
        d = self._d(stacked)
        J_d = ((d[:n] - d[n:]) / (2 * h)).T
        return np.concatenate([J_w, J_d, RIDGE * np.eye(n)])
