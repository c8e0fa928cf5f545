"""Candidate laws of an ensemble's size and wave-number dependence, with intervals and a model comparison.

Issue #26 asks whether the long-wave gradient constant ``d`` of a disordered packing
(``rho omega^2 = c k^2 + d k^4``, docs/dispersion.md) is a material constant.  In a disordered medium
long waves are scattered by the elastic heterogeneity: Rayleigh damping ``Gamma ~ k^(D+1)``, in
amorphous solids with a logarithmic enhancement ``-k^(D+1) ln k`` (Gelin, Tanaka, Lemaitre 2016),
and the real part carries the matching non-analytic term, so a ``k^4`` coefficient measured on a
cell of width ``L`` can grow without bound with ``L`` in 2-D.  This module fits the laws that tell
these apart.

**d(L)** over cell sizes (:func:`fit_size_laws`), by weighted least squares on the per-size means
``y_i`` with weights ``n_i``, the seeds of size ``i`` (the least squares of the per-seed values), and
``sem_i``, the standard error over those seeds, as each mean's uncertainty:

* ``constant``: ``d = a``;
* ``log``:      ``d = a + b ln L``;
* ``power``:    ``d = a + b L^p``, ``|p|`` in ``[P_MIN, P_MAX]`` (``p -> 0`` is the log law).

Intervals (95 %, :data:`~grainmech.runtime.ensembles.stats.CONFIDENCE`).  A parameter of a law linear in
its parameters is a weighted sum ``theta = sum_i g_i y_i`` of the means, with variance
``sum_i g_i^2 sem_i^2`` whatever the scatter at each size; each ``sem_i^2`` is an estimate with
``n_i - 1`` degrees of freedom, so the
interval is ``theta +- t_{0.975, nu} se`` with the Welch-Satterthwaite
``nu = (sum_i g_i^2 sem_i^2)^2 / sum_i (g_i^2 sem_i^2)^2 / (n_i - 1)`` (t-based: with three or four
sizes the residual scatter about the law has one or two degrees of freedom, too few to estimate the
noise from, while the seeds measure it at every size).  Decision: not the weights ``1 / sem_i^2``,
which are estimates themselves: with them the interval of the log law's ``b`` covered the truth in
0.92 of 2000 draws (4 sizes, 8 seeds, one size twice as noisy), with ``n_i`` in 0.947
(``tests/test_laws.py`` checks the coverage).  The power law's ``a``, ``b`` use the same rule on
its linearisation at the optimum; its exponent ``p`` has a profile interval
``{p : chi2(p) <= chi2_min + chi2_{1, 0.95}}`` (``chi2(p)`` with ``a``, ``b`` fitted at fixed ``p``, a linear
problem), because ``b L^p`` is far from linear in ``p`` when ``b`` is small; a bound of that
set at the edge of the searched range is open (None).

Comparison: ``chi2 = sum_i (y_i - f(L_i))^2 / sem_i^2`` (approximately chi-square: the ``sem_i`` are estimates) with ``m - k`` degrees of freedom and its p-value (a
law is rejected below ``1 - CONFIDENCE``), ``AICc = chi2 + 2k + 2k(k+1)/(m-k-1)`` (None when
``m <= k + 1``), ``BIC = chi2 + k ln m``, and the leave-one-size-out error
``mean_i ((y_i - f_{-i}(L_i)) / sem_i)^2`` of the law fitted without size ``i`` (None when the other
sizes cannot determine it).  Verdict: ``"converges"`` only when the constant law is not rejected and
the slope ``b`` of every slope-bearing law is consistent with 0 within its interval; otherwise the
law of least BIC is named (``"log"``, ``"power"``; ``"undecided"`` when that is the constant law while
a slope excludes 0), with the numbers in ``reason``, which also says where the named law goes: a log law
grows or falls without bound, a power law tends to its ``a`` when the interval of ``p`` lies below 0 and
grows when it lies above.  Decision: only a law with a degree of freedom to spare that is not rejected
can be preferred.  A law with as many parameters as sizes (the power law on three sizes) passes
through every mean; its chi2 is zero up to round-off and its BIC always wins, which would name
"power" for any data. When every law that can be compared is rejected the verdict is "undecided"
(more sizes are needed), and ``preferred`` is ``"none"``; so it is when the preferred law's slope ``b``
has an interval that holds 0 (the constant law is rejected, but no trend is resolved).

**Gamma(k)** (:func:`fit_damping_laws`) on log axes, ``y = ln Gamma`` with ``sigma_y = sigma / Gamma``:

* ``rayleigh``:     ``Gamma = a k^(D+1)``;
* ``log_enhanced``: ``Gamma = k^(D+1) (a - b ln k)`` (Gauss-Newton from the linear fit of
  ``Gamma / k^(D+1) = a - b ln k``);
* ``free``:         ``Gamma = a k^p``.

``sigma`` is taken as the scale of each point's error, not as exact: the parameter covariance
``(J^T W J)^-1`` is multiplied by ``max(1, chi2 / (m - k))`` (an excess scatter widens the intervals
instead of being ignored) and the interval is t-based with ``m - k`` degrees of freedom.  Results are
frozen dataclasses with strict-JSON ``to_dict()``.  numpy and scipy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grainmech.runtime.ensembles.stats import CONFIDENCE

#: the fewest sizes (wave numbers) a comparison takes: the power law has three parameters
MIN_POINTS = 3
#: the range of the power law's exponent ``|p|`` (``p -> 0`` is the log law; beyond 4 no cell-size law is plausible)
P_MIN, P_MAX = 0.02, 4.0
#: points of the exponent grid of the profile (each one weighted linear solve)
N_GRID = 797
#: the level below which a law's chi2 p-value rejects it
ALPHA = 1.0 - CONFIDENCE
#: the power law's exponent column ``b L^p ln L`` of its linearisation is dropped (p undetermined) when
#: ``|b|`` is at or below this fraction of its standard error at fixed ``p``: constant data give a ``b`` of
#: round-off size (about ``eps |y| / sem``, 1e-14 of it), whose column a rank test at machine precision keeps
#: or drops by the last bits of the CPU's arithmetic, while any slope the data can tell from 0 is many
#: orders above the fraction; the test is on ``b`` against its own resolution, not on the column's scale,
#: which follows ``L^p``
SLOPE_RTOL = 1e-8


@dataclass(frozen=True)
class LawFit:
    """One fitted law.

    name, formula: the law and its formula; params, values [k], ci_low, ci_high [k]: its parameters and their
    intervals (None: an open bound); interval: how the intervals were made.  chi2, dof, p_value: the fit's
    chi-square against the uncertainties, its degrees of freedom and p-value (None without dof); aicc, bic,
    loo: the comparison (AICc None when ``m <= k + 1``; loo the leave-one-out error, None when undetermined).
    """

    name: str
    formula: str
    params: tuple[str, ...]
    values: tuple[float, ...]
    ci_low: tuple[float | None, ...]
    ci_high: tuple[float | None, ...]
    interval: str
    chi2: float
    dof: int
    p_value: float | None
    aicc: float | None
    bic: float
    loo: float | None

    def value(self, param: str) -> float:
        return self.values[self.params.index(param)]

    def contains(self, param: str, x: float) -> bool:
        """True when ``x`` lies in the interval of ``param`` (an open bound contains everything beyond)."""
        i = self.params.index(param)
        lo, hi = self.ci_low[i], self.ci_high[i]
        return (lo is None or lo <= x) and (hi is None or x <= hi)

    def to_dict(self) -> dict:
        return {"name": self.name, "formula": self.formula,
                "params": {p: {"value": v, "ci_low": lo, "ci_high": hi}
                           for p, v, lo, hi in zip(self.params, self.values, self.ci_low, self.ci_high)},
                "interval": self.interval, "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
                "aicc": self.aicc, "bic": self.bic, "loo": self.loo}


@dataclass(frozen=True)
class SizeLaws:
    """The laws of a quantity over cell sizes (:func:`fit_size_laws`).

    L, mean, sem [m] and n [m]: the sizes, per-size means, standard errors and seeds; fits: the laws;
    preferred: the law of least BIC among those with a degree of freedom to spare and not rejected ("none"
    when there is no such law); verdict: "converges", "log", "power" or "undecided"; reason: why, with the
    numbers.
    """

    L: tuple[float, ...]
    mean: tuple[float, ...]
    sem: tuple[float, ...]
    n: tuple[int, ...]
    fits: tuple[LawFit, ...]
    preferred: str
    verdict: str
    reason: str

    def fit(self, name: str) -> LawFit:
        return next(f for f in self.fits if f.name == name)

    def to_dict(self) -> dict:
        return {"L": list(self.L), "mean": list(self.mean), "sem": list(self.sem), "n": list(self.n),
                "confidence": CONFIDENCE, "fits": {f.name: f.to_dict() for f in self.fits},
                "preferred": self.preferred, "verdict": self.verdict, "reason": self.reason}


@dataclass(frozen=True)
class DampingLaws:
    """The laws of a damping ``Gamma(k)`` (:func:`fit_damping_laws`).

    dim: D; k, gamma, sigma [m]: the data (1/mm, rad/s); fits; preferred: the law of least BIC;
    rayleigh_exponent_consistent: the free exponent's interval contains D + 1; log_term: the
    log-enhanced law's ``b`` excludes 0 (positive: an enhancement); reason: the numbers.
    """

    dim: int
    k: tuple[float, ...]
    gamma: tuple[float, ...]
    sigma: tuple[float, ...]
    fits: tuple[LawFit, ...]
    preferred: str
    rayleigh_exponent_consistent: bool
    log_term: bool
    reason: str

    def fit(self, name: str) -> LawFit:
        return next(f for f in self.fits if f.name == name)

    def to_dict(self) -> dict:
        return {"dim": self.dim, "k": list(self.k), "gamma": list(self.gamma), "sigma": list(self.sigma),
                "confidence": CONFIDENCE, "fits": {f.name: f.to_dict() for f in self.fits},
                "preferred": self.preferred, "rayleigh_exponent_consistent": self.rayleigh_exponent_consistent,
                "log_term": self.log_term, "reason": self.reason}


# ----------------------------------------------------------------------------- checks

def _vector(name: str, x, m: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, got {x!r}") from None
    if a.ndim != 1 or (m is not None and a.size != m):
        raise ValueError(f"{name} must be a 1-D array" + (f" of {m} values" if m is not None else "")
                         + f", got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name} has a non-finite value {float(a[bad[0]])!r} at index {bad[0]}")
    return a


def _positive(name: str, a: np.ndarray) -> None:
    bad = np.flatnonzero(a <= 0)
    if bad.size:
        raise ValueError(f"{name} must be > 0, got {float(a[bad[0]])!r} at index {bad[0]}")


def _abscissa(name: str, x, what: str) -> np.ndarray:
    a = _vector(name, x)
    if a.size < MIN_POINTS:
        raise ValueError(f"{name}: at least {MIN_POINTS} {what} are needed to compare the laws (the power law has "
                         f"3 parameters), got {a.size}")
    _positive(name, a)
    if np.unique(a).size != a.size:
        raise ValueError(f"{name} must be distinct, got {a.tolist()}")
    return a


# ----------------------------------------------------------------------------- weighted least squares

def wls(X: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Weighted least squares of ``y`` [m] on the columns of ``X`` [m, k] with weights ``w`` [m]:
    ``(beta [k], (X^T W X)^-1 [k, k], chi2)``, solved through the QR factors of ``sqrt(W) X``."""
    s = np.sqrt(w)
    Q, R = np.linalg.qr(X * s[:, None])
    beta = np.linalg.solve(R, Q.T @ (y * s))
    Rinv = np.linalg.inv(R)
    r = y - X @ beta
    return beta, Rinv @ Rinv.T, float(np.sum(w * r * r))


def satterthwaite(g: np.ndarray, var: np.ndarray, n: np.ndarray) -> float:
    """Welch-Satterthwaite degrees of freedom of ``sum_i g_i y_i`` whose ``var_i`` [m] are estimates with
    ``n_i - 1`` degrees of freedom."""
    u = g * g * var
    return float(np.sum(u) ** 2 / np.sum(u * u / (n - 1)))


def _t(nu: float) -> float:
    from scipy.stats import t as student_t

    return float(student_t.ppf(0.5 + CONFIDENCE / 2, nu))


def _criteria(chi2: float, k: int, m: int) -> tuple[int, float | None, float | None, float]:
    from scipy.stats import chi2 as chi2_dist

    dof = m - k
    p = float(chi2_dist.sf(chi2, dof)) if dof > 0 else None
    aicc = chi2 + 2 * k + 2 * k * (k + 1) / (m - k - 1) if m - k - 1 > 0 else None
    return dof, p, aicc, chi2 + k * math.log(m)


# ----------------------------------------------------------------------------- d(L)

def _linear_size_law(X, y, var, n):
    """(beta, half-widths, chi2) of a law linear in its parameters: weights ``n``, the variance of
    ``beta = G y`` from the per-size ``var`` (module docstring), Satterthwaite t intervals."""
    beta, _, _ = wls(X, y, n)
    G = np.linalg.solve(X.T @ (X * n[:, None]), (X * n[:, None]).T)        # beta = G y
    hw = np.array([_t(satterthwaite(G[j], var, n)) * math.sqrt(np.sum(G[j] ** 2 * var)) for j in range(X.shape[1])])
    r = y - X @ beta
    return beta, hw, float(np.sum(r * r / var))


def _power_design(L, p):
    return np.stack([np.ones_like(L), L ** p], axis=1)


def power_profile(L, y, var, n, p_grid) -> np.ndarray:
    """chi2 ``sum (y - a - b L^p)^2 / var`` of ``a + b L^p`` at each exponent of ``p_grid`` [g], ``a``, ``b`` fitted
    with the weights ``n`` (exactly: at fixed ``p`` a straight line in ``x = L^p``, all exponents at once)."""
    x = L[None, :] ** np.asarray(p_grid, dtype=float)[:, None]          # [g, m]
    w = n / n.sum()
    xc = x - (x @ w)[:, None]
    yc = y - w @ y
    b = (xc * w) @ yc / np.sum(xc * xc * w, axis=1)
    r = yc[None, :] - b[:, None] * xc
    return np.sum(r * r / var, axis=1)


def exponent_grid() -> np.ndarray:
    """The exponents searched by the power law: ``|p|`` in ``[P_MIN, P_MAX]``, both signs."""
    half = np.geomspace(P_MIN, P_MAX, (N_GRID + 1) // 2)
    return np.concatenate([-half[::-1], half])


def _power_fit(L, y, var, n):
    """(a, b, p), their intervals and chi2 of ``a + b L^p`` (module docstring)."""
    from scipy.optimize import minimize_scalar
    from scipy.stats import chi2 as chi2_dist

    grid = exponent_grid()
    prof = power_profile(L, y, var, n, grid)
    i = int(np.argmin(prof))
    p, chi2 = grid[i], prof[i]
    lo_b, hi_b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    if np.sign(lo_b) == np.sign(hi_b) and lo_b < hi_b:
        r = minimize_scalar(lambda q: power_profile(L, y, var, n, [q])[0], bounds=(lo_b, hi_b), method="bounded",
                            options={"xatol": 1e-10})
        if r.fun < chi2:
            p, chi2 = float(r.x), float(r.fun)
    (a, b), _, _ = wls(_power_design(L, p), y, n)
    J = np.stack([np.ones_like(L), L ** p, b * L ** p * np.log(L)], axis=1)
    sw = np.sqrt(n)
    G = np.linalg.pinv(J[:, :2] * sw[:, None]) * sw[None, :]          # (a, b) at fixed p: beta = G y
    if abs(b) > SLOPE_RTOL * math.sqrt(np.sum(G[1] ** 2 * var)):
        G = np.linalg.pinv(J * sw[:, None]) * sw[None, :]             # with p: the linearised beta = G y
    # else b = 0 to round-off: p undetermined, (a, b) at the best p
    ab = [_t(satterthwaite(G[j], var, n)) * math.sqrt(np.sum(G[j] ** 2 * var)) for j in range(2)]
    inside = prof <= chi2 + float(chi2_dist.ppf(CONFIDENCE, 1))
    idx = np.flatnonzero(inside)
    if idx.size == 0:                      # narrower than the grid's spacing: the neighbouring grid points bound it
        p_lo, p_hi = float(lo_b), float(hi_b)
    else:
        p_lo = None if idx[0] == 0 else float(grid[max(idx[0] - 1, 0)])
        p_hi = None if idx[-1] == grid.size - 1 else float(grid[min(idx[-1] + 1, grid.size - 1)])
    return (a, b, p), (a - ab[0], b - ab[1], min(p_lo, p) if p_lo is not None else None), \
        (a + ab[0], b + ab[1], max(p_hi, p) if p_hi is not None else None), float(chi2)


SIZE_LAWS = {"constant": ("d = a", ("a",)), "log": ("d = a + b ln L", ("a", "b")),
             "power": ("d = a + b L^p", ("a", "b", "p"))}
SIZE_INTERVALS = {"constant": "t (Welch-Satterthwaite dof)", "log": "t (Welch-Satterthwaite dof)",
                  "power": "a, b: t (Welch-Satterthwaite dof) of the linearisation; p: profile chi2 + 3.84"}


def _size_law(name, L, y, var, n):
    """(values, ci_low, ci_high, chi2) of one law of :data:`SIZE_LAWS` on the sizes given."""
    if name == "power":
        return _power_fit(L, y, var, n)
    X = np.ones((L.size, 1)) if name == "constant" else np.stack([np.ones_like(L), np.log(L)], axis=1)
    beta, hw, chi2 = _linear_size_law(X, y, var, n)
    return tuple(beta), tuple(beta - hw), tuple(beta + hw), chi2


def _predict(name, values, L):
    if name == "constant":
        return np.full_like(L, values[0])
    if name == "log":
        return values[0] + values[1] * np.log(L)
    return values[0] + values[1] * L ** values[2]


def _loo(name, L, y, var, n) -> float | None:
    k = len(SIZE_LAWS[name][1])
    if L.size - 1 < k:
        return None
    err = []
    for i in range(L.size):
        keep = np.arange(L.size) != i
        vals = _size_law(name, L[keep], y[keep], var[keep], n[keep])[0]
        err.append((y[i] - _predict(name, vals, L[i:i + 1])[0]) ** 2 / var[i])
    return float(np.mean(err))


def fit_size_laws(L, mean, sem, n) -> SizeLaws:
    """The laws of a quantity over cell sizes ``L`` [m] (> 0, distinct, at least 3) from its per-size
    ``mean`` [m], standard error ``sem`` [m] (> 0) over ``n`` [m] seeds (integers >= 2): module docstring."""
    L = _abscissa("L", L, "cell sizes")
    y = _vector("mean", mean, L.size)
    s = _vector("sem", sem, L.size)
    _positive("sem", s)
    nn = _vector("n", n, L.size)
    if np.any(nn != np.round(nn)) or np.any(nn < 2):
        raise ValueError(f"n must be integers >= 2 (seeds per size; one seed gives no standard error), got "
                         f"{nn.tolist()}")
    var = s * s
    fits = []
    for name, (formula, params) in SIZE_LAWS.items():
        vals, lo, hi, chi2 = _size_law(name, L, y, var, nn)
        dof, p, aicc, bic = _criteria(chi2, len(params), L.size)
        fits.append(LawFit(name=name, formula=formula, params=params, values=tuple(map(float, vals)),
                           ci_low=tuple(None if v is None else float(v) for v in lo),
                           ci_high=tuple(None if v is None else float(v) for v in hi),
                           interval=SIZE_INTERVALS[name], chi2=chi2, dof=dof, p_value=p, aicc=aicc, bic=bic,
                           loo=_loo(name, L, y, var, nn)))
    preferred, verdict, reason = size_verdict(fits)
    return SizeLaws(L=tuple(L.tolist()), mean=tuple(y.tolist()), sem=tuple(s.tolist()),
                    n=tuple(int(v) for v in nn), fits=tuple(fits), preferred=preferred, verdict=verdict,
                    reason=reason)


def fit_size_laws_from_samples(L, samples) -> SizeLaws:
    """:func:`fit_size_laws` from the per-seed values ``samples`` (one 1-D array per size, at least 2 each)."""
    groups = [_vector(f"samples[{i}]", x) for i, x in enumerate(samples)]
    for i, g in enumerate(groups):
        if g.size < 2:
            raise ValueError(f"samples[{i}]: at least 2 seeds per size are needed for a standard error, got {g.size}")
    return fit_size_laws(L, [g.mean() for g in groups], [g.std(ddof=1) / math.sqrt(g.size) for g in groups],
                         [g.size for g in groups])


def _fmt(x) -> str:
    return "open" if x is None else f"{x:.4g}"


def _candidates(fits) -> list:
    """The laws that can be preferred: at least one degree of freedom to spare (a law with as many
    parameters as sizes passes through every mean, so its chi2 and BIC say nothing of the data) and not
    rejected (chi2 p-value at or above ``ALPHA``)."""
    return [f for f in fits if f.dof >= 1 and f.p_value is not None and f.p_value >= ALPHA]


def _trend(f) -> str:
    """Words for the preferred slope-bearing law ``f``: which way it goes and whether it has a limit."""
    b = f.value("b")
    if f.name == "log":
        return f"grows without bound as b ln L (b = {b:.4g})" if b > 0 else f"falls without bound as b ln L (b = {b:.4g})"
    i = f.params.index("p")
    p, hi, lo = f.values[i], f.ci_high[i], f.ci_low[i]
    if hi is not None and hi < 0:
        j = f.params.index("a")
        return (f"tends to a = {f.values[j]:.4g} [{_fmt(f.ci_low[j])}, {_fmt(f.ci_high[j])}] as L^p "
                f"(p = {p:.3g}, its interval below 0)")
    if lo is not None and lo > 0:
        return f"grows without bound as L^p (p = {p:.3g}, its interval above 0)"
    return f"p = {p:.3g}, whose interval does not fix the sign: a limit is not decided"


def size_verdict(fits) -> tuple[str, str, str]:
    """(preferred, verdict, reason) of the laws ``fits`` (module docstring).

    preferred: the law of least BIC among :func:`_candidates` (those with a degree of freedom to spare and
    not rejected), or ``"none"`` when every such law is rejected; verdict: ``"converges"`` when the constant
    law is not rejected and every slope's interval holds 0, else the preferred law's name (``"undecided"``
    when that is the constant law, when there is none, or when its slope's interval holds 0), with the
    direction and limit in ``reason``.
    """
    by = {f.name: f for f in fits}
    const = by["constant"]
    rejected = const.p_value is not None and const.p_value < ALPHA
    slopes = {name: by[name].contains("b", 0.0) for name in ("log", "power") if name in by}
    candidates = _candidates(fits)
    preferred = min(candidates, key=lambda f: f.bic).name if candidates else "none"
    parts = [f"constant: chi2 = {const.chi2:.3g} ({const.dof} dof, p = {_fmt(const.p_value)})"]
    for name in slopes:
        f = by[name]
        i = f.params.index("b")
        extra = (f", p = {f.value('p'):.3g} [{_fmt(f.ci_low[2])}, {_fmt(f.ci_high[2])}]" if name == "power" else "")
        parts.append(f"{name}: b = {f.values[i]:.4g} [{_fmt(f.ci_low[i])}, {_fmt(f.ci_high[i])}]{extra}")
    parts.append("BIC " + ", ".join(f"{f.name} {f.bic:.3g}" for f in fits))
    saturated = [f.name for f in fits if f.dof < 1]
    if saturated:
        parts.append(f"{', '.join(saturated)}: no degree of freedom to spare, so not compared")
    if not rejected and all(slopes.values()):
        verdict = "converges"
    elif preferred == "none":
        verdict = "undecided"
        parts.append(f"every law with a degree of freedom to spare is rejected (p < {ALPHA:.2g}): "
                     "more sizes are needed")
    elif preferred == "constant":
        verdict = "undecided"
    elif by[preferred].contains("b", 0.0):
        verdict = "undecided"
        parts.append(f"{preferred}: the interval of b holds 0, so the constant law's rejection is not "
                     "resolved into a trend")
    else:
        verdict = preferred
        parts.append(f"{preferred}: {_trend(by[preferred])}")
    return preferred, verdict, "; ".join(parts)


# ----------------------------------------------------------------------------- Gamma(k)

DAMPING_LAWS = {"rayleigh": "Gamma = a k^(D+1)", "log_enhanced": "Gamma = k^(D+1) (a - b ln k)",
                "free": "Gamma = a k^p"}
DAMPING_INTERVAL = "t (m - k dof), covariance times max(1, chi2 / dof)"


def _scaled_intervals(values, cov, chi2, dof):
    scale = max(1.0, chi2 / dof) if dof > 0 else 1.0
    t = _t(dof) if dof > 0 else math.inf
    hw = np.array([t * math.sqrt(scale * max(cov[j, j], 0.0)) for j in range(len(values))])
    return np.asarray(values) - hw, np.asarray(values) + hw


def _damping_fit(name, k, y, sy, D):
    """(params, values, ci_low, ci_high, chi2) of one law of :data:`DAMPING_LAWS` on log axes."""
    from scipy.optimize import least_squares

    w = 1.0 / (sy * sy)
    lk = np.log(k)
    m = k.size
    if name == "rayleigh":
        (la,), cov, chi2 = wls(np.ones((m, 1)), y - (D + 1) * lk, w)
        lo, hi = _scaled_intervals([la], cov, chi2, m - 1)
        return ("a",), (math.exp(la),), (math.exp(lo[0]),), (math.exp(hi[0]),), chi2
    if name == "free":
        (la, p), cov, chi2 = wls(np.stack([np.ones(m), lk], axis=1), y, w)
        lo, hi = _scaled_intervals([la, p], cov, chi2, m - 2)
        return ("a", "p"), (math.exp(la), p), (math.exp(lo[0]), lo[1]), (math.exp(hi[0]), hi[1]), chi2
    # log_enhanced: start from the linear fit of z = Gamma / k^(D+1) = a - b ln k (sigma_z = z sigma_y)
    z = np.exp(y - (D + 1) * lk)
    (a0, mb0), _, _ = wls(np.stack([np.ones(m), lk], axis=1), z, 1.0 / (z * sy) ** 2)
    x0 = np.array([a0, -mb0])
    if np.any(x0[0] - x0[1] * lk <= 0):
        x0 = np.array([float(np.average(z, weights=1.0 / (z * sy) ** 2)), 0.0])
    scale = max(abs(x0[0]), 1e-300)

    def resid(x):
        g = x[0] - x[1] * lk
        return (y - (D + 1) * lk - np.log(np.maximum(g, 1e-300 * scale))) / sy

    r = least_squares(lambda u: resid(u * scale), x0 / scale, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    x = r.x * scale
    g = x[0] - x[1] * lk
    J = np.stack([1.0 / g, -lk / g], axis=1)             # d ln(a - b ln k) / d(a, b)
    cov = np.linalg.pinv(J.T @ (J * w[:, None]))
    chi2 = float(np.sum(resid(x) ** 2))
    lo, hi = _scaled_intervals(x, cov, chi2, m - 2)
    return ("a", "b"), tuple(x), tuple(lo), tuple(hi), chi2


def fit_damping_laws(k, gamma, sigma, dim: int) -> DampingLaws:
    """The laws of a damping ``gamma`` [m] (rad/s, > 0) with uncertainties ``sigma`` [m] (> 0) at wave numbers
    ``k`` [m] (1/mm, > 0, distinct, at least 3) in ``dim`` = 2 or 3 dimensions: module docstring."""
    if dim not in (2, 3) or isinstance(dim, bool):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    k = _abscissa("k", k, "wave numbers")
    gm = _vector("gamma", gamma, k.size)
    _positive("gamma", gm)
    s = _vector("sigma", sigma, k.size)
    _positive("sigma", s)
    y, sy = np.log(gm), s / gm
    fits = []
    for name, formula in DAMPING_LAWS.items():
        params, vals, lo, hi, chi2 = _damping_fit(name, k, y, sy, dim)
        dof, p, aicc, bic = _criteria(chi2, len(params), k.size)
        fits.append(LawFit(name=name, formula=formula.replace("D+1", str(dim + 1)), params=params,
                           values=tuple(map(float, vals)), ci_low=tuple(map(float, lo)), ci_high=tuple(map(float, hi)),
                           interval=DAMPING_INTERVAL, chi2=chi2, dof=dof, p_value=p, aicc=aicc, bic=bic, loo=None))
    by = {f.name: f for f in fits}
    free, enh = by["free"], by["log_enhanced"]
    preferred = min(fits, key=lambda f: f.bic).name
    consistent = free.contains("p", dim + 1.0)
    log_term = not enh.contains("b", 0.0)
    reason = (f"free exponent p = {free.value('p'):.3g} [{free.ci_low[1]:.3g}, {free.ci_high[1]:.3g}] "
              f"(D + 1 = {dim + 1}); log term b = {enh.value('b'):.3g} [{enh.ci_low[1]:.3g}, {enh.ci_high[1]:.3g}]; "
              "BIC " + ", ".join(f"{f.name} {f.bic:.3g}" for f in fits))
    return DampingLaws(dim=dim, k=tuple(k.tolist()), gamma=tuple(gm.tolist()), sigma=tuple(s.tolist()),
                       fits=tuple(fits), preferred=preferred, rayleigh_exponent_consistent=consistent,
                       log_term=log_term, reason=reason)
