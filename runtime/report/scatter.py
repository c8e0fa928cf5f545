"""The scatter between packings beside the paper: mean +- interval of a tridisperse entry, and its verdict.

For an entry of Tables 2-4 (a component of one size and column) with the values ``q_1 .. q_n`` of
the n seeds (:func:`grainmech.runtime.ensembles.stats.summary`):

* the report prints ``mean +- half-width``, the 95 % confidence interval of the mean
  (``t_{0.975, n-1} s / sqrt(n)``);
* the paper's value comes from one packing of its own, so it is judged against where one packing's
  value falls: the 95 % prediction interval ``mean +- t_{0.975, n-1} s sqrt(1 + 1/n)``
  (:func:`grainmech.runtime.ensembles.stats.prediction_half_width`), widened by half a unit of the
  paper's last printed digit (its rounding, :func:`grainmech.runtime.report.findings.half_unit`).
  Inside: **within** the scatter (the difference can be the randomness of the packings alone);
  outside: **outside** the scatter (at 95 %, a difference of the packings' kind or protocol, or of
  the method, not of their randomness).  With one seed there is no verdict, nor for an entry that
  is zero in every packing (below :data:`ZERO` of the largest printed value of its tensor and
  column: zero by the symmetry of the average or of the model, where agreement says nothing).

The interval of the mean is the wrong yardstick for the paper's single packing: it shrinks as
1/sqrt(n) while the scatter of one packing does not.  ``paper_in_ci`` records it too.
"""

from __future__ import annotations

WITHIN, OUTSIDE = "within", "outside"
#: an entry whose every member is below this fraction of its group's largest printed value is zero
ZERO = 1e-9


def scatter(values, paper: float | None, rounding: float = 0.0, seeds=None, scale: float = 0.0) -> dict:
    """The scatter record of one entry: :func:`stats.summary` of ``values`` [n] (runtime units),
    the prediction half-width, the paper's value against both intervals and the verdict.

    ``rounding``: half a unit of the paper's last printed digit, in the runtime unit; ``scale``:
    the largest printed magnitude of the entry's group (the zero rule, module docstring).
    """
    import numpy as np

    from grainmech.runtime.ensembles import stats

    s = stats.summary(values)
    pred = stats.prediction_half_width(s)
    zero = bool(scale > 0 and np.max(np.abs(np.asarray(values, dtype=float))) <= ZERO * scale)
    out = dict(s, prediction_half_width=pred, rounding=float(rounding), seeds=None if seeds is None else list(seeds),
               verdict=None, paper_in_ci=None, paper_minus_mean=None, zero=zero)
    if paper is None or pred is None or zero:
        return out
    d = paper - s["mean"]
    out["paper_minus_mean"] = d
    out["paper_in_ci"] = bool(abs(d) <= s["half_width"] + rounding)
    out["verdict"] = WITHIN if abs(d) <= pred + rounding else OUTSIDE
    return out


def attach(rows, samples: dict) -> None:
    """Give each row whose key (:func:`grainmech.runtime.report.findings.key`) is in ``samples``
    (``key -> {seed: value}``, runtime units) its :func:`scatter` record (in place)."""
    from grainmech.runtime.report.findings import scale_of, half_unit, key

    scales = scale_of(rows)
    for r in rows:
        by_seed = samples.get(key(r))
        if not by_seed:
            continue
        rounding = 0.0 if r.paper is None else half_unit(r.printed(r.paper)) / r.factor
        r.scatter = scatter(list(by_seed.values()), r.paper, rounding, seeds=list(by_seed),
                            scale=scales.get((r.table, r.tensor, r.assembly, r.column), 0.0))


def verdicts(rows) -> dict[str, list]:
    """The rows with a verdict, by verdict: ``{"within": [...], "outside": [...]}``."""
    out = {WITHIN: [], OUTSIDE: []}
    for r in rows:
        v = (r.scatter or {}).get("verdict")
        if v is not None:
            out[v].append(r)
    return out
