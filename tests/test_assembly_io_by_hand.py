"""Assembly files, the command line's spec and the size limits by hand (runtime/assembly/io.py, spec.py,
limits.py).

The files' contents are read back with ``zipfile``, ``numpy.lib.format`` and ``json`` and compared with the
keys and values of the format written out here (docs/conventions.md: assembly B of Section 4.1); archives
are built byte by byte for the header checks; a spec's parsed fields are compared with the builders'
arguments typed in (a stand-in packing records what it is asked for: jamming a packing takes seconds);
the limits' estimates with the rules of the module docstring evaluated here, and each limit at its
boundary (``MAX_GRAINS`` and ``MAX_MEMBER_ELEMENTS`` lowered for the test).  Refusals are checked by
their whole words.  Written for the surviving mutants of ``tools/mutation.py assembly``.
"""

from __future__ import annotations

import importlib.util
import io as _io
import json
import math
import os
import struct
import zipfile

import numpy as np
import pytest

from grainmech.errors import InputError, RefusedError
from grainmech.runtime import packing
from grainmech.runtime.assembly import Assembly, from_spec, io, limits, load, paper_assembly, save
from grainmech.runtime.assembly.spec import SPEC_HELP

H = math.sqrt(3.0) / 2.0
#: positions typed in against products of the same doubles: a few ulps of coordinates below 10
POS = 1e-14
B_CENTRES = [[1, 0], [0.5, H], [1.5, H], [0, 2 * H], [1, 2 * H], [0.5, 3 * H], [1.5, 3 * H]]


def close(a, b, tol=POS):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


def npy_bytes(arr, version=(1, 0)) -> bytes:
    f = _io.BytesIO()
    np.lib.format.write_array(f, np.asarray(arr), version=version, allow_pickle=True)
    return f.getvalue()


def archive(path, members: dict) -> None:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def refusal(call, *args, kind=ValueError):
    with pytest.raises(kind) as e:
        call(*args)
    return str(e.value)


# ------------------------------------------------------------------ saving

def test_the_npz_file_holds_the_format_keys_by_hand(tmp_path):
    p = save(paper_assembly("B"), tmp_path / "b.npz")
    assert p == tmp_path / "b.npz"
    with np.load(p, allow_pickle=False) as z:
        assert set(z.files) == {"format", "version", "name", "centres", "radii", "cell", "boundary", "anchor_branch"}
        assert str(z["format"]) == "grainmech-assembly" and int(z["version"]) == 1 and str(z["name"]) == "B"
        assert close(z["centres"], B_CENTRES) and close(z["radii"], [0.5] * 7) and close(z["cell"], np.diag([2, 4 * H]))
        assert z["boundary"].tolist() == [False] + [True] * 6
        assert close(z["anchor_branch"][0], [0.5, H]) and np.isnan(z["anchor_branch"][1:]).all()
    q = save(Assembly(centres=[[0.5, 0.5]], radii=[0.25], cell=np.eye(2), name="one"), tmp_path / "one.NPZ")
    with np.load(q, allow_pickle=False) as z:
        assert set(z.files) == {"format", "version", "name", "centres", "radii", "cell"}


def test_the_json_file_holds_the_format_keys_by_hand(tmp_path):
    p = save(paper_assembly("B"), tmp_path / "b.json")
    doc = json.loads(p.read_text(encoding="utf-8"))
    assert set(doc) == {"format", "version", "name", "centres", "radii", "cell", "boundary", "anchor_branch"}
    assert (doc["format"], doc["version"], doc["name"]) == ("grainmech-assembly", 1, "B")
    assert close(doc["centres"], B_CENTRES) and doc["radii"] == [0.5] * 7
    assert doc["boundary"] == [False] + [True] * 6
    assert close(doc["anchor_branch"][0], [0.5, H]) and doc["anchor_branch"][1:] == [[None, None]] * 6
    q = save(Assembly(centres=[[0.5, 0.5]], radii=[0.25], cell=np.eye(2), name="one"), tmp_path / "one.json")
    assert json.loads(q.read_text()) == {"format": "grainmech-assembly", "version": 1, "name": "one",
                                         "centres": [[0.5, 0.5]], "radii": [0.25], "cell": [[1.0, 0.0], [0.0, 1.0]]}


def test_saving_refuses_an_unknown_suffix_and_a_missing_folder(tmp_path):
    a = paper_assembly("A")
    assert refusal(save, a, tmp_path / "a.txt") == f"{tmp_path / 'a.txt'}: unknown assembly file type '.txt'; " \
                                                    "expected .npz or .json"
    p = tmp_path / "no" / "a.json"
    assert refusal(save, a, p, kind=FileNotFoundError) == f"{p}: directory {tmp_path / 'no'} does not exist"


# ------------------------------------------------------------------ loading

def test_both_forms_load_back_exactly(tmp_path):
    b = paper_assembly("B", diameter=0.1)
    for name in ("b.npz", "b.JSON"):
        c = load(save(b, tmp_path / name))
        assert np.array_equal(c.centres, b.centres) and np.array_equal(c.cell, b.cell) and c.name == "B"
        assert c.boundary.tolist() == b.boundary.tolist()
        assert np.array_equal(c.anchor_branch, b.anchor_branch, equal_nan=True)


def doc_json(tmp_path, **changes):
    doc = {"format": "grainmech-assembly", "version": 1, "name": "x", "centres": [[0.5, 0.5], [0.5, 1.5]],
           "radii": [0.25, 0.25], "cell": [[1.0, 0.0], [0.0, 2.0]]}
    doc.update(changes)
    for k in [k for k, v in doc.items() if v is KeyError]:
        del doc[k]
    p = tmp_path / "a.json"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("changes, words", [
    (dict(format=KeyError, cell=KeyError), "missing key(s) 'format', 'cell'"),
    (dict(format="grainmech-assembly-2"), "key 'format' is 'grainmech-assembly-2', expected 'grainmech-assembly'"),
    (dict(version=2), "key 'version' is 2; this grainmech reads versions 1..1"),
    (dict(version=0), "key 'version' is 0; this grainmech reads versions 1..1"),
    (dict(version=True), "key 'version' is True; this grainmech reads versions 1..1"),
    (dict(version=1.0), "key 'version' is 1.0; this grainmech reads versions 1..1"),
    (dict(version="1"), "key 'version' is '1'; this grainmech reads versions 1..1"),
    (dict(name=3), "key 'name' must be a string"),
    (dict(boundary=[1, 0]), "key 'boundary' must hold booleans, got dtype int64"),
    (dict(anchor_branch=[1.0, 2.0]), "key 'anchor_branch' must be a list of [x, y] rows"),
    (dict(radii=[0.25, -0.25]), "radius of grain 1 must be positive, got -0.25"),
])
def test_a_json_file_that_is_not_an_assembly_is_refused_in_these_words(tmp_path, changes, words):
    p = doc_json(tmp_path, **changes)
    assert refusal(load, p) == f"{p}: {words}"


def test_json_nulls_in_the_anchors_are_nan_and_a_list_document_is_refused(tmp_path):
    p = doc_json(tmp_path, boundary=[True, False], anchor_branch=[[None, None], [0.5, 0.0]])
    a = load(p)
    assert a.boundary.tolist() == [True, False] and np.isnan(a.anchor_branch[0]).all()
    assert a.anchor_branch[1].tolist() == [0.5, 0.0]
    assert load(doc_json(tmp_path, anchor_branch=None)).anchor_branch is None
    p.write_text("[1, 2]")
    assert refusal(load, p) == (f"{p}: the JSON document must be an object with keys format, version, name, centres, "
                                "radii, cell")


def test_the_json_size_bound_at_its_boundary(tmp_path, monkeypatch):
    monkeypatch.setattr(io, "MAX_GRAINS", 1)                    # 400 bytes of JSON text per grain
    p = doc_json(tmp_path, centres=[[0.5, 0.5]], radii=[0.25])
    text = p.read_text()
    p.write_text(text + " " * (400 - len(text)))
    assert load(p).n_grains == 1                               # exactly 400 bytes
    p.write_text(text + " " * (401 - len(text)))
    assert refusal(load, p) == (f"{p}: {401 / 2**30:.3g} GiB is more than a JSON assembly of 1 grains can hold; "
                                "use .npz")


def npz(tmp_path, **arrays):
    base = dict(format=np.array("grainmech-assembly"), version=np.array(1), name=np.array("x"),
                centres=np.array([[0.5, 0.5], [0.5, 1.5]]), radii=np.array([0.25, 0.25]), cell=np.diag([1.0, 2.0]))
    base.update(arrays)
    p = tmp_path / "a.npz"
    np.savez(p, **{k: v for k, v in base.items() if v is not None})
    return p


@pytest.mark.parametrize("arrays, words", [
    (dict(format=np.array(1)), "key 'format' must be a string"),
    (dict(name=np.array(["x"])), "key 'name' must be a string"),
    (dict(version=np.array(2)), "key 'version' is 2; this grainmech reads versions 1..1"),
    (dict(version=np.array(True)), "key 'version' is True; this grainmech reads versions 1..1"),
    (dict(centres=np.array([[0.5, 0.5], [0.5, 1.5j]])), "key 'centres' holds complex numbers; an assembly is real"),
    (dict(version=None, name=None), "missing key(s) 'version', 'name'"),
    (dict(radii=np.array(0.25)), "radii must have shape [n], got []"),
])
def test_an_npz_file_that_is_not_an_assembly_is_refused_in_these_words(tmp_path, arrays, words):
    p = npz(tmp_path, **arrays)
    assert refusal(load, p) == f"{p}: {words}"


def test_the_npz_grain_count_is_refused_from_its_header_at_the_boundary(tmp_path, monkeypatch):
    monkeypatch.setattr(io, "MAX_GRAINS", 2)
    monkeypatch.setattr(limits, "MAX_GRAINS", 2)
    assert load(npz(tmp_path)).n_grains == 2
    p = npz(tmp_path, centres=np.array([[0.5, 0.2], [0.5, 0.9], [0.5, 1.6]]), radii=np.array([0.1] * 3))
    assert refusal(load, p, kind=RefusedError) == f"{p}: 3 grains is more than the 2 grainmech builds or reads"


# ------------------------------------------------------------------ archive headers

def test_npz_members_reads_shapes_and_dtypes_from_the_headers(tmp_path):
    p = tmp_path / "m.npz"
    archive(p, {"a.npy": npy_bytes(np.zeros((2, 3))), "b.npy": npy_bytes(np.array("abc")),
                "c.npy": npy_bytes(np.arange(4, dtype=np.int32), version=(2, 0))})
    assert limits.npz_members(p) == {"a": ((2, 3), np.dtype(float)), "b": ((), np.dtype("<U3")),
                                     "c": ((4,), np.dtype(np.int32))}


def test_npz_member_counts_at_the_boundary(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_MEMBER_ELEMENTS", 6)
    p = tmp_path / "m.npz"
    archive(p, {"a.npy": npy_bytes(np.zeros((2, 3)))})
    assert limits.npz_members(p) == {"a": ((2, 3), np.dtype(float))}
    archive(p, {"a.npy": npy_bytes(np.zeros(7))})
    assert refusal(limits.npz_members, p, kind=RefusedError) == (
        f"{p}: member 'a' declares shape [7] (7 values), more than the 6 an assembly may hold")


def test_npz_archives_that_are_not_assembly_archives_are_refused_in_these_words(tmp_path):
    p = tmp_path / "m.npz"
    p.write_text("not a zip")
    assert refusal(limits.npz_members, p, kind=InputError).startswith(f"{p}: not a readable .npz archive (")
    archive(p, {"a.txt": b"x"})
    assert refusal(limits.npz_members, p, kind=InputError) == f"{p}: member 'a.txt' is not a .npy array"
    archive(p, {"a.npy": npy_bytes(np.array([None, 1], dtype=object))})
    assert refusal(limits.npz_members, p, kind=InputError) == (
        f"{p}: member 'a' holds Python objects (pickles are never loaded)")
    archive(p, {"a.npy": npy_bytes(np.zeros(2), version=(3, 0))})
    assert refusal(limits.npz_members, p, kind=InputError) == (
        f"{p}: member 'a' has no readable .npy header (unsupported .npy format version (3, 0))")
    archive(p, {"a.npy": b"hello"})
    assert refusal(limits.npz_members, p, kind=InputError).startswith(f"{p}: member 'a' has no readable .npy header (")
    full = npy_bytes(np.zeros(4))
    archive(p, {"a.npy": full[:-8]})                          # one double short
    assert refusal(limits.npz_members, p, kind=InputError) == (
        f"{p}: member 'a' is {len(full) - 8} bytes, but its header declares {len(full)} (truncated or inconsistent "
        "archive)")
    archive(p, {"a.npy": full + b"\0" * 8})                   # one double too many
    assert "(truncated or inconsistent archive)" in refusal(limits.npz_members, p, kind=InputError)


# ------------------------------------------------------------------ memory estimates and the grain limit

def test_machine_memory_is_pages_times_page_size_or_zero(monkeypatch):
    assert limits.machine_memory() == os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")

    def unknown(name):
        raise ValueError(name)

    monkeypatch.setattr(os, "sysconf", unknown)
    assert limits.machine_memory() == 0


@pytest.fixture(params=[True, False], ids=["cholmod", "superlu"])
def cholmod(request, monkeypatch):
    """Whether scikit-sparse is found (``_superlu`` asks importlib, never imports it)."""
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: (object() if request.param else None) if name == "sksparse" else real(name, *a))
    return request.param


def test_identify_bytes_by_the_docstrings_rules(cholmod):
    assert limits.identify_bytes(10) == 160_000 and limits.identify_bytes(10, 2, "cg") == 160_000
    assert limits.identify_bytes(10, 3, "cg") == 300_000
    assert limits.identify_bytes(10_000, 3, "splu") == 11_700_000_000
    assert limits.identify_bytes(10_000, 3, "cholmod") == 1_500_000_000
    assert limits.identify_bytes(20_000, 3, "splu") == int(11.7e9 * 2 ** 1.55)
    assert limits.identify_bytes(20_000, 3, "cholmod") == int(1.5e9 * 2 ** 1.33)
    auto = 1_500_000_000 if cholmod else 11_700_000_000
    assert limits.identify_bytes(10_000, 3) == limits.identify_bytes(10_000, 3, "auto") == auto


def test_the_memory_refusals_name_the_rule_in_these_words(cholmod):
    w = refusal(limits.check_grains, 10, "w", True, 1000, kind=RefusedError)
    assert w == (f"w: identifying 10 grains needs about {160_000 / 2**30:.3g} GiB (16 kB per grain), more than this "
                 f"machine's {1000 / 2**30:.3g} GiB")
    w = refusal(limits.check_grains, 10, "w", True, 1000, 3, "cg", kind=RefusedError)
    assert w == (f"w: identifying 10 spheres needs about {300_000 / 2**30:.3g} GiB (30 kB per sphere with "
                 f"solver='cg'), more than this machine's {1000 / 2**30:.3g} GiB")
    splu = ("11.7 GB at 1e4 spheres with SuperLU, growing as N^1.55; CHOLMOD (pip install '.[fast]') needs 1.5 GB, "
            "solver='cg' 30 kB per sphere")
    chol = "1.5 GB at 1e4 spheres, growing as N^1.33; solver='cg' needs 30 kB per sphere"
    for solver, rule, need in (("splu", splu, int(11.7e9 * 0.001 ** 1.55)), ("cholmod", chol, int(1.5e9 * 0.001 ** 1.33)),
                               ("auto", chol if cholmod else splu,
                                int(1.5e9 * 0.001 ** 1.33) if cholmod else int(11.7e9 * 0.001 ** 1.55))):
        w = refusal(limits.check_grains, 10, "w", True, 1000, 3, solver, kind=RefusedError)
        assert w == (f"w: identifying 10 spheres needs about {need / 2**30:.3g} GiB ({rule}), more than this "
                     f"machine's {1000 / 2**30:.3g} GiB"), solver
        if solver == "auto":                                     # the default solver is "auto"
            assert refusal(limits.check_grains, 10, "w", True, 1000, 3, kind=RefusedError) == w


def test_the_memory_bound_at_its_boundary(monkeypatch):
    limits.check_grains(10, "w", memory=160_000)                # the estimate equal to the memory: accepted
    with pytest.raises(RefusedError):
        limits.check_grains(10, "w", memory=159_999)
    limits.check_grains(10, "w", memory=0)                      # memory unknown: no bound
    limits.check_grains(10**6, "w", identify=False, memory=1)   # only identify is bounded by memory
    monkeypatch.setattr(limits, "machine_memory", lambda: 159_999)
    with pytest.raises(RefusedError, match="more than this machine's"):
        limits.check_grains(10, "w")
    monkeypatch.setattr(limits, "machine_memory", lambda: 0)
    limits.check_grains(10**6, "w")


def test_the_grain_limit_at_its_boundary_and_for_huge_integers():
    limits.check_grains(20_000_000, "w", identify=False)
    assert refusal(limits.check_grains, 20_000_001, "w", False, kind=RefusedError) == (
        "w: 2e+07 grains is more than the 2e+07 grainmech builds or reads")
    assert refusal(limits.check_grains, 10**300 - 1, "w", False, kind=RefusedError) == (
        "w: 1e+300 grains is more than the 2e+07 grainmech builds or reads")
    assert refusal(limits.check_grains, 10**300, "w", False, kind=RefusedError) == (
        "w: an integer of 301 digits of grains is more than the 2e+07 grainmech builds or reads")


# ------------------------------------------------------------------ the spec

def test_the_paper_assemblies_and_the_hexagonal_lattice_by_spec():
    assert close(from_spec("A").centres, [[0, 0], [0.5, H]]) and from_spec(" b ").name == "B"
    assert from_spec("c").n_grains == 10 and from_spec("C").boundary.tolist().count(False) == 3
    h = from_spec("hexagonal:2:2")
    assert close(h.centres, [[0, 0], [1, 0], [0.5, H], [1.5, H]]) and close(h.radii, [0.5] * 4)
    h = from_spec("HexaGonal: 1 :2:2.5")
    assert close(h.centres, [[0, 0], [1.25, 2.5 * H]]) and close(h.radii, [1.25, 1.25]) and h.name == "hexagonal 1x2"


def test_the_sphere_crystals_by_spec():
    s = from_spec("sc:1:1:2")
    assert close(s.centres, [[0, 0, 0], [0, 0, 1]]) and close(s.radii, [0.5, 0.5]) and s.name == "sc 1x1x2"
    f = from_spec("FCC:1:1:1:1.4142135623730951")                 # d = sqrt 2: a = 2
    assert close(f.centres, [[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]]) and f.name == "fcc 1x1x1"
    b = from_spec("bcc:2:1:1")
    assert b.n_grains == 4 and b.name == "bcc 2x1x1"


@pytest.fixture
def stand_in(monkeypatch):
    """A packing that records what the spec asked for (jamming one takes seconds)."""
    calls = []

    def make(kind):
        def build(n, seed, overlap):
            calls.append((kind, n, seed, overlap))
            return Assembly(centres=[[0.5, 0.5]], radii=[0.1], cell=np.eye(2), name=f"{kind} N={n}")
        return build

    monkeypatch.setattr(packing, "tridisperse", make("tridisperse"))
    monkeypatch.setattr(packing, "spheres", make("spheres"))
    return calls


def test_a_packing_spec_passes_its_fields_and_names_the_overlap(stand_in):
    a = from_spec("tridisperse:288:2015")
    assert stand_in[-1] == ("tridisperse", 288, 2015, 0.01) and a.name == "tridisperse N=288 overlap=0.01"
    a = from_spec("Spheres:64:7:0.0001")
    assert stand_in[-1] == ("spheres", 64, 7, 1e-4) and a.name == "spheres N=64 overlap=0.0001"
    from_spec("tridisperse:8:1:0.0999")
    assert stand_in[-1][3] == 0.0999


@pytest.mark.parametrize("spec, words", [
    ("hexagonal:0x2:2", "assembly spec 'hexagonal:0x2:2': NX must be an integer, got '0x2'"),
    ("hexagonal:2:2.0", "assembly spec 'hexagonal:2:2.0': NY must be an integer, got '2.0'"),
    ("sc:1:1:z", "assembly spec 'sc:1:1:z': NZ must be an integer, got 'z'"),
    ("sc:x:1:1", "assembly spec 'sc:x:1:1': NX must be an integer, got 'x'"),
    ("bcc:1:y:1", "assembly spec 'bcc:1:y:1': NY must be an integer, got 'y'"),
    ("hexagonal:2:2:abc", "assembly spec 'hexagonal:2:2:abc': D must be a number of mm, got 'abc'"),
    ("sc:1:1:1:mm", "assembly spec 'sc:1:1:1:mm': D must be a number of mm, got 'mm'"),
    ("tridisperse:x:1", "assembly spec 'tridisperse:x:1': N must be an integer, got 'x'"),
    ("spheres:8:s", "assembly spec 'spheres:8:s': SEED must be an integer, got 's'"),
    ("tridisperse:8:1:x", "assembly spec 'tridisperse:8:1:x': OVERLAP must be a number (the mean relative contact "
                          "overlap, e.g. 0.01), got 'x'"),
    ("tridisperse:8:1:0", "assembly spec 'tridisperse:8:1:0': OVERLAP must be in (0, 0.1), got '0'"),
    ("tridisperse:8:1:0.1", "assembly spec 'tridisperse:8:1:0.1': OVERLAP must be in (0, 0.1), got '0.1'"),
    ("spheres:8:1:-0.01", "assembly spec 'spheres:8:1:-0.01': OVERLAP must be in (0, 0.1), got '-0.01'"),
    ("hexagonal:" + "1" * 31 + ":2", "assembly spec 'hexagonal:" + "1" * 30 + "'...: NX has 31 digits; grainmech "
                                     "builds at most 2e7 grains"),           # the spec's first 40 characters
])
def test_spec_fields_that_are_not_numbers_are_refused_in_these_words(stand_in, spec, words):
    assert refusal(from_spec, spec) == words
    assert stand_in == []


@pytest.mark.parametrize("spec", ["hexagonal:2", "hexagonal:2:2:1:1", "sc:1:1", "bcc:1:1:1:1:1", "diamond:1:1:1",
                                  "tridisperse:8", "spheres:8:1:0.01:2", "D", "a.txt", ""])
def test_specs_of_no_known_form_are_refused_naming_the_forms(stand_in, spec):
    assert refusal(from_spec, spec) == f"cannot read assembly spec {spec!r}; expected {SPEC_HELP}"
    assert stand_in == []


def test_a_30_digit_count_is_read_and_refused_by_the_grain_limit():
    with pytest.raises(RefusedError) as e:
        from_spec("hexagonal:" + "1" * 30 + ":2")
    assert str(e.value).startswith("hexagonal cell " + "1" * 30 + " x 2: 2.22e+29 grains is more than the 2e+07")


def test_a_file_spec_is_loaded_by_its_suffix(tmp_path):
    p = save(paper_assembly("B"), tmp_path / "b.JSON")
    b = from_spec(f" {p} ")
    assert close(b.centres, B_CENTRES) and b.name == "B"
    q = save(paper_assembly("A"), tmp_path / "a.npz")
    assert close(from_spec(str(q)).centres, [[0, 0], [0.5, H]])


def npy_with_header(header: str, length: int, data: bytes = b"") -> bytes:
    """A version 1.0 ``.npy`` member whose header text is ``header`` padded with spaces to ``length`` bytes."""
    text = header + " " * (length - len(header) - 1) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", length) + text.encode("latin1") + data


def test_a_header_longer_than_10000_bytes_is_refused(tmp_path):
    p = tmp_path / "m.npz"
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }"
    archive(p, {"a.npy": npy_with_header(header, 10_000, np.zeros(2).tobytes())})
    assert limits.npz_members(p) == {"a": ((2,), np.dtype(float))}
    archive(p, {"a.npy": npy_with_header(header, 10_001, np.zeros(2).tobytes())})
    assert refusal(limits.npz_members, p, kind=InputError).startswith(
        f"{p}: member 'a' has no readable .npy header (Header info length (10001) is large")


def test_a_declared_count_beyond_int64_is_counted_exactly_and_refused(tmp_path):
    # 2^32 x 2^32 = 2^64 values: an int64 product would wrap to 0
    p = tmp_path / "m.npz"
    archive(p, {"a.npy": npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
                                         128)})
    assert refusal(limits.npz_members, p, kind=RefusedError) == (
        f"{p}: member 'a' declares shape [4294967296, 4294967296] (1.84e+19 values), more than the 4e+07 an assembly "
        "may hold")


def test_an_archive_whose_data_fails_its_checksum_is_refused_after_its_headers_pass(tmp_path):
    # a stored (uncompressed) member of 16 kB with its last byte changed: its header and size are right, and the
    # header is read from its first few kB, so only reading the data to its end finds the CRC-32 mismatch
    p = npz(tmp_path, radii=np.append(np.full(1999, 0.25), 0.123456789))
    raw = bytearray(p.read_bytes())
    at = bytes(raw).index(np.float64(0.123456789).tobytes())
    raw[at] ^= 1
    p.write_bytes(bytes(raw))
    assert set(limits.npz_members(p)) == {"format", "version", "name", "centres", "radii", "cell"}
    assert refusal(load, p).startswith(f"{p}: not a readable .npz assembly file (")
