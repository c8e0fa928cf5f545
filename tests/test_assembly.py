"""Assembly validation, immutability, IO round trips and the CLI spec parser."""

import json

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, from_spec, hexagonal, load, paper_assembly, save

CELL = np.diag([1.0, 2.0])


def _ok(**kw):
    base = dict(centres=[[0.25, 0.5], [0.75, 1.5]], radii=[0.2, 0.2], cell=CELL)
    base.update(kw)
    return Assembly(**base)


def test_paper_and_hexagonal_builders_validate():
    # counts from the conventions: A 1x2 sites, B 2x4 minus 1, C 2x6 minus 2
    assert [paper_assembly(k).n_grains for k in "ABC"] == [2, 7, 10]
    assert hexagonal(3, 4).n_grains == 12


@pytest.mark.parametrize("kw, words", [
    (dict(radii=[0.2, np.nan]), ["grain 1", "not finite"]),
    (dict(radii=[0.0, 0.2]), ["grain 0", "positive"]),
    (dict(radii=[0.2, -0.1]), ["grain 1", "positive"]),
    (dict(centres=[[0.25, np.inf], [0.75, 1.5]]), ["grain 0", "not finite"]),
    (dict(centres=[[0.25, 0.5], [1.25, 1.5]]), ["grain 1", "outside"]),
    (dict(centres=[[0.25, -0.01], [0.75, 1.5]]), ["grain 0", "outside"]),
    (dict(centres=[[0.25, 0.5, 0.0], [0.75, 1.5, 0.0]]), ["centres", "shape"]),
    (dict(radii=[0.2, 0.2, 0.2]), ["3 entries"]),
    (dict(radii=[[0.2, 0.2]]), ["radii", "shape"]),
    (dict(cell=np.eye(3)), ["cell", "shape"]),
    (dict(cell=[[1.0, 2.0], [1.0, 2.0]]), ["singular"]),
    (dict(cell=[[1.0, 0.0], [0.0, np.nan]]), ["cell", "finite"]),
    (dict(boundary=[True, False, True]), ["boundary", "shape"]),
    (dict(boundary=[1, 0]), ["boundary", "bool"]),
    (dict(anchor_branch=[[0.0, 1.0]]), ["anchor_branch", "shape"]),
    (dict(anchor_branch=[[np.inf, 1.0], [np.nan, np.nan]]), ["grain 0", "infinite"]),
])
def test_invalid_assemblies_raise_naming_the_problem(kw, words):
    with pytest.raises(ValueError) as exc:
        _ok(**kw)
    for w in words:
        assert w in str(exc.value)


def test_duplicate_disk_names_both_grains_also_across_the_periodic_edge():
    with pytest.raises(ValueError, match="grains 0 and 2 are duplicate"):
        Assembly(centres=[[0.3, 0.3], [0.6, 1.0], [0.3, 0.3]], radii=[0.1] * 3, cell=CELL)
    # x = 0 and x = 1 - 1e-13 are the same point of the periodic cell
    with pytest.raises(ValueError, match="grains 0 and 1 are duplicate"):
        Assembly(centres=[[0.0, 0.3], [1.0 - 1e-13, 0.3]], radii=[0.1] * 2, cell=CELL)
    # an oblique cell: (1, 0) + (0.5, 1) is the image of (0, 0)... so (1.5-1e-13, 1-1e-13)
    # minus the two lattice vectors is within 1e-12 of the origin
    cell = np.array([[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match="duplicate"):
        Assembly(centres=[[1e-13, 1e-13], [0.5 + 1 - 1e-13 - 1e-13, 1.0 - 1e-13]], radii=[0.1] * 2, cell=cell)


def test_centre_on_the_far_edge_within_tolerance_is_accepted():
    a = _ok(centres=[[0.25, 0.5], [1.0 + 1e-12, 1.5]])
    assert a.n_grains == 2


def test_arrays_are_read_only_and_copied():
    c = np.array([[0.25, 0.5], [0.75, 1.5]])
    a = _ok(centres=c)
    c[0, 0] = 0.9  # the caller's array is not the assembly's
    assert a.centres[0, 0] == 0.25
    for arr in (a.centres, a.radii, a.cell):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    b = paper_assembly("B")
    with pytest.raises(ValueError):
        b.boundary[0] = False
    with pytest.raises(ValueError):
        b.anchor_branch[0, 0] = 0.0


@pytest.mark.parametrize("ext", ["npz", "json"])
def test_round_trip_is_exact(tmp_path, ext):
    rng = np.random.default_rng(3)
    cell = np.array([[1.3, 0.4], [0.1, 0.9]])  # oblique, irrational-looking entries
    frac = rng.random((6, 2))
    x = frac @ cell.T
    anchor = np.full((6, 2), np.nan)
    anchor[2] = [0.1 / 3, np.pi]
    a = Assembly(centres=x, radii=rng.random(6) * 0.05 + 0.01, cell=cell, name="rand é",
                 boundary=np.array([True, False] * 3), anchor_branch=anchor)
    b = load(save(a, tmp_path / f"a.{ext}"))
    assert b.name == a.name
    for f in ("centres", "radii", "cell", "boundary"):
        assert np.array_equal(getattr(a, f), getattr(b, f))
    assert np.array_equal(a.anchor_branch, b.anchor_branch, equal_nan=True)
    assert [p.name for p in tmp_path.iterdir()] == [f"a.{ext}"]  # no temporary left behind
    c = load(save(paper_assembly("A"), tmp_path / f"p.{ext}"))
    assert c.boundary is not None and c.anchor_branch is not None
    d = load(save(hexagonal(2, 2), tmp_path / f"h.{ext}"))
    assert d.boundary is None and d.anchor_branch is None


def test_load_errors_name_the_file_and_the_key(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.json"):
        load(tmp_path / "nothere.json")
    with pytest.raises(ValueError, match="unknown assembly file type"):
        load(tmp_path / "x.txt")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"format": "grainmech-assembly", "version": 1, "name": "x", "centres": [[0.1, 0.1]],
                             "cell": [[1, 0], [0, 1]]}))
    with pytest.raises(ValueError, match=r"bad\.json: missing key\(s\) 'radii'"):
        load(p)
    p.write_text(json.dumps({"format": "grainmech-assembly", "version": 99, "name": "x", "centres": [[0.1, 0.1]],
                             "radii": [0.1], "cell": [[1, 0], [0, 1]]}))
    with pytest.raises(ValueError, match="'version'"):
        load(p)
    p.write_text(json.dumps({"format": "grainmech-assembly", "version": 1, "name": "x", "centres": [[0.1, 0.1]],
                             "radii": [-0.1], "cell": [[1, 0], [0, 1]]}))
    with pytest.raises(ValueError, match=r"bad\.json: radius of grain 0"):
        load(p)
    p.write_text("{not json")
    with pytest.raises(ValueError, match="bad.json"):
        load(p)
    q = tmp_path / "bad.npz"
    np.savez(q, format=np.array("grainmech-assembly"), version=np.array(1), name=np.array("x"),
             centres=np.zeros((1, 2)) + 0.1, cell=np.eye(2))
    with pytest.raises(ValueError, match=r"bad\.npz: missing key\(s\) 'radii'"):
        load(q)
    q2 = tmp_path / "obj.npz"
    np.savez(q2, format=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="obj.npz"):
        load(q2)


def test_from_spec():
    assert from_spec("b").n_grains == 7
    h = from_spec("hexagonal:2:4:0.5")
    assert h.n_grains == 8 and np.allclose(h.radii, 0.25)
    assert from_spec("hexagonal:1:2").radii[0] == 0.5
    for bad in ("D", "hexagonal:2", "hexagonal:x:2", "hexagonal:2:4:nan", "tridisperse:10", "__import__('os')"):
        with pytest.raises(ValueError):
            from_spec(bad)


def test_tile_repeats_the_cell_and_keeps_the_tensors_per_unit_volume():
    """Tiling a periodic packing: exactly nx*ny times the contacts, and the same periodic-mode
    C^M, C^m and affine A (an exact invariance: the original fluctuation field is also the
    supercell's equilibrium, and the energy is convex)."""
    from grainmech.runtime.assembly import tile
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.packing import tridisperse

    a = tridisperse(64, 1)
    t = tile(a, 2, 3)
    assert t.n_grains == 6 * a.n_grains and np.isclose(t.area, 6 * a.area, rtol=1e-14)
    np.testing.assert_array_equal(t.radii, np.tile(a.radii, 6))
    ca, ct = find_contacts(a.centres, a.radii, a.cell), find_contacts(t.centres, t.radii, t.cell)
    assert ct.n_contacts == 6 * ca.n_contacts
    for bc, tensors in (("periodic", ("C_M", "C_m")), ("affine", ("C_M", "C_m", "A"))):
        ra = identify(a, k_n=17.5, k_s=8.75, tensors=tensors, bc=bc, solver="splu")
        rt = identify(t, k_n=17.5, k_s=8.75, tensors=tensors, bc=bc, solver="splu")
        for name in tensors:
            x, y = np.asarray(getattr(ra, name)), np.asarray(getattr(rt, name))
            assert np.max(np.abs(x - y)) <= 1e-10 * np.max(np.abs(x)), (bc, name)


@pytest.mark.parametrize("nx, ny", [(0, 1), (1.5, 1), (True, 2), (2, -1)])
def test_tile_rejects_bad_counts(nx, ny):
    from grainmech.runtime.assembly import tile

    with pytest.raises(ValueError, match="tile: n[xy] must be an integer >= 1"):
        tile(hexagonal(1, 2), nx, ny)
