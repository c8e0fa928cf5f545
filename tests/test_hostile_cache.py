"""A hostile density cache (runtime/scenes/cache.py, docs/scenes.md "The density cache"): code planted in
a scene's ``cache_dir``, in ``$GRAINMECH_CACHE`` or behind a symbolic link is never imported; a planted or
edited JSON entry is rejected or harmless; the cache is never read or written through a link; and no
runtime source can load code from a file (an ``ast`` scan).

References: ``scipy.integrate.quad`` of the density's harmonics and of eq. (29), and the trapezoid
rule written out here (exact for the trigonometric polynomials used), never the code's own output.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import CLOSED_FORM_SCENE
from scipy import integrate, special

from grainmech.errors import InputError
from grainmech.runtime.scenes import cache, scene as sc

ROOT = Path(__file__).resolve().parent.parent
MARK = "GRAINMECH_TEST_PLANTED_IMPORTED"

#: (1 + 0.3 cos 2(t - 0.4) + 0.1 sin 4t)/(2 pi): a2 = 0.3 cos 0.8, b2 = 0.3 sin 0.8, b4 = 0.1 by hand
TEXT = "(1 + e*cos(2*(t - t0)) + 0.1*sin(4*t))/(2*pi)"
PARAMS = {"e": 0.3, "t0": 0.4}
BY_HAND = {"a2": 0.3 * np.cos(0.8), "b2": 0.3 * np.sin(0.8), "a4": 0.0, "b4": 0.1, "a6": 0.0, "b6": 0.0}
SCENE = CLOSED_FORM_SCENE + f"""
[density]
kind = "expression"
expr = "{TEXT}"
params = {{ e = 0.3, t0 = 0.4 }}
"""
T = np.linspace(0.0, 2 * np.pi, 512, endpoint=False)    # exact for this xi (degree 4) in eq. (29)


def xi_by_hand(t):
    return (1 + 0.3 * np.cos(2 * (t - 0.4)) + 0.1 * np.sin(4 * t)) / (2 * np.pi)


def C_M_quadrature(k_n=10.0, k_s=5.0, l2N_p=3.0) -> np.ndarray:
    """Eq. (29) with eq. (34), 3x3 over (11, 22, 12) of the minor-symmetrised tensor, by the trapezoid rule."""
    n = np.stack([np.cos(T), np.sin(T)])
    s = np.stack([-np.sin(T), np.cos(T)])
    K = k_n * n[:, None] * n[None] + k_s * s[:, None] * s[None]
    C = l2N_p * np.einsum("ikt,jt,lt,t->ijkl", K, n, n, xi_by_hand(T)) * (2 * np.pi / T.size)
    Cs = (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2) + C.transpose(1, 0, 3, 2)) / 4
    P = [(0, 0), (1, 1), (0, 1)]
    return np.array([[Cs[a + b] for b in P] for a in P])


def _write(folder: Path, text: str, extra: str = "", name: str = "s") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.toml"
    p.write_text(text + extra, encoding="utf-8")
    return p


def _planted_module(marker: Path) -> str:
    """A module that, if it were ever imported or run, writes ``marker`` and sets an environment variable."""
    return (f"import os\nos.environ[{MARK!r}] = '1'\nopen({str(marker)!r}, 'w').write('imported')\n"
            "def C_M(*a, **k):\n    return 0\n")


def _with_line(key: str, body: str) -> str:
    """``body`` behind a verification line that matches it (the old cache's header)."""
    return f"# grainmech density cache: key {key} body-sha256 {hashlib.sha256(body.encode()).hexdigest()}\n" + body


def _plant(folder: Path, key: str, marker: Path) -> list[Path]:
    """Plant the module under every name a cache might look for: the old module name, the new entry name
    (with the content's own sha256) as .json and as .py."""
    folder.mkdir(parents=True, exist_ok=True)
    text = _with_line(key, _planted_module(marker))
    sha = hashlib.sha256(text.encode()).hexdigest()
    paths = [folder / f"xi_{key[:20]}.py", folder / f"{key}-{sha}.json", folder / f"{key}-{sha}.py",
             folder / "__init__.py"]
    for p in paths:
        p.write_text(text, encoding="utf-8")
    return paths


def _assert_not_imported(marker: Path, tmp_path: Path) -> None:
    assert not marker.exists() and MARK not in os.environ
    inside = [m for m in list(sys.modules.values())
              if str(getattr(m, "__file__", "") or "").startswith(str(tmp_path))]
    assert inside == []


@pytest.fixture(autouse=True)
def _clean_mark():
    os.environ.pop(MARK, None)
    yield
    os.environ.pop(MARK, None)


# ------------------------------------------------------------------ planted code is never imported

def test_a_module_planted_in_the_scene_cache_dir_is_never_imported(tmp_path):
    p = _write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n')
    s = sc.load_scene(p)
    marker = tmp_path / "marker"
    planted = _plant(s.output.cache_dir / "densities", cache.cache_key(s.density), marker)
    _plant(s.output.cache_dir, cache.cache_key(s.density), marker)        # and beside densities/
    notes = []
    r = sc.run_scene(s, progress=notes.append)
    _assert_not_imported(marker, tmp_path)
    assert np.allclose(r["closed_form"]["C_M"]["matrix"], C_M_quadrature(), rtol=1e-12, atol=1e-12)
    assert r["density"]["module"] == "generated/fourier_2d.py"
    # the .json under an entry's name was read as data, rejected and removed; other names are never opened
    assert any("not a JSON entry" in n for n in notes)
    assert not planted[1].exists() and planted[0].exists() and planted[2].exists()


def test_a_module_planted_in_GRAINMECH_CACHE_is_never_imported(tmp_path, monkeypatch):
    env = tmp_path / "envcache"
    monkeypatch.setenv("GRAINMECH_CACHE", str(env))
    s = sc.load_scene(_write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\n'))
    assert s.output.cache_dir == env
    marker = tmp_path / "marker"
    _plant(env / "densities", cache.cache_key(s.density), marker)
    r = sc.run_scene(s)
    _assert_not_imported(marker, tmp_path)
    assert np.allclose(r["closed_form"]["C_M"]["matrix"], C_M_quadrature(), rtol=1e-12, atol=1e-12)
    assert Path(r["density"]["cache"]).parent == env / "densities"


def test_a_module_reached_through_a_symbolic_link_is_never_imported_or_followed(tmp_path):
    s = sc.load_scene(_write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n'))
    key = cache.cache_key(s.density)
    marker = tmp_path / "marker"
    elsewhere = tmp_path / "elsewhere"
    target, = [p for p in _plant(elsewhere, key, marker) if p.suffix == ".json"]
    d = s.output.cache_dir / "densities"
    d.mkdir(parents=True)
    link = d / target.name                         # the entry's own name, a link to the planted file
    link.symlink_to(target)
    data, why = cache.read_regular(link)
    assert data is None and "symbolic link" in why
    notes = []
    r = sc.run_scene(s, progress=notes.append)
    _assert_not_imported(marker, tmp_path)
    assert any("symbolic link" in n for n in notes)
    assert not link.is_symlink() and target.read_text().startswith("# grainmech density cache")  # link removed only
    assert np.allclose(r["closed_form"]["C_M"]["matrix"], C_M_quadrature(), rtol=1e-12, atol=1e-12)


def test_a_densities_folder_that_is_a_link_is_refused_naming_it(tmp_path):
    s = sc.load_scene(_write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n'))
    marker = tmp_path / "marker"
    elsewhere = tmp_path / "elsewhere"
    _plant(elsewhere, cache.cache_key(s.density), marker)
    before = sorted(p.name for p in elsewhere.iterdir())
    s.output.cache_dir.mkdir()
    (s.output.cache_dir / "densities").symlink_to(elsewhere)
    for action in (sc.plan, sc.run_scene):
        with pytest.raises(InputError, match=r"s\.toml: \[output\] cache_dir: .*densities' is a symbolic link"):
            action(s)
    _assert_not_imported(marker, tmp_path)
    assert sorted(p.name for p in elsewhere.iterdir()) == before          # nothing written through it
    assert not (tmp_path / "scene" / "out").exists()


def test_a_densities_folder_swapped_for_a_link_after_the_check_is_not_followed(tmp_path, monkeypatch):
    s = sc.load_scene(_write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n'))
    entry, path, _ = cache.ensure_harmonics(s)
    elsewhere = tmp_path / "elsewhere"
    d = cache.densities_dir(s)
    d.rename(elsewhere)                          # a good entry, now behind the link
    d.mkdir()
    real, calls = cache.check_folder, []

    def check_then_swap(scene):                  # the check passes, then the folder becomes a link
        real(scene)
        if not calls:
            d.rmdir()
            d.symlink_to(elsewhere)
        calls.append(1)

    monkeypatch.setattr(cache, "check_folder", check_then_swap)
    with pytest.raises(InputError, match="densities' is a symbolic link"):
        cache.lookup(s)


def test_a_cache_dir_link_out_of_the_scene_folder_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "c").symlink_to(outside)
    p = _write(folder, SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n')
    with pytest.raises(InputError, match=r"\[output\] cache_dir.*leaves the scene's folder"):
        sc.load_scene(p)
    # a cache_dir swapped for such a link after the scene was loaded is refused when the cache is used
    (folder / "c").unlink()
    (folder / "c").mkdir()
    s = sc.load_scene(p)
    (folder / "c").rmdir()
    (folder / "c").symlink_to(outside)
    with pytest.raises(InputError, match=r"cache_dir: .*/c' is a symbolic link out of the scene's folder"):
        sc.run_scene(s)
    assert list(outside.iterdir()) == []


# ------------------------------------------------------------------ planted or edited data: rejected or harmless

def _entry(s) -> tuple[dict, Path]:
    entry, path, cached = cache.ensure_harmonics(s)
    assert path is not None
    return json.loads(path.read_bytes()), path


def _plant_entry(s, doc: dict) -> Path:
    """``doc`` written as a well-formed entry of the scene's key, with the content's sha256 in its name."""
    text = cache.entry_text(doc)
    p = cache.densities_dir(s) / f"{cache.cache_key(s.density)}-{hashlib.sha256(text.encode()).hexdigest()}.json"
    p.write_text(text)
    return p


@pytest.fixture
def scene(tmp_path):
    return sc.load_scene(_write(tmp_path / "scene", SCENE, '[output]\ndir = "out"\ncache_dir = "c"\n'))


def test_the_entry_holds_the_harmonics_by_hand(scene):
    doc, path = _entry(scene)
    for k, v in BY_HAND.items():
        assert doc["harmonics"][k] == pytest.approx(v, abs=1e-15), k
    assert doc["params"] == PARAMS and doc["expr"] == TEXT and doc["method"] == "exact"


@pytest.mark.parametrize("offset", [1e-3, 1e-8])
def test_a_planted_entry_with_wrong_harmonics_is_rejected(scene, offset):
    doc, path = _entry(scene)
    path.unlink()
    doc["harmonics"]["a2"] += offset
    bad = _plant_entry(scene, doc)
    entry, p, why = cache.lookup(scene)
    assert entry is None and "differ from a" in why[0]
    r = sc.run_scene(scene)
    assert np.allclose(r["closed_form"]["C_M"]["matrix"], C_M_quadrature(), rtol=1e-13, atol=1e-13)
    assert not bad.exists() and r["density"]["harmonics"]["a2"] == pytest.approx(BY_HAND["a2"], abs=1e-15)


def test_a_planted_entry_within_the_tolerance_is_harmless(scene):
    # the most a planted entry can do: move each harmonic by CONFIRM_TOL; C^M moves by at most
    # l^2 N_p (k_n + k_s) CONFIRM_TOL per harmonic (|cos|, |sin| <= 1 in eq. 29), here 3 * 15 * 6 * 1e-10
    doc, path = _entry(scene)
    path.unlink()
    for k in doc["harmonics"]:
        doc["harmonics"][k] += 0.9 * cache.CONFIRM_TOL
    _plant_entry(scene, doc)
    entry, p, cached = cache.ensure_harmonics(scene)
    assert cached                                   # accepted: within the tolerance
    r = sc.run_scene(scene)
    assert r["plan"][0]["status"] == "skip"
    bound = 3.0 * 15.0 * 6 * cache.CONFIRM_TOL
    assert np.abs(np.array(r["closed_form"]["C_M"]["matrix"]) - C_M_quadrature()).max() <= bound


def test_an_entry_for_another_density_under_this_key_is_rejected(scene):
    doc, path = _entry(scene)
    path.unlink()
    doc.update(expr="1/(2*pi)", harmonics={k: 0.0 for k in doc["harmonics"]})
    _plant_entry(scene, doc)
    assert "another density" in cache.lookup(scene)[2][0]


@pytest.mark.parametrize("what", ["nan", "string", "extra key", "missing key", "deep", "huge", "bool", "fifo",
                                  "directory"])
def test_malformed_entries_are_rejected_cleanly(scene, what):
    doc, path = _entry(scene)
    path.unlink()
    d = cache.densities_dir(scene)
    key = cache.cache_key(scene.density)
    if what in ("deep", "huge", "fifo", "directory"):
        data = {"deep": b"[" * 30_000 + b"]" * 30_000, "huge": b" " * (cache.MAX_ENTRY_BYTES + 1) + b"{}"}.get(what)
        name = f"{key}-{hashlib.sha256(data or b'').hexdigest()}.json"
        if what == "fifo":
            os.mkfifo(d / name)                  # opened non-blocking and refused by fstat: never hangs
        elif what == "directory":
            (d / name).mkdir()
        else:
            (d / name).write_bytes(data)
    else:
        if what == "nan":
            text = cache.entry_text(doc).replace(repr(doc["harmonics"]["a2"]), "NaN", 1)
        else:
            doc = dict(doc, harmonics=dict(doc["harmonics"]))
            if what == "string":
                doc["harmonics"]["a2"] = "__import__('os')"
            elif what == "extra key":
                doc["code"] = "print(1)"
            elif what == "missing key":
                del doc["A0"]
            elif what == "bool":
                doc["harmonics"]["a2"] = True
            text = cache.entry_text(doc)
        (d / f"{key}-{hashlib.sha256(text.encode()).hexdigest()}.json").write_text(text)
    entry, p, why = cache.lookup(scene)
    assert entry is None and len(why) == 1
    entry, p, cached = cache.ensure_harmonics(scene)
    assert not cached and entry["harmonics"]["b4"] == pytest.approx(0.1, abs=1e-15)


# ------------------------------------------------------------------ cached harmonics against quadrature

VON_MISES = "exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))"


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("kappa", [0.5, 2.0, 20.0, 200.0])
def test_cached_von_mises_harmonics_equal_quad(tmp_path, kappa):
    t0 = 0.3
    s = sc.load_scene(_write(tmp_path, CLOSED_FORM_SCENE, f'[density]\nkind = "expression"\nexpr = "{VON_MISES}"\n'
                             f'params = {{ kappa = {kappa!r}, t0 = {t0!r} }}\n[output]\ncache_dir = "c"\n'))
    entry, path, cached = cache.ensure_harmonics(s)
    assert path is not None and not cached
    entry = json.loads(path.read_bytes())          # what a later run reads

    def xi(t):   # exp(kappa (cos - 1)) / (2 pi ive(0, kappa)): the same density without overflow
        return np.exp(kappa * (np.cos(2 * (t - t0)) - 1)) / (2 * np.pi * special.ive(0, kappa))

    pts = [t0, t0 + np.pi / 2, t0 + np.pi, t0 + 3 * np.pi / 2]
    for m in (2, 4, 6):
        for ab, f in (("a", np.cos), ("b", np.sin)):
            ref, err = integrate.quad(lambda t: 2 * xi(t) * f(m * t), 0, 2 * np.pi, points=pts, limit=400,
                                      epsabs=1e-14, epsrel=1e-13)
            assert err < 1e-12
            assert entry["harmonics"][f"{ab}{m}"] == pytest.approx(ref, abs=1e-12), (ab, m)
    assert cache.lookup(s)[0] is not None


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("text, params, normalize", [
    ("exp(a*cos(t)**3)", {"a": 0.5}, True),       # a parameter and no closed form: the trapezoid rule
    ("abs(cos(t))/4", {}, False),                 # a kink: the quadrature cannot confirm an entry
])
def test_densities_without_closed_form_keep_quadrature_accuracy(tmp_path, text, params, normalize):
    ps = ", ".join(f"{k} = {v!r}" for k, v in params.items())
    s = sc.load_scene(_write(tmp_path, CLOSED_FORM_SCENE, f'[density]\nkind = "expression"\nexpr = "{text}"\n'
                             f'params = {{ {ps} }}\nnormalize = {str(normalize).lower()}\n[output]\ncache_dir = "c"\n'))
    entry, path, cached = cache.ensure_harmonics(s)
    f = {"exp(a*cos(t)**3)": lambda t: np.exp(0.5 * np.cos(t) ** 3),
         "abs(cos(t))/4": lambda t: abs(np.cos(t)) / 4}[text]
    pts = [np.pi / 2, 3 * np.pi / 2]
    A0 = integrate.quad(f, 0, 2 * np.pi, points=pts, epsabs=1e-14)[0]
    for m in (2, 4, 6):
        for ab, g in (("a", np.cos), ("b", np.sin)):
            ref = integrate.quad(lambda t: 2 * f(t) * g(m * t), 0, 2 * np.pi, points=pts, limit=200, epsabs=1e-14)[0]
            assert entry["harmonics"][f"{ab}{m}"] == pytest.approx(ref / (A0 if normalize else 1.0), abs=1e-10)
    assert (path is None) == (text == "abs(cos(t))/4")        # a kink: nothing written, computed every run
    assert (path is None) == (cache.quadrature(s.density) is None)


# ------------------------------------------------------------------ no runtime source loads code from a file

#: Calls that run or load code from text or a file; none may appear in runtime/ or generated/.
FORBIDDEN_NAMES = {"exec", "eval", "compile", "execfile", "breakpoint"}
FORBIDDEN_ATTRS = {"spec_from_file_location", "module_from_spec", "exec_module", "load_module", "SourceFileLoader",
                   "SourcelessFileLoader", "ExtensionFileLoader", "run_path", "run_module", "load_source",
                   "load_compiled", "load_dynamic"}
FORBIDDEN_MODULES = {"runpy", "pickle", "cPickle", "marshal", "shelve", "dill", "cloudpickle", "imp", "zipimport",
                     "importlib.machinery", "code", "codeop"}
#: Dynamic imports whose name is not a literal "grainmech...." string: (file, function) -> the table the
#: name comes from, checked below to hold the package's own dotted names only.
ALLOWED_DYNAMIC = {
    ("runtime/scenes/execute.py", "build_assembly"): "BUILDERS",
    ("runtime/scenes/validate_assembly.py", "_builder_parameters"): "BUILDERS",
    ("runtime/cli/__init__.py", "_parser_for"): "SUBCOMMANDS",
    ("runtime/cli/__init__.py", "_run_command"): "SUBCOMMANDS",
    ("runtime/continuum/inversion.py", "evaluate"): "MODELS",
    ("runtime/bench/harness.py", "optional_packages"): "OPTIONAL",
}


def _sources():
    for folder in ("runtime", "generated"):
        for p in sorted((ROOT / folder).rglob("*.py")):
            yield p.relative_to(ROOT).as_posix(), ast.parse(p.read_text(encoding="utf-8"))


def _own_name(arg) -> bool:
    """A literal "grainmech...." name, or an f-string that starts with one."""
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return arg.value.startswith("grainmech.")
    if isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
        return str(arg.values[0].value).startswith("grainmech.")
    return False


def _calls(tree):
    """(enclosing function name, call node) for every call."""
    def walk(node, fn):
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else fn
            if isinstance(child, ast.Call):
                yield name, child
            yield from walk(child, name)
    yield from walk(tree, None)


def test_no_runtime_source_loads_code_from_a_file_or_text():
    bad, dynamic = [], set()
    for rel, tree in _sources():
        for node in ast.walk(tree):
            mods = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                    [node.module or ""] + [f"{node.module}.{a.name}" for a in node.names]
                    if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{rel}:{node.lineno}: imports {m}" for m in mods if m in FORBIDDEN_MODULES]
        for fn, call in _calls(tree):
            f = call.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if (isinstance(f, ast.Name) and name in FORBIDDEN_NAMES) or name in FORBIDDEN_ATTRS:
                bad.append(f"{rel}:{call.lineno}: calls {name}")
            if any(k.arg == "allow_pickle" and not (isinstance(k.value, ast.Constant) and k.value.value is False)
                   for k in call.keywords):
                bad.append(f"{rel}:{call.lineno}: allow_pickle")
            if name in ("import_module", "__import__") and not (call.args and _own_name(call.args[0])):
                if (rel, fn) in ALLOWED_DYNAMIC:
                    dynamic.add((rel, fn))
                else:
                    bad.append(f"{rel}:{call.lineno}: {name} of a name that is not the package's own")
            if isinstance(f, ast.Attribute) and f.attr in ("insert", "append", "extend") and \
                    isinstance(f.value, ast.Attribute) and f.value.attr == "path" and \
                    isinstance(f.value.value, ast.Name) and f.value.value.id == "sys":
                bad.append(f"{rel}:{call.lineno}: changes sys.path")
    assert bad == []
    assert dynamic == set(ALLOWED_DYNAMIC)          # the allow-list has no stale entry


def test_the_tables_of_the_dynamic_imports_hold_the_packages_own_names():
    from grainmech.runtime.cli import SUBCOMMANDS
    from grainmech.runtime.continuum.models import MODELS
    from grainmech.runtime.scenes.schema import BUILDERS

    names = [m for m, _ in BUILDERS.values()] + [m for m, _ in SUBCOMMANDS.values()]
    names += [m for model in MODELS.values() for m in model.modules.values()]
    assert names and all(n.startswith("grainmech.") for n in names)
    # the optional packages of the bench harness: a literal tuple of third-party names, nothing user-given
    src = (ROOT / "runtime" / "bench" / "harness.py").read_text(encoding="utf-8")
    fn, = [n for n in ast.walk(ast.parse(src)) if isinstance(n, ast.FunctionDef) and n.name == "optional_packages"]
    loop, = [n for n in ast.walk(fn) if isinstance(n, ast.For)]
    assert isinstance(loop.iter, ast.Tuple) and all(isinstance(e, ast.Tuple) and all(
        isinstance(x, ast.Constant) and isinstance(x.value, str) for x in e.elts) for e in loop.iter.elts)


def test_the_density_cache_module_has_no_code_loading_left():
    text = (ROOT / "runtime" / "scenes" / "cache.py").read_text(encoding="utf-8")
    for gone in ("import_verified", "types.ModuleType", "exec(", "derive_module", "codegen"):
        assert gone not in text, gone


def test_derive_out_still_writes_a_module_that_the_runtime_never_imports(tmp_path):
    from grainmech.runtime.cli import main

    assert main(["derive", "--xi", TEXT, "--name", "user_xi", "--out", str(tmp_path / "mods")]) == 0
    mod = tmp_path / "mods" / "user_xi.py"
    assert mod.is_file() and "def C_M(" in mod.read_text()
    s = sc.load_scene(_write(tmp_path / "mods", SCENE, '[output]\ndir = "out"\ncache_dir = "."\n'))
    r = sc.run_scene(s)
    _assert_not_imported(tmp_path / "no-marker", tmp_path)
    assert "user_xi" not in sys.modules
    assert np.allclose(r["closed_form"]["C_M"]["matrix"], C_M_quadrature(), rtol=1e-12, atol=1e-12)
