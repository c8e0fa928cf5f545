"""The JSON records of runtime/ensembles/laws.py: every key named as the dataclasses' fields (written out
here, as a reader of the record sees them), each holding its field, and strict JSON throughout."""

from __future__ import annotations

import json

import numpy as np

from grainmech.runtime.ensembles import laws
from grainmech.runtime.ensembles.stats import CONFIDENCE

FIT_KEYS = {"name", "formula", "params", "interval", "chi2", "dof", "p_value", "aicc", "bic", "loo"}
PARAM_KEYS = {"value", "ci_low", "ci_high"}


def _check_fit(d, f):
    assert set(d) == FIT_KEYS
    assert (d["name"], d["formula"], d["interval"]) == (f.name, f.formula, f.interval)
    assert (d["chi2"], d["dof"], d["p_value"], d["aicc"], d["bic"], d["loo"]) == (
        f.chi2, f.dof, f.p_value, f.aicc, f.bic, f.loo)
    assert list(d["params"]) == list(f.params)
    for p, v, lo, hi in zip(f.params, f.values, f.ci_low, f.ci_high):
        assert d["params"][p] == {"value": v, "ci_low": lo, "ci_high": hi}


def test_size_law_record_keys_and_values():
    L = np.array([8.0, 16.0, 32.0, 64.0])
    r = laws.fit_size_laws(L, 1.0 + 0.1 * np.log(L), [0.01, 0.02, 0.01, 0.02], [4, 5, 6, 7])
    d = r.to_dict()
    assert set(d) == {"L", "mean", "sem", "n", "confidence", "fits", "preferred", "verdict", "reason"}
    assert (d["L"], d["mean"], d["sem"], d["n"]) == (list(r.L), list(r.mean), list(r.sem), [4, 5, 6, 7])
    assert d["confidence"] == CONFIDENCE
    assert (d["preferred"], d["verdict"], d["reason"]) == (r.preferred, r.verdict, r.reason)
    assert list(d["fits"]) == ["constant", "log", "power"]
    for f in r.fits:
        _check_fit(d["fits"][f.name], f)
    json.dumps(d, allow_nan=False)


def test_damping_law_record_keys_and_values():
    k = np.exp([0.0, 1.0, 2.0])
    g = 2.0 * k ** 3 * np.exp([0.1, -0.2, 0.1])
    r = laws.fit_damping_laws(k, g, 0.05 * g, 2)
    d = r.to_dict()
    assert set(d) == {"dim", "k", "gamma", "sigma", "confidence", "fits", "preferred",
                      "rayleigh_exponent_consistent", "log_term", "reason"}
    assert (d["dim"], d["k"], d["gamma"], d["sigma"]) == (2, list(r.k), list(r.gamma), list(r.sigma))
    assert d["confidence"] == CONFIDENCE
    assert (d["preferred"], d["rayleigh_exponent_consistent"], d["log_term"], d["reason"]) == (
        r.preferred, r.rayleigh_exponent_consistent, r.log_term, r.reason)
    assert list(d["fits"]) == ["rayleigh", "log_enhanced", "free"]
    for f in r.fits:
        _check_fit(d["fits"][f.name], f)
    json.dumps(d, allow_nan=False)
