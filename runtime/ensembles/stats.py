"""Statistics of an ensemble: per sweep point, over its seeds; and the convergence with N.

For every quantity q (each upper-triangle component of the identified C^M, C^m, A, of their Hill
averages, and each inverted grain-pair constant) over the n members of a sweep point:

* mean  q_bar = (1/n) sum q_i;  std  s = sqrt(sum (q_i - q_bar)^2 / (n - 1))  (unbiased variance);
* standard error  s / sqrt(n);
* 95 % confidence interval of the mean  q_bar +- t_{0.975, n-1} s / sqrt(n)  (Student's t,
  ``scipy.stats.t.ppf``), which assumes the members are independent draws (distinct seeds) from a
  roughly normal population.  With n = 1 only the mean is defined (the others are None);
* 95 % prediction interval of one more member  q_bar +- t_{0.975, n-1} s sqrt(1 + 1/n)
  (:func:`prediction_half_width`): where a single further packing's value falls, which is what a
  value measured on one other packing (the paper's) is compared with.

Convergence with N (:func:`convergence`): the relative half-width h(N) = half-width / ``|mean|`` is
fitted as ``h = c N^b`` by least squares in log-log over the sizes of a sweep (the measured slope
b), and the N at which h falls to 1 % is ``N_1% = (0.01 / c)^(1/b)``.  The scatter of an average
over an RVE of N independent grains shrinks like N^-1/2; the "N^-1/2" estimate anchors that law at
the largest N measured, ``N_1% = N_max (h(N_max) / 0.01)^2``.  Components that vanish by symmetry
(``|mean|`` at or below 1e-6 of the largest ``|mean|`` of the same tensor) have no relative half-width: they
are measured against that largest ``|mean|`` instead.
"""

from __future__ import annotations

import math
import sys

import numpy as np

CONFIDENCE = 0.95
TARGET = 0.01
#: a component is "zero by symmetry" at or below this fraction of its tensor's largest ``|mean|``
ZERO_FRACTION = 1e-6


def summary(values) -> dict:
    """mean, std (ddof 1), sem, the 95 % t interval (lo, hi) and its half-width of ``values`` [n]."""
    from scipy.stats import t as student_t

    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"expected a non-empty 1-D array of values, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        from grainmech.errors import NonFiniteResultError

        # members with a non-finite tensor fail (member._check_finite), so this is never reached from a store
        raise NonFiniteResultError(f"non-finite values {x[~np.isfinite(x)][:3].tolist()} cannot be averaged")
    n = int(x.size)
    mean = float(x.mean())
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "sem": None, "half_width": None, "ci_low": None, "ci_high": None}
    std = float(x.std(ddof=1))
    sem = std / math.sqrt(n)
    hw = float(student_t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * sem
    return {"n": n, "mean": mean, "std": std, "sem": sem, "half_width": hw, "ci_low": mean - hw,
            "ci_high": mean + hw}


def prediction_half_width(s: dict) -> float | None:
    """Half-width ``t_{0.975, n-1} std sqrt(1 + 1/n)`` of the 95 % prediction interval of one further
    member, from a :func:`summary` ``s`` (None when n = 1: no scatter measured)."""
    from scipy.stats import t as student_t

    if s["std"] is None:
        return None
    n = s["n"]
    return float(student_t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * s["std"] * math.sqrt(1.0 + 1.0 / n)


def _component(kind: str, labels, i: int, j: int) -> str:
    # the names of results.csv (grainmech.runtime.scenes.scene): C_M_11 ..., A_111112 ...
    return f"{kind}_{labels[i]}{labels[j]}" if kind == "A" else f"{kind}_{i + 1}{j + 1}"


def _matrix_quantities(prefix: str, kind: str, doc: dict) -> dict[str, float]:
    M, labels = doc["matrix"], doc["labels"]
    return {f"{prefix}:{_component(kind, labels, i, j)}": float(M[i][j])
            for i in range(len(labels)) for j in range(i, len(labels))}


def quantities(payload: dict) -> dict[str, float]:
    """The scalar quantities of one member's result: ``"source:component" -> value``.

    Sources: ``identified`` (``closed_form`` in a closed-form-only scene), ``hill``,
    ``inversion`` (``inversion:C_M:K_n^M``; undetermined constants are left out), the long-wave ``c``
    and ``d`` of a ``[dispersion]`` section (:func:`long_wave_name`) and the spectral functions of
    ``[ensemble.spectral]`` (:func:`spectral_name`).
    """
    q: dict[str, float] = {}
    primary = "identified" if "identified" in payload else "closed_form"
    for kind, doc in payload.get(primary, {}).items():
        q.update(_matrix_quantities(primary, kind, doc))
    for kind, avg in payload.get("average", {}).items():
        q.update(_matrix_quantities("hill", kind, avg["hill"]))
    for kind, inv in payload.get("inversion", {}).items():
        for name, v in inv["constants"].items():
            if v is not None:
                q[f"inversion:{kind}:{name}"] = float(v)
    lw = (payload.get("dispersion") or {}).get("long_wave")
    if lw:
        for kind in ("c", "d"):
            for where, row in zip(lw["directions_deg"] if "directions_deg" in lw else lw["directions"], lw[kind]):
                q.update({long_wave_name(kind, where, b + 1): float(v) for b, v in enumerate(row)})
    for row in (payload.get("spectral") or {}).get("wavevectors", []):
        for pol, v in row["polarisations"].items():
            q[spectral_name("k", pol, row["k_requested"])] = float(row["k"])
            q.update({spectral_name(f, pol, row["k_requested"]): float(v[f])
                      for f in ("omega", "omega_error", "gamma", "gamma_error", "mode_spacing") if f in v})
    return q


def long_wave_name(kind: str, direction, branch: int) -> str:
    """The quantity of the long-wave ``kind`` ("c" in GPa, "d" in kN) of acoustic ``branch`` along ``direction``:
    disks an angle in degrees, branch 1 the lower (transverse), 2 the upper (longitudinal): ``long_wave:d_0deg_2``;
    spheres a vector as the scene gives it, branch 1 the mean of the transverse pair and 2 the longitudinal
    branch (:mod:`grainmech.runtime.mechanics.longwave_labels`): ``long_wave:d_[1,0,0]_2``."""
    if isinstance(direction, (list, tuple)):
        return f"long_wave:{kind}_[{','.join(f'{float(x):g}' for x in direction)}]_{branch}"
    return f"long_wave:{kind}_{direction:g}deg_{branch}"


def spectral_name(field: str, polarisation: str, k_requested: float) -> str:
    """The quantity ``field`` ("k" in 1/mm, "omega", "omega_error", "gamma", "gamma_error", "mode_spacing" in
    rad/s) of the
    spectral function of ``polarisation`` at the requested ``|k|``: ``spectral:gamma_longitudinal_k8``."""
    return f"spectral:{field}_{polarisation}_k{k_requested:g}"


def point_statistics(payloads: list[dict]) -> dict[str, dict]:
    """:func:`summary` of every quantity over the members of one sweep point (a quantity missing
    from some member, e.g. an undetermined constant, is summarised over the members that have it)."""
    per = [quantities(p) for p in payloads]
    names = list(dict.fromkeys(k for q in per for k in q))
    return {k: summary([q[k] for q in per if k in q]) for k in names}


def _tensor_of(name: str) -> str:
    """"identified:C_M_11" -> "identified:C_M"; an inverted constant is its own group (units differ)."""
    src, rest = name.split(":", 1)
    return name if src == "inversion" else f"{src}:{rest.rsplit('_', 1)[0]}"


def relative_half_widths(stats: dict[str, dict]) -> dict[str, float | None]:
    """half-width / ``|mean|`` per quantity; components zero by symmetry use the tensor's largest ``|mean|``."""
    scale: dict[str, float] = {}
    for k, s in stats.items():
        t = _tensor_of(k)
        scale[t] = max(scale.get(t, 0.0), abs(s["mean"]))
    out = {}
    for k, s in stats.items():
        if s["half_width"] is None:
            out[k] = None
            continue
        ref = abs(s["mean"])
        big = scale[_tensor_of(k)]
        if ref <= ZERO_FRACTION * big:
            ref = big
        out[k] = s["half_width"] / ref if ref > 0 else None
    return out


def convergence(sizes, rel_hw) -> dict:
    """Fit ``h = c N^b`` to relative half-widths ``rel_hw`` [m] at grain counts ``sizes`` [m].

    Returns the measured slope ``b``, ``c``, ``N_1%`` of the fit (None when fewer than two
    sizes, or b >= 0: no convergence measured, or a slope so shallow that ``N_1%`` exceeds the largest
    float), and ``N_1%`` of the N^-1/2 law anchored at the
    largest N.  Sizes whose half-width is already 0 are left out of the fit.
    """
    N = np.asarray(sizes, dtype=float)
    h = np.asarray([np.nan if v is None else v for v in rel_hw], dtype=float)
    ok = np.isfinite(h) & (h > 0)
    out = {"sizes": N.tolist(), "rel_half_width": [None if not np.isfinite(v) else float(v) for v in h],
           "slope": None, "c": None, "N_target_fit": None, "N_target_sqrt": None, "target": TARGET}
    if not ok.any():
        return out
    i = int(np.argmax(np.where(ok, N, -np.inf)))
    out["N_target_sqrt"] = float(N[i] * (h[i] / TARGET) ** 2)
    if ok.sum() >= 2:
        b, logc = np.polyfit(np.log(N[ok]), np.log(h[ok]), 1)
        out["slope"], out["c"] = float(b), float(math.exp(logc))
        if b < 0:
            # in logarithms: a slope near 0 puts N_1% beyond any float (and any cell): then none, as for b >= 0
            log_n = (math.log(TARGET) - logc) / b
            out["N_target_fit"] = float(math.exp(log_n)) if log_n < math.log(sys.float_info.max) else None
    return out
