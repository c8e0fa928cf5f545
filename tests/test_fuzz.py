"""Fuzz suite (hypothesis, derandomised: the same inputs on every run, no example database).

For every generated input the tool must either refuse it with an error of the project's own kind
(``ValueError``, which ``grainmech.errors.InputError`` is, or FileNotFoundError) or produce a result
that is finite and passes the checks of its tensor (symmetric, no negative energy).  Any other
exception (TypeError, RecursionError, KeyError, ...) is a traceback for the user and fails the test.
The default run uses a fast subset (``FAST``); ``pytest -m slow`` runs ``SLOW`` examples of each.
Counts and outcomes are recorded in ``docs/stress.md``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grainmech.errors import NonFiniteResultError

ROOT = Path(__file__).resolve().parent.parent
FAST, SLOW = 40, 400
CLEAN = (ValueError, FileNotFoundError)


def _settings(n):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much, HealthCheck.data_too_large])


# ------------------------------------------------------------------------------ density text

TOKENS = ["t", "pi", "e", "kappa", "t0", "x", "1", "2", "0.5", "1e308", "1e-308", "64", "65", "0",
          "+", "-", "*", "/", "**", "(", ")", ",", " ", "\n", "\t", "#", "'", '"', '"""', "\\", ".",
          "cos(", "sin(", "exp(", "log(", "sqrt(", "abs(", "besseli(", "tan(", "__import__(", "lambda",
          "[", "]", "{", "}", ":", "=", ";", "@", "%", "if", "and", "\u03be", "\x00", "\u2028", "_x"]
density_text = st.one_of(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join),
                         st.text(max_size=80))


def _check_density_text(text):
    from grainmech.derive import density as D

    try:
        d = D.parse_density(text)
    except CLEAN:
        return "refused"
    if d.params:
        return "parsed"
    try:
        D.check_nonnegative(d)
        D.check_normalisation(d)
    except CLEAN:
        return "inadmissible"
    a, b, err = d.harmonics_numeric(order=6)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and err >= 0
    return "admissible"


@_settings(FAST)
@given(density_text)
def test_density_text_is_refused_cleanly_or_parsed(text):
    _check_density_text(text)


@pytest.mark.slow
@_settings(SLOW)
@given(density_text)
def test_density_text_is_refused_cleanly_or_parsed_many(text):
    _check_density_text(text)


# ------------------------------------------------------------------------------ user text as module data

@_settings(FAST)
@given(st.lists(st.text(max_size=60), min_size=1, max_size=4))
def test_any_text_is_inert_data_in_a_generated_module(texts):
    from grainmech.derive import codegen

    spec = codegen.ModuleSpec(name="fz", command="grainmech derive", title="Fuzz.", description="Data only.",
                              density_kind="expression", density_text="1", functions=(),
                              data=tuple((f"TEXT_{i}", s) for i, s in enumerate(texts)))
    ns: dict = {}
    exec(compile(codegen.render(spec), "fz.py", "exec"), ns)
    assert [ns[f"TEXT_{i}"] for i in range(len(texts))] == texts


# ------------------------------------------------------------------------------ scene TOML

KEYS = {"contacts": ["k_n", "k_s", "k_ns", "G", "kn"], "fabric": ["l", "N_p", "l2N_p", "l4N_p"],
        "density": ["kind", "coefficients", "normalize", "expr"], "tensors": ["wanted"],
        "average": ["vrh"], "invert": ["enabled", "density", "source"],
        "output": ["dir", "formats", "cache_dir"], "assembly": ["builder", "nx", "ny", "name"],
        "experiment": ["bc"], "bogus": ["x"]}
STRINGS = ["isotropic", "fourier", "measured", "hexagonal", "paper", "B", "C_M", "A", "json", "out",
           "../up", "/abs", "a\nb", "", "hill", "auto", "unit_cell", "x" * 200]
scalar = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, 1.0, 17.5, 8.75, -1.0, 1e308, 1e-308, 2.0, 4.0]),
                   st.booleans(), st.sampled_from(STRINGS))


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"


value = st.one_of(scalar, st.lists(scalar, max_size=4),
                  st.dictionaries(st.sampled_from(["a2", "b2", "a4", "a7", "kappa"]), scalar, max_size=3))


VALID = {"k_n": [17.5, 1.0, 1e-9, 1e12], "k_s": [8.75, 0.0, 1e-12], "k_ns": [0.0, 1.0, -2.0], "G": [0.0, 0.4],
         "l": [1.0, 1e-3], "N_p": [3.0, 1e6], "kind": ["isotropic", "fourier"], "coefficients": [{"a2": 0.3},
         {"a2": 0.5, "b4": -0.2}, {"a6": 0.9}], "wanted": [["C_M"], ["C_m", "A"]], "vrh": [True, False],
         "enabled": [True, False], "density": ["isotropic", "measured"], "source": ["auto", "unit_cell"],
         "formats": [["json"], ["md", "csv"]], "dir": ["out/a", "out"], "normalize": [False]}


@st.composite
def scene_text(draw):
    """A valid closed-form scene with 0-4 keys changed to valid or hostile values, or extra sections."""
    doc = {"contacts": {"k_n": 17.5, "k_s": 8.75}, "fabric": {"l": 1.0, "N_p": 3.0}}
    for _ in range(draw(st.integers(0, 4))):
        sec = draw(st.sampled_from(list(KEYS)))
        key = draw(st.sampled_from(KEYS[sec]))
        if key in VALID and draw(st.integers(0, 2)):
            v = draw(st.sampled_from(VALID[key]))
        elif key in ("dir", "cache_dir", "expr") and draw(st.booleans()):
            v = draw(st.sampled_from(["out/x", "../x", "/elsewhere/x", "(1 + cos(2*t))/(2*pi)"]))
        else:
            v = draw(value)
        doc.setdefault(sec, {})[key] = v
    if doc.get("density", {}).get("kind") == "fourier" and draw(st.booleans()):
        doc["density"].setdefault("coefficients", {"a2": 0.4})
    lines = []
    for sec, table in doc.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _check_tensor(M):
    M = np.asarray(M)
    assert np.all(np.isfinite(M))
    assert np.allclose(M, M.T, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(M).max()))
    ev = np.linalg.eigvalsh((M + M.T) / 2)
    assert ev.min() >= -1e-9 * max(1.0, np.abs(ev).max())


def _check_scene(text, folder: Path, run: bool):
    from grainmech.runtime.scenes import scene as sc

    base, folder = folder, folder / "scene"          # base: private to this example; folder: the scene's
    folder.mkdir()
    p = folder / "fz.toml"
    p.write_text(text, encoding="utf-8")
    try:
        s = sc.load_scene(p)
    except CLEAN:
        return "refused"
    assert s.output.dir.is_relative_to(folder.resolve()) and s.output.cache_dir is not None
    if not run or s.assembly is not None or s.density.kind == "expression" or s.refusals:
        return "valid"
    before = set(base.rglob("*"))
    try:
        r = sc.run_scene(s)
    except NonFiniteResultError:
        return "non-finite refused"
    for kind, doc in r["closed_form"].items():
        if kind == "C_M" or kind == "C_m" or s.contacts.G == 0:
            _check_tensor(doc["matrix"])
    new = set(base.rglob("*")) - before
    assert all(q.resolve().is_relative_to(folder.resolve()) for q in new)   # nothing outside its folder
    return "ran"


@_settings(FAST)
@given(scene_text())
def test_scene_toml_is_refused_cleanly_or_runs_to_finite_checked_tensors(tmp_path_factory, text):
    _check_scene(text, tmp_path_factory.mktemp("fz"), run=True)


@pytest.mark.slow
@_settings(SLOW)
@given(scene_text())
def test_scene_toml_many(tmp_path_factory, text):
    _check_scene(text, tmp_path_factory.mktemp("fz"), run=True)


# ------------------------------------------------------------------------------ assembly files

arrays = st.one_of(
    st.builds(lambda n, v: np.full((n, 2), v), st.integers(0, 5), st.floats(allow_nan=True, allow_infinity=True)),
    st.builds(lambda n, v: np.full(n, v), st.integers(0, 5), st.floats(-1, 1)),
    st.builds(lambda n: np.full((n, 2), 0.5 + 0.5j), st.integers(1, 3)),
    st.builds(lambda s: np.array(s), st.text(max_size=5)),
    st.builds(lambda n: np.zeros((n, 3)), st.integers(0, 3)),
    st.just(np.eye(2)), st.just(np.array(1)), st.just(np.array([True, False])),
)


@st.composite
def assembly_doc(draw):
    from grainmech.runtime.assembly import FORMAT

    doc = {"format": np.array(draw(st.sampled_from([FORMAT, "other"]))), "version": np.array(draw(st.integers(-1, 3))),
           "name": np.array("fz"), "centres": np.array([[0.25, 0.25], [0.75, 0.75]]), "radii": np.array([0.2, 0.2]),
           "cell": np.eye(2)}
    for k in draw(st.lists(st.sampled_from(list(doc) + ["boundary", "anchor_branch"]), max_size=3, unique=True)):
        if draw(st.booleans()):
            doc.pop(k, None)
        else:
            doc[k] = draw(arrays)
    return doc


def _check_assembly(doc, folder: Path, cut: int, as_json: bool):
    import json

    from grainmech.runtime.assembly import load

    if as_json:
        p = folder / "a.json"
        text = json.dumps({k: v.tolist() for k, v in doc.items()
                           if v.dtype.kind != "c"}).replace("NaN", "null")
        p.write_text(text[: len(text) - cut] if cut else text)
    else:
        p = folder / "a.npz"
        np.savez(p, **doc)
        if cut:
            data = p.read_bytes()
            p.write_bytes(data[: max(len(data) - cut * 37, 0)])
    try:
        a = load(p)
    except CLEAN:
        return "refused"
    assert a.n_grains >= 1 and np.all(np.isfinite(a.centres)) and np.all(a.radii > 0)
    assert a.centres.dtype == float and a.radii.dtype == float
    return "loaded"


@_settings(FAST)
@given(assembly_doc(), st.integers(0, 5), st.booleans())
def test_assembly_files_are_refused_cleanly_or_loaded_valid(tmp_path_factory, doc, cut, as_json):
    _check_assembly(doc, tmp_path_factory.mktemp("fa"), cut, as_json)


@pytest.mark.slow
@_settings(SLOW)
@given(assembly_doc(), st.integers(0, 5), st.booleans())
def test_assembly_files_many(tmp_path_factory, doc, cut, as_json):
    _check_assembly(doc, tmp_path_factory.mktemp("fa"), cut, as_json)


def test_fuzz_counts_script_reports_every_class():
    """The counts of docs/stress.md come from this module's generators (a smoke run of the tally)."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import tests.test_fuzz as f; "
            "print(f._check_density_text('(1 + cos(2*t))/(2*pi)'), f._check_density_text('__import__(1)'))")
    p = subprocess.run([sys.executable, "-c", code, str(ROOT)], capture_output=True, text=True, timeout=120,
                       cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["admissible", "refused"]
