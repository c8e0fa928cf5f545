"""The density cache's keys, names and checks (runtime/scenes/cache.py) against values written out by hand.

Every expected key here is ``hashlib.sha256`` of the documented inputs typed into the test (the JSON of the
format, the density text, ``normalize``, the parameters as ``repr`` of floats and the grainmech version,
sorted keys; then, for each ``.py`` file of ``grainmech.derive`` in sorted order, its relative path, a NUL,
its bytes, a NUL), walked here with ``os.walk`` on a small tree made for the test and on the installed
package; every expected harmonic is that of a trigonometric polynomial read off its text; every refusal
is checked by its whole words.  Written for the surviving mutants of ``tools/mutation.py scene_cache``.
"""

from __future__ import annotations

import errno
import hashlib
import importlib.metadata
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import CLOSED_FORM_SCENE

import grainmech.derive
from grainmech.errors import InputError
from grainmech.runtime.scenes import cache, scene as sc
from grainmech.runtime.scenes.schema import DensityConfig

#: xi = (1 + e cos 2t + 0.25 sin 4t)/(2 pi) at e = 0.5: A0 = 1, a2 = 0.5, b4 = 0.25 by hand (eq. 17a's
#: Fourier form), every other harmonic 0
TEXT = "(1 + e*cos(2*t) + 0.25*sin(4*t))/(2*pi)"
BY_HAND = {"a2": 0.5, "b2": 0.0, "a4": 0.0, "b4": 0.25, "a6": 0.0, "b6": 0.0}
NAMES = ["a2", "b2", "a4", "b4", "a6", "b6"]
FORMAT = "grainmech density harmonics 1"
#: The trapezoid rule on N >= 11 points is exact for xi cos(mt), m <= 6 (degree <= 10), so the 256- and the
#: 512-point estimates agree to round-off and the quadrature stops at 512.  Its round-off: a sum of 512 terms
#: below 2 (2 pi / 512) (1.75 / 2 pi) < 0.007 each, so below 512 * 0.007 * 2.2e-16 < 1e-15; 1e-13 leaves a
#: factor 100 for the summation order of other BLAS kernels.
QUAD_TOL = 1e-13
SCENE = CLOSED_FORM_SCENE + f"""
[density]
kind = "expression"
expr = "{TEXT}"
params = {{ e = 0.5 }}
"""


def density(expr=TEXT, params=None, normalize=False) -> DensityConfig:
    return DensityConfig(kind="expression", expr=expr, params={"e": 0.5} if params is None else params,
                         normalize=normalize)


def version() -> str:
    return importlib.metadata.version("grainmech")


def inputs_text(expr, normalize, params) -> bytes:
    """The first block hashed into a key, typed out: sorted keys, ``json.dumps``' default separators."""
    ps = ", ".join(f'"{k}": "{v}"' for k, v in sorted(params.items()))
    return (f'{{"expr": "{expr}", "format": "{FORMAT}", "grainmech_version": "{version()}", '
            f'"normalize": {str(normalize).lower()}, "params": {{{ps}}}}}').encode()


def key_by_hand(first: bytes, root: Path) -> str:
    h = hashlib.sha256(first)
    files = []
    for folder, dirs, names in os.walk(root):
        if "__pycache__" in Path(folder).relative_to(root).parts:
            continue
        files += [Path(folder, n).relative_to(root).as_posix() for n in names if n.endswith(".py")]
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A stand-in for ``grainmech.derive``'s folder: two sources, one in a subfolder, a compiled copy in
    ``__pycache__`` named .py and a file that is not a source."""
    root = tmp_path / "derive"
    (root / "sub").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "b.py").write_text("B = 1\n")
    (root / "sub" / "a.py").write_text("A = 2\n")
    (root / "__pycache__" / "c.py").write_text("C = 3\n")
    (root / "notes.txt").write_text("not hashed\n")
    monkeypatch.setattr(cache, "package_dir", lambda: root)
    return root


def write(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / "s.toml"
    p.write_text(text, encoding="utf-8")
    return p


@pytest.fixture
def scene(tmp_path):
    return sc.load_scene(write(tmp_path / "scene", SCENE + '[output]\ndir = "out"\ncache_dir = "c"\n'))


def entry_by_hand(key="k" * 64, **changes) -> dict:
    e = {"format": FORMAT, "key": key, "grainmech_version": version(), "expr": TEXT, "normalize": False,
         "params": {"e": 0.5}, "method": "exact", "A0": 1.0, "error_bound": 0.0, "harmonics": dict(BY_HAND)}
    e.update(changes)
    return e


def parsed(doc, key="k" * 64, dens=None, data=None):
    data = json.dumps(doc).encode() if data is None else data
    return cache.parse_entry(data, hashlib.sha256(data).hexdigest(), key, density() if dens is None else dens)


# ------------------------------------------------------------------ the key

def test_the_package_folder_is_that_of_grainmech_derive():
    assert cache.package_dir() == Path(grainmech.derive.__file__).parent


def test_derive_sources_are_the_py_files_sorted_without_pycache(tree):
    assert cache.derive_sources() == ["b.py", "sub/a.py"]


def test_the_version_is_the_distribution_version_or_source(monkeypatch):
    assert cache.grainmech_version() == version()

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    assert cache.grainmech_version() == "source"


def test_key_inputs_are_floats_in_sorted_order_and_a_bool():
    d = DensityConfig(kind="expression", expr=TEXT, params={"z": 2, "e": 1}, normalize=1)
    got = cache.key_inputs(d)
    assert got == {"expr": TEXT, "normalize": True, "params": {"e": 1.0, "z": 2.0}, "grainmech_version": version()}
    assert got["normalize"] is True and list(got["params"]) == ["e", "z"]
    assert all(type(v) is float for v in got["params"].values())


def test_the_key_is_the_sha256_of_the_inputs_and_the_sources_written_out(tree):
    d = density(params={"z": 2, "e": 0.5}, normalize=True)
    first = inputs_text(TEXT, True, {"e": "0.5", "z": "2.0"})
    h = hashlib.sha256(first)
    h.update(b"b.py\0B = 1\n\0")
    h.update(b"sub/a.py\0A = 2\n\0")
    assert cache.cache_key(d) == h.hexdigest() == key_by_hand(first, tree)


def test_a_source_changed_at_the_same_path_changes_the_key(tree):
    before = cache.cache_key(density())
    (tree / "sub" / "a.py").write_text("A = 3\n")
    after = cache.cache_key(density())
    assert after != before and after == key_by_hand(inputs_text(TEXT, False, {"e": "0.5"}), tree)
    (tree / "notes.txt").write_text("edited\n")           # not a source: the key stays
    (tree / "__pycache__" / "c.py").write_text("C = 4\n")
    assert cache.cache_key(density()) == after


def test_the_key_of_the_installed_derive_package_by_hand():
    root = Path(grainmech.derive.__file__).parent
    assert cache.cache_key(density()) == key_by_hand(inputs_text(TEXT, False, {"e": "0.5"}), root)


def test_the_entry_text_and_its_name(scene):
    assert cache.entry_text({"b": 1.5, "a": [1]}) == '{\n "a": [\n  1\n ],\n "b": 1.5\n}\n'
    with pytest.raises(ValueError):
        cache.entry_text({"a": float("nan")})
    text = '{\n "x": 1\n}\n'
    d = Path(scene.output.cache_dir) / "densities"
    assert cache.densities_dir(scene) == d
    assert cache.entry_path(scene, text) == d / (f"{cache.cache_key(scene.density)}-"
                                                 f"{hashlib.sha256(text.encode()).hexdigest()}.json")


# ------------------------------------------------------------------ an entry's checks

def test_a_well_formed_entry_is_read_with_floats_in_harmonic_order():
    doc = entry_by_hand(A0=1, error_bound=0, harmonics={"b6": 0, "a2": 0.5, "b2": 0, "a4": 0, "b4": 0.25, "a6": 0})
    e, why = parsed(doc)
    assert why == "" and e is not None
    assert list(e["harmonics"]) == NAMES and e["harmonics"] == BY_HAND
    assert type(e["A0"]) is float and type(e["error_bound"]) is float
    assert all(type(v) is float for v in e["harmonics"].values())


@pytest.mark.parametrize("change, words", [
    ({"A0": True}, "'A0' is not a finite float"),
    ({"A0": "1.0"}, "'A0' is not a finite float"),
    ({"error_bound": 1e400}, "'error_bound' is not a finite float"),
    ({"normalize": 0}, "'normalize' is not a finite bool"),
    ({"params": [0.5]}, "'params' is not a finite dict"),
    ({"format": "grainmech density harmonics 2"},
     "format 'grainmech density harmonics 2', not 'grainmech density harmonics 1'"),
    ({"key": "j" * 64}, "written for another key"),
    ({"expr": "1/(2*pi)"}, "written for another density, parameters or grainmech version"),
    ({"normalize": True}, "written for another density, parameters or grainmech version"),
    ({"params": {"e": 0.25}}, "written for another density, parameters or grainmech version"),
    ({"grainmech_version": "0.0"}, "written for another density, parameters or grainmech version"),
    ({"harmonics": {**BY_HAND, "a8": 0.0}}, "its harmonics are not the finite numbers a2..b6"),
    ({"harmonics": {k: v for k, v in BY_HAND.items() if k != "b6"}}, "its harmonics are not the finite numbers a2..b6"),
    ({"harmonics": {**BY_HAND, "a2": True}}, "its harmonics are not the finite numbers a2..b6"),
    ({"harmonics": {**BY_HAND, "a2": "0.5"}}, "its harmonics are not the finite numbers a2..b6"),
    ({"method": "guess"}, "its method, A0 or error bound is out of range"),
    ({"A0": 0.0}, "its method, A0 or error bound is out of range"),
    ({"error_bound": -1e-300}, "its method, A0 or error bound is out of range"),
])
def test_an_entry_that_is_not_what_the_scene_asks_is_refused_in_these_words(change, words):
    assert parsed(entry_by_hand(**change)) == (None, words)


def test_the_edges_of_the_ranges_are_accepted():
    for change in ({"A0": 5e-324}, {"error_bound": 0.0}, {"method": "trapezoid"}):
        e, why = parsed(entry_by_hand(**change))
        assert why == "" and e is not None, change


@pytest.mark.parametrize("data, words", [
    (b'{"a": NaN}', "not a density entry (unexpected keys)"),     # NaN read as None: no crash, no float
    (b"[1, 2]", "not a density entry (unexpected keys)"),
    (b"\xff{}", "not a JSON entry"),
    (b"{", "not a JSON entry"),
    (b"[" * 100_000 + b"]" * 100_000, "not a JSON entry"),
])
def test_bytes_that_are_not_an_entry_are_refused_in_these_words(data, words):
    assert parsed(None, data=data) == (None, words)


def test_nan_and_infinity_literals_in_the_harmonics_are_refused():
    text = json.dumps(entry_by_hand()).replace('"a2": 0.5', '"a2": NaN').replace('"b4": 0.25', '"b4": -Infinity')
    assert parsed(None, data=text.encode()) == (None, "its harmonics are not the finite numbers a2..b6")
    text = json.dumps(entry_by_hand()).replace('"A0": 1.0', '"A0": Infinity')
    assert parsed(None, data=text.encode()) == (None, "'A0' is not a finite float")


def test_content_that_does_not_match_the_hash_in_its_name_is_refused():
    data = json.dumps(entry_by_hand()).encode()
    other = hashlib.sha256(data + b" ").hexdigest()
    assert cache.parse_entry(data, other, "k" * 64, density()) == (
        None, "its content does not match the sha256 in its name (edited or truncated)")


# ------------------------------------------------------------------ the confirming quadrature

def test_the_quadrature_of_a_trigonometric_polynomial_stops_at_512_points():
    A0, h, n = cache.quadrature(density())
    assert n == 512 and list(h) == NAMES
    assert A0 == pytest.approx(1.0, abs=QUAD_TOL)
    for k in NAMES:
        assert h[k] == pytest.approx(BY_HAND[k], abs=QUAD_TOL), k


def test_the_quadrature_normalises_only_when_asked():
    # 3 (1 + 0.5 cos 2t + 0.25 sin 4t)/(2 pi): A0 = 3; a2 = 1.5, b4 = 0.75 as written, 0.5, 0.25 normalised
    text = "3*(1 + e*cos(2*t) + 0.25*sin(4*t))/(2*pi)"
    for normalize, scale in ((False, 3.0), (True, 1.0)):
        A0, h, n = cache.quadrature(density(text, normalize=normalize))
        assert A0 == pytest.approx(3.0, abs=3 * QUAD_TOL)
        for k in NAMES:
            assert h[k] == pytest.approx(scale * BY_HAND[k], abs=3 * QUAD_TOL), (normalize, k)


@pytest.mark.parametrize("text", [
    "abs(cos(t))/4",             # a kink: the harmonics converge as N^-2, never to 1e-12 by 65536 points
    "-1/(2*pi)",                 # A0 < 0
    "sqrt(cos(t))",              # NaN where cos t < 0
])
def test_the_quadrature_gives_none_where_it_cannot_confirm(text):
    assert cache.quadrature(density(text, params={})) is None


def test_the_quadrature_converges_in_a0_too():
    # (1 + 1e-5 cos 256 t)/(2 pi): on 256 points cos(256 t) is 1 at every node, so A0 reads 1 + 1e-5; on 512
    # points it alternates in sign and A0 reads 1, on 1024 points 1 again. The harmonics a2..b6 read their true
    # values on all three (256 is not m, m + 256 or m - 256 for m <= 6 modulo the point count): only A0 keeps the
    # 512-point estimate from converging, so the quadrature stops at 1024.
    A0, h, n = cache.quadrature(density("(1 + 1e-5*cos(256*t))/(2*pi)", params={}))
    assert n == 1024 and A0 == pytest.approx(1.0, abs=QUAD_TOL)


def test_the_quadrature_may_converge_on_its_last_point_count():
    # 100 (1 + 1e-6 sum_{j=8..14} cos(2^j t) + 1e-13 cos(2^15 t))/(2 pi), normalised: on N points every term whose
    # frequency N divides aliases onto A0, so each doubling from 256 to 32768 drops one 1e-6 term (A0 moves by
    # 1e-4, far beyond 1e-12 A0) and 65536 drops the last (A0 moves by 1e-11, within 1e-12 A0 = 1e-10 but not
    # within 1e-12 / A0): the quadrature converges on 65536 points and no sooner. a2..b6 never alias (2^j +- m is
    # no multiple of N for m <= 6); the sum of 65536 samples rounds A0 by ~1e-13, far inside either bound.
    text = "100*(1 + 1e-6*(" + " + ".join(f"cos({2**j}*t)" for j in range(8, 15)) + ") + 1e-13*cos(32768*t))/(2*pi)"
    A0, h, n = cache.quadrature(density(text, params={}, normalize=True))
    assert n == 65536 and A0 == pytest.approx(100.0, abs=1e-9)
    assert max(abs(v) for v in h.values()) < 1e-12


def test_a_density_that_integrates_to_zero_is_not_confirmed():
    assert cache.quadrature(density("0*cos(t)", params={})) is None


def test_confirm_bounds_a0_relative_to_its_size():
    # A0 = 3: the bound on A0 is CONFIRM_TOL * 3 = 3e-10; an A0 off by 1.5e-10 is accepted, one off by 6e-10 not
    text = "3*(1 + e*cos(2*t) + 0.25*sin(4*t))/(2*pi)"
    d = density(text, normalize=True)
    assert cache.confirm(entry_by_hand(expr=text, normalize=True, A0=3.0 + 1.5e-10), d) == (True, "")
    assert not cache.confirm(entry_by_hand(expr=text, normalize=True, A0=3.0 + 6e-10), d)[0]


def test_confirm_accepts_within_the_tolerance_and_names_the_deviation_beyond():
    assert cache.confirm(entry_by_hand(), density()) == (True, "")
    near = entry_by_hand(harmonics={**BY_HAND, "a2": 0.5 + 0.5e-10})
    assert cache.confirm(near, density()) == (True, "")
    off = entry_by_hand(harmonics={**BY_HAND, "b4": 0.25 + 1e-6})
    ok, why = cache.confirm(off, density())
    assert not ok and why == "its harmonics differ from a 512-point quadrature of the density by 1e-06 (more than 1e-10)"
    ok, why = cache.confirm(entry_by_hand(A0=1.0 + 1e-9), density())
    assert not ok and why.startswith("its harmonics differ from a 512-point quadrature")
    assert cache.confirm(entry_by_hand(A0=1.0 + 0.5e-10), density()) == (True, "")
    ok, why = cache.confirm(entry_by_hand(), density("abs(cos(t))/4", params={}))
    assert not ok and why == "the quadrature that would confirm it does not converge to 1e-12 on 65536 points"


# ------------------------------------------------------------------ files and folders

def test_read_regular_reads_a_file_of_the_limit_and_refuses_one_byte_more(tmp_path):
    p = tmp_path / "e.json"
    p.write_bytes(b"x" * 100)
    assert cache.read_regular(p, limit=100) == (b"x" * 100, "")
    assert cache.read_regular(p, limit=99) == (None, "100 bytes is too large for an entry (at most 99)")
    p.write_bytes(b"y" * (cache.MAX_ENTRY_BYTES + 1))
    assert cache.read_regular(p) == (None, "65537 bytes is too large for an entry (at most 65536)")
    p.write_bytes(b"z" * cache.MAX_ENTRY_BYTES)
    assert cache.read_regular(p)[0] == b"z" * cache.MAX_ENTRY_BYTES


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux's /proc")
def test_read_regular_bounds_a_file_whose_size_is_not_known_in_advance():
    # /proc files are regular with st_size 0 and hold more than 100 bytes: the bound is kept while reading
    assert cache.read_regular("/proc/self/status", limit=100) == (None, "more than 100 bytes: too large for an entry")
    data, why = cache.read_regular("/proc/self/status")
    assert why == "" and data.startswith(b"Name:")
    # /proc/self/maps comes in reads of whole lines, each shorter than a page: the chunks are joined as they came,
    # and their lengths add up against the bound
    data, why = cache.read_regular("/proc/self/maps", limit=10**6)
    assert why == "" and len(data) > 4096
    assert all(re.fullmatch(rb"[0-9a-f]+-[0-9a-f]+ [-rwxps]{4} .*", line) for line in data.splitlines())
    assert cache.read_regular("/proc/self/maps", limit=5000) == (None, "more than 5000 bytes: too large for an entry")


def test_read_regular_refuses_what_is_not_a_regular_file(tmp_path):
    assert cache.read_regular(tmp_path / "none.json") == (None, "not cached")
    (tmp_path / "t.json").write_text("{}")
    (tmp_path / "l.json").symlink_to(tmp_path / "t.json")
    assert cache.read_regular(tmp_path / "l.json") == (None, "a symbolic link (never followed)")
    (tmp_path / "d.json").mkdir()
    assert cache.read_regular(tmp_path / "d.json") == (None, "not a regular file")
    os.mkfifo(tmp_path / "f.json")
    assert cache.read_regular(tmp_path / "f.json") == (None, "not a regular file")
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        assert cache.read_regular("t.json", dir_fd=fd) == (b"{}", "")
    finally:
        os.close(fd)
    data, why = cache.read_regular(tmp_path / "t.json" / "x")
    assert data is None and why == "unreadable (Not a directory)"


def test_candidates_are_the_sorted_entry_names_of_the_key_only(scene):
    key = cache.cache_key(scene.density)
    assert cache.candidates(scene, key) == []                    # no folder yet
    d = cache.densities_dir(scene)
    d.mkdir(parents=True)
    shas = ["f" * 64, "0" * 64]
    for s in shas:
        (d / f"{key}-{s}.json").write_text("{}")
    for name in (f"{key}-{'0' * 63}.json", f"{key}-{'A' * 64}.json", f"{key}-{'0' * 64}.py", f"{'1' * 64}-{'0' * 64}.json",
                 f"{key}-{'0' * 64}.json.tmp", "xi.py"):
        (d / name).write_text("{}")
    want = [d / f"{key}-{'0' * 64}.json", d / f"{key}-{'f' * 64}.json"]
    assert cache.candidates(scene, key) == want
    fd = os.open(d, os.O_RDONLY | os.O_DIRECTORY)
    try:
        assert cache.candidates(scene, key, fd) == want
    finally:
        os.close(fd)


def test_the_folder_checks_refuse_in_these_words(scene, tmp_path, monkeypatch):
    c = Path(scene.output.cache_dir)
    d = c / "densities"
    cache.check_folder(scene)                                    # nothing there yet: fine
    c.mkdir()
    d.write_text("")
    with pytest.raises(InputError) as e:
        cache.check_folder(scene)
    assert str(e.value) == f"s.toml: [output] cache_dir: {str(d)!r} exists and is not a folder (the density cache)"
    with pytest.raises(InputError) as e:                          # and when it is opened
        cache.lookup(scene)
    assert "exists and is not a folder" in str(e.value)
    d.unlink()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    d.symlink_to(elsewhere)
    with pytest.raises(InputError) as e:
        cache.check_folder(scene)
    assert str(e.value) == (f"s.toml: [output] cache_dir: {str(d)!r} is a symbolic link (to {str(elsewhere)!r}); "
                            "the density cache is never read or written through a link: remove the link (the folder "
                            "is made again)")
    d.unlink()
    c.rmdir()
    c.symlink_to(elsewhere)                                       # cache_dir itself a link out of the scene's folder
    with pytest.raises(InputError) as e:
        cache.check_folder(scene)
    assert str(e.value) == (f"s.toml: [output] cache_dir: {str(c)!r} is a symbolic link out of the scene's folder "
                            f"{str(scene.path.parent)!r} (to {str(elsewhere)!r}); the density cache is never written "
                            "through a link: remove it, or give a folder inside the scene's folder")
    monkeypatch.setenv("GRAINMECH_CACHE", str(c))                  # the user's own setting may be a link
    cache.check_folder(scene)
    monkeypatch.delenv("GRAINMECH_CACHE")
    c.unlink()
    inside = scene.path.parent / "real"
    inside.mkdir()
    c.symlink_to(inside)                                          # a link inside the scene's folder is fine
    cache.check_folder(scene)


def test_lookup_without_a_folder_and_with_only_rejected_files(scene):
    assert cache.lookup(scene) == (None, None, [])
    d = cache.densities_dir(scene)
    d.mkdir(parents=True)
    key = cache.cache_key(scene.density)
    text = cache.entry_text(entry_by_hand(key=key)) + " "        # a byte appended after the name was given
    name = f"{key}-{hashlib.sha256(text[:-1].encode()).hexdigest()}.json"
    (d / name).write_text(text)
    assert cache.lookup(scene) == (
        None, None, [f"{name}: its content does not match the sha256 in its name (edited or truncated)"])


# ------------------------------------------------------------------ computing, writing, using

def test_compute_entry_holds_the_harmonics_and_inputs_by_hand(scene):
    e = cache.compute_entry(scene)
    assert set(e) == set(cache.ENTRY_KEYS)
    assert e["format"] == FORMAT and e["key"] == cache.cache_key(scene.density)
    assert (e["expr"], e["normalize"], e["params"], e["grainmech_version"]) == (TEXT, False, {"e": 0.5}, version())
    assert e["method"] == "exact" and e["error_bound"] == 0.0
    # exact harmonics evaluated in floating point: within a few eps of the hand values
    assert e["A0"] == pytest.approx(1.0, abs=1e-15)
    assert list(e["harmonics"]) == NAMES
    for k in NAMES:
        assert e["harmonics"][k] == pytest.approx(BY_HAND[k], abs=1e-15), k


def test_compute_entry_normalises_and_falls_back_to_the_trapezoid_rule(tmp_path):
    text = "3*(1 + e*cos(2*t) + 0.25*sin(4*t))/(2*pi)"
    s = sc.load_scene(write(tmp_path / "n", CLOSED_FORM_SCENE + f'[density]\nkind = "expression"\nexpr = "{text}"\n'
                            'params = { e = 0.5 }\nnormalize = true\n[output]\ncache_dir = "c"\n'))
    e = cache.compute_entry(s)
    assert e["A0"] == pytest.approx(3.0, abs=1e-14) and e["normalize"] is True
    for k in NAMES:
        assert e["harmonics"][k] == pytest.approx(BY_HAND[k], abs=1e-15), k
    # normalize = false: the harmonics as written, not divided by A0; a scene accepts A0 within 1e-10 of 1
    near = "(1 + 9e-11 + e*cos(2*t) + 0.25*sin(4*t))/(2*pi)"
    s = sc.load_scene(write(tmp_path / "u", CLOSED_FORM_SCENE + f'[density]\nkind = "expression"\nexpr = "{near}"\n'
                            'params = { e = 0.5 }\nnormalize = false\n[output]\ncache_dir = "c"\n'))
    e = cache.compute_entry(s)
    assert e["A0"] == pytest.approx(1 + 9e-11, abs=1e-15) and e["normalize"] is False
    for k in NAMES:                               # divided by A0 they would move by 4.5e-11 and 2.3e-11
        assert e["harmonics"][k] == pytest.approx(BY_HAND[k], abs=1e-15), k
    s = sc.load_scene(write(tmp_path / "t", CLOSED_FORM_SCENE + '[density]\nkind = "expression"\n'
                            'expr = "exp(a*cos(t)**3)"\nparams = { a = 0.5 }\nnormalize = true\n'
                            '[output]\ncache_dir = "c"\n'))
    assert cache.compute_entry(s)["method"] == "trapezoid"


def test_compute_entry_reports_the_trapezoid_bound_of_the_harmonics_it_keeps(tmp_path):
    # the Poisson kernel xi = (1 - r^2) / (2 pi (1 - 2 r cos t + r^2)) at r = 2/7 (45 / (2 pi (53 - 28 cos t))):
    # a_m = 2 r^m exactly and no closed form for the reduction, so the trapezoid rule runs.  On N points its
    # estimate of a_m is the alias sum 2 (r^m + r^(N-m)) / (1 - r^N) (A0: (1 + r^N) / (1 - r^N)), and the bound it
    # reports is the largest |N-point - N/2-point| difference over m = 0..6, the harmonics the entry keeps.  At
    # N = 64 that is 1.43e-14 < 1e-13 (the rule stops there); over m = 0..7 it would be 5.0e-14 (r^25 against r^26)
    from fractions import Fraction

    r = Fraction(2, 7)

    def alias_sum(N, m):
        return (1 + r**N) / (1 - r**N) if m == 0 else 2 * (r**m + r**(N - m)) / (1 - r**N)

    def bound(N, order):
        return float(max(abs(alias_sum(N, m) - alias_sum(N // 2, m)) for m in range(order + 1)))

    assert bound(64, 6) < 1e-13 * 1.0 < bound(32, 6)   # N = 64 is the first grid the rule accepts (scale 1)
    s = sc.load_scene(write(tmp_path / "p", CLOSED_FORM_SCENE + '[density]\nkind = "expression"\n'
                            'expr = "45/(2*pi*(53 - 28*cos(t)))"\nnormalize = false\n[output]\ncache_dir = "c"\n'))
    e = cache.compute_entry(s)
    assert e["method"] == "trapezoid" and e["A0"] == pytest.approx(1.0, abs=1e-15)
    # FFT of 64 values of size < 0.3 in double precision: each coefficient within a few 1e-17 of its alias sum,
    # so the reported difference within 1e-15 of the exact one (the bound over m = 0..7 is 3.6e-14 away)
    assert e["error_bound"] == pytest.approx(bound(64, 6), abs=1e-15)
    assert bound(64, 7) - bound(64, 6) > 3e-14
    for m in (2, 4, 6):                               # a_m = 2 r^m, b_m = 0: within the bound and round-off
        assert e["harmonics"][f"a{m}"] == pytest.approx(float(2 * r**m), abs=1e-15), m
        assert e["harmonics"][f"b{m}"] == pytest.approx(0.0, abs=1e-15), m


def test_write_entry_names_the_file_by_its_content(scene):
    entry = entry_by_hand(key=cache.cache_key(scene.density))
    p = cache.write_entry(scene, entry)
    text = json.dumps(entry, sort_keys=True, indent=1) + "\n"
    assert p.read_text() == text
    assert p == cache.densities_dir(scene) / f"{entry['key']}-{hashlib.sha256(text.encode()).hexdigest()}.json"


def test_a_file_changed_at_the_same_path_is_refused_removed_and_computed_again(scene):
    notes = []
    entry, path, cached = cache.ensure_harmonics(scene, notes.append)
    assert not cached and notes == [] and path.parent == cache.densities_dir(scene)
    original = path.read_bytes()
    e2, p2, cached = cache.ensure_harmonics(scene, notes.append)
    assert cached and p2 == path and notes == [] and e2["harmonics"] == entry["harmonics"]
    # the same name, new content: a2 moved by 0.1 (the hash in the name no longer matches)
    path.write_text(path.read_text().replace('"a2": 0.5', '"a2": 0.6'))
    e3, p3, cached = cache.ensure_harmonics(scene, notes.append)
    assert not cached and p3 == path and path.read_bytes() == original
    assert notes == [f"cached density harmonics in {cache.densities_dir(scene)} not used ({path.name}: its content "
                     "does not match the sha256 in its name (edited or truncated)); computing them"]
    assert e3["harmonics"]["a2"] == pytest.approx(0.5, abs=1e-15)


def test_rejected_files_and_links_are_removed_but_folders_kept(scene, tmp_path):
    key = cache.cache_key(scene.density)
    d = cache.densities_dir(scene)
    d.mkdir(parents=True)
    target = tmp_path / "target.json"
    target.write_text("kept")
    link = d / f"{key}-{'1' * 64}.json"
    link.symlink_to(target)
    folder = d / f"{key}-{'2' * 64}.json"
    folder.mkdir()
    planted = d / f"{key}-{'3' * 64}.json"
    planted.write_text("{}")
    notes = []
    entry, path, cached = cache.ensure_harmonics(scene, notes.append)
    assert not cached and path is not None
    assert not os.path.lexists(link) and target.read_text() == "kept" and not planted.exists() and folder.is_dir()
    assert notes == [f"cached density harmonics in {d} not used ({link.name}: a symbolic link (never followed); "
                     f"{folder.name}: not a regular file; {planted.name}: its content does not match the sha256 in "
                     "its name (edited or truncated)); computing them"]


def test_a_rejected_file_that_cannot_be_removed_is_named(scene, monkeypatch):
    key = cache.cache_key(scene.density)
    d = cache.densities_dir(scene)
    d.mkdir(parents=True)
    planted = d / f"{key}-{'3' * 64}.json"
    planted.write_text("{}")
    real = os.unlink

    def refuse(path, *a, **k):
        if str(path) == str(planted):
            raise PermissionError(errno.EPERM, "Operation not permitted")
        return real(path, *a, **k)

    monkeypatch.setattr(os, "unlink", refuse)
    notes = []
    entry, path, cached = cache.ensure_harmonics(scene, notes.append)
    assert not cached and path is not None and planted.exists()
    assert notes[1] == f"could not remove the rejected cache file {planted} (Operation not permitted)"
    cache.ensure_harmonics(scene)                 # without a notice: nothing to tell, no error


def _valid_and_rejected(scene, reject_by):
    """The scene's entry written, and a planted file whose name sorts before it, rejected by ``reject_by``."""
    entry, path, _ = cache.ensure_harmonics(scene)
    sha = path.name.split("-")[1][:64]
    key = cache.cache_key(scene.density)
    if reject_by == "hash":
        bad = path.parent / f"{key}-{'0' * 64}.json"
        bad.write_text("{}")
        return path, bad
    for i in range(1, 200):                      # a wrong entry whose content hash sorts before the valid one's
        doc = dict(entry, harmonics=dict(entry["harmonics"], a2=0.5 + 1e-6 * i))
        text = cache.entry_text(doc)
        s = hashlib.sha256(text.encode()).hexdigest()
        if s < sha:
            bad = path.parent / f"{key}-{s}.json"
            bad.write_text(text)
            return path, bad
    raise AssertionError("no hash below the valid one's in 200 tries")


@pytest.mark.parametrize("reject_by", ["hash", "quadrature"])
def test_a_rejected_file_before_a_valid_one_does_not_stop_the_lookup(scene, reject_by):
    path, bad = _valid_and_rejected(scene, reject_by)
    assert cache.candidates(scene, cache.cache_key(scene.density)) == [bad, path]
    entry, p, why = cache.lookup(scene)
    assert p == path and why == [] and entry["harmonics"]["a2"] == pytest.approx(0.5, abs=1e-15)


def test_the_folder_opened_is_the_one_listed_and_read(scene, tmp_path, monkeypatch):
    # densities/ swapped for a link to planted names after it was opened, just before its names are listed: they
    # are listed from the open folder, so the valid entry there is found and nothing behind the link is looked at
    entry, path, _ = cache.ensure_harmonics(scene)
    d = cache.densities_dir(scene)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / f"{cache.cache_key(scene.density)}-{'0' * 64}.json").write_text("{}")
    real, listed = os.scandir, []

    def swap_then_scan(where):
        if (isinstance(where, int) or str(where) == str(d)) and not d.is_symlink():   # the listing of densities/
            d.rename(d.with_name("densities.old"))
            d.symlink_to(elsewhere)
        listed.append(where)
        return real(where)

    monkeypatch.setattr(os, "scandir", swap_then_scan)
    e, p, why = cache.lookup(scene)
    assert listed and why == [] and e is not None and p == path


def test_a_densities_folder_swapped_for_a_file_after_the_check_is_refused(scene, monkeypatch):
    cache.ensure_harmonics(scene)
    d = cache.densities_dir(scene)
    real = cache.check_folder

    def check_then_swap(s):
        real(s)
        if d.is_dir() and not d.is_symlink():
            for f in d.iterdir():
                f.unlink()
            d.rmdir()
            d.write_text("")

    monkeypatch.setattr(cache, "check_folder", check_then_swap)
    with pytest.raises(InputError) as e:
        cache.lookup(scene)
    assert "exists and is not a folder" in str(e.value)


def test_a_cache_dir_that_is_a_file_cannot_be_opened_in_these_words(scene):
    c = Path(scene.output.cache_dir)
    c.write_text("")
    d = c / "densities"
    with pytest.raises(InputError) as e:
        cache.lookup(scene)
    assert str(e.value) == f"s.toml: [output] cache_dir: cannot open {str(d)!r} (Not a directory)"


def test_harmonics_no_quadrature_can_confirm_are_not_written(tmp_path):
    s = sc.load_scene(write(tmp_path / "k", CLOSED_FORM_SCENE + '[density]\nkind = "expression"\n'
                            'expr = "abs(cos(t))/4"\n[output]\ncache_dir = "c"\n'))
    entry, path, cached = cache.ensure_harmonics(s)
    assert path is None and not cached and entry["method"] == "trapezoid"
    d = cache.densities_dir(s)
    assert not d.exists() or list(d.iterdir()) == []
