"""Assemblies written out by hand (runtime/assembly/core.py, builders.py, lattices.py).

The positions, radii, cells and boundary sets of the paper's assemblies A, B, C and of the hexagonal
lattice are typed in from docs/conventions.md ("Assemblies of Section 4": site ``(i, j)`` at
``((i + (j mod 2)/2) d, j (sqrt 3/2) d)``; B: 2 x 4 sites without (0, 0), C: 2 x 6 sites without (0, 0)
and (0, 3); the inner grains and their branch vectors); the cubic crystals' from the table of
``lattices``' docstring (conventional cells, the edge that makes nearest neighbours touch); packing
fractions are the textbook pi / (2 sqrt 3) and pi / (3 sqrt 2).  Refusals are checked by their whole
words; the size limit at its boundary by lowering ``limits.MAX_GRAINS`` for the test.  Written for the
surviving mutants of ``tools/mutation.py assembly``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grainmech.errors import InputError, RefusedError
from grainmech.runtime.assembly import Assembly, core, hexagonal, hexagonal_sites, limits, paper_assembly, tile
from grainmech.runtime.assembly import lattices

H = math.sqrt(3.0) / 2.0      # the row spacing of the hexagonal lattice, in units of d
#: Positions typed in are sums of a few halves and multiples of sqrt 3 / 2: the code's products of the same
#: doubles round differently by at most a few ulps of the largest coordinate (< 10), 1e-14 absolute.
POS = 1e-14


def close(a, b, tol=POS):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


@pytest.fixture
def max_grains(monkeypatch):
    """Lower the grain limit the builders check (``check_grains`` reads ``limits.MAX_GRAINS`` at call time)."""
    def set_to(n):
        monkeypatch.setattr(limits, "MAX_GRAINS", n)
    return set_to


# ------------------------------------------------------------------ the hexagonal lattice and A, B, C

def test_hexagonal_sites_by_hand():
    i = np.array([0, 1, 2, 0, 0])
    j = np.array([0, 1, 3, 2, -1])
    want = [[0, 0], [1.5, H], [2.5, 3 * H], [0, 2 * H], [0.5, -H]]
    assert close(hexagonal_sites(i, j, 1.0), want)
    assert close(hexagonal_sites(i, j, 2.0), 2 * np.array(want))
    assert hexagonal_sites(np.array([1]), np.array([1]), 1.0).dtype == float
    # sites of any shape: the coordinates are the last axis
    jj, ii = np.meshgrid(np.arange(2), np.arange(3), indexing="ij")
    x = hexagonal_sites(ii, jj, 1.0)
    assert x.shape == (2, 3, 2) and close(x[1, 2], [2.5, H]) and close(x[0, 1], [1, 0])


def test_hexagonal_cell_by_hand():
    a = hexagonal(2, 2, 2.0)
    # sites row by row (j outer, i inner): (0, 0), (1, 0), (0, 1), (1, 1)
    assert close(a.centres, [[0, 0], [2, 0], [1, 2 * H], [3, 2 * H]])
    assert close(a.radii, [1.0] * 4) and close(a.cell, np.diag([4.0, 4 * H]))
    assert a.name == "hexagonal 2x2" and a.boundary is None and a.anchor_branch is None
    b = hexagonal(1, 4)
    assert close(b.centres, [[0, 0], [0.5, H], [0, 2 * H], [0.5, 3 * H]]) and close(b.radii, [0.5] * 4)
    assert close(b.cell, np.diag([1.0, 4 * H]))


def test_the_hexagonal_packing_fraction_is_pi_over_2_sqrt3():
    a = hexagonal(3, 2)
    assert a.packing_fraction == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=1e-14)  # a few roundings
    assert a.area == pytest.approx(3 * 2 * H, rel=1e-15) and a.volume == a.area


@pytest.mark.parametrize("args, words", [
    ((1.0, 2), "hexagonal cell: nx must be an integer, got 1.0"),
    ((True, 2), "hexagonal cell: nx must be an integer, got True"),
    ((1, "2"), "hexagonal cell: ny must be an integer, got '2'"),
    ((0, 2), "hexagonal cell needs nx >= 1 and an even ny >= 2 (rows alternate); got nx=0, ny=2"),
    ((1, 0), "hexagonal cell needs nx >= 1 and an even ny >= 2 (rows alternate); got nx=1, ny=0"),
    ((1, 3), "hexagonal cell needs nx >= 1 and an even ny >= 2 (rows alternate); got nx=1, ny=3"),
    ((1, 2, 0.0), "diameter must be a positive finite number of mm, got 0.0"),
    ((1, 2, -1), "diameter must be a positive finite number of mm, got -1"),
    ((1, 2, math.inf), "diameter must be a positive finite number of mm, got inf"),
    ((1, 2, True), "diameter must be a positive finite number of mm, got True"),
    ((1, 2, "1"), "diameter must be a positive finite number of mm, got '1'"),
])
def test_hexagonal_refusals_in_these_words(args, words):
    with pytest.raises(ValueError) as e:
        hexagonal(*args)
    assert str(e.value) == words


def test_hexagonal_accepts_numpy_integers_and_floats():
    a = hexagonal(np.int64(1), np.int32(2), np.float32(2.0))
    assert a.n_grains == 2 and close(a.radii, [1.0, 1.0])
    assert hexagonal(1, 2, 3).radii[0] == 1.5


def test_the_grain_limit_of_the_builders_at_its_boundary(max_grains):
    max_grains(4)
    assert hexagonal(2, 2).n_grains == 4
    assert paper_assembly("A", (1, 2)).n_grains == 4
    assert tile(hexagonal(1, 2), 2, 1).n_grains == 4
    with pytest.raises(RefusedError) as e:
        hexagonal(3, 2)
    assert str(e.value) == "hexagonal cell 3 x 2: 6 grains is more than the 4 grainmech builds or reads"
    with pytest.raises(RefusedError) as e:
        paper_assembly("B")                 # 2 x 4 sites counted before the vacancy is taken out
    assert str(e.value) == "paper assembly B repeat [1, 1]: 8 grains is more than the 4 grainmech builds or reads"
    with pytest.raises(RefusedError) as e:
        tile(hexagonal(1, 2), 1, 3)
    assert str(e.value) == "tile 1 x 3 of 2 grains: 6 grains is more than the 4 grainmech builds or reads"
    with pytest.raises(RefusedError) as e:
        lattices.bcc(1, 1, 3)
    assert str(e.value) == "bcc crystal 1 x 1 x 3: 6 grains is more than the 4 grainmech builds or reads"
    assert lattices.fcc(1, 1, 1).n_grains == 4
    with pytest.raises(RefusedError, match="sc crystal 1 x 2 x 3: 6 grains is more than the 4"):
        lattices.simple_cubic(1, 2, 3)
    max_grains(3)
    with pytest.raises(RefusedError, match="fcc crystal 1 x 1 x 1: 4 grains is more than the 3"):
        lattices.fcc(1, 1, 1)


def test_the_grain_count_of_a_repeated_paper_assembly_at_the_limit(max_grains):
    max_grains(3)                                          # A repeated twice either way holds 4 grains
    for repeat in ((1, 2), (2, 1)):
        with pytest.raises(RefusedError) as e:
            paper_assembly("A", repeat)
        assert str(e.value) == (f"paper assembly A repeat [{repeat[0]}, {repeat[1]}]: 4 grains is more than the 3 "
                                "grainmech builds or reads")


def test_building_is_not_bounded_by_the_memory_identify_needs(monkeypatch):
    # the builders bound the grain count only; identify's memory estimate is checked where identify runs
    monkeypatch.setattr(limits, "machine_memory", lambda: 1)
    assert hexagonal(1, 2).n_grains == 2 and paper_assembly("C").n_grains == 10
    assert tile(hexagonal(1, 2), 2, 1).n_grains == 4 and lattices.bcc(1, 1, 1).n_grains == 2


def test_assembly_A_by_hand():
    a = paper_assembly("A")
    assert close(a.centres, [[0, 0], [0.5, H]]) and close(a.radii, [0.5, 0.5]) and close(a.cell, np.diag([1, 2 * H]))
    assert a.name == "A" and a.boundary.tolist() == [True, True] and np.isnan(a.anchor_branch).all()
    assert a.anchor_branch.shape == (2, 2)


B_CENTRES = [[1, 0], [0.5, H], [1.5, H], [0, 2 * H], [1, 2 * H], [0.5, 3 * H], [1.5, 3 * H]]


def test_assembly_B_by_hand():
    b = paper_assembly("b")
    assert close(b.centres, B_CENTRES) and close(b.cell, np.diag([2, 4 * H])) and close(b.radii, [0.5] * 7)
    assert b.name == "B"
    assert b.boundary.tolist() == [False] + [True] * 6          # the grain at site (1, 0)
    assert close(b.anchor_branch[0], [0.5, H]) and np.isnan(b.anchor_branch[1:]).all()


def test_assembly_C_by_hand():
    c = paper_assembly("C", diameter=2.0)
    # sites (1, 0); (0, 1), (1, 1); (0, 2), (1, 2); (1, 3); (0, 4), (1, 4); (0, 5), (1, 5)
    sites = [(1, 0), (0, 1), (1, 1), (0, 2), (1, 2), (1, 3), (0, 4), (1, 4), (0, 5), (1, 5)]
    want = [[2 * (i + (j % 2) / 2), 2 * j * H] for i, j in sites]
    assert close(c.centres, want) and close(c.cell, np.diag([4, 12 * H])) and close(c.radii, [1.0] * 10)
    inner = [0, 2, 5]                                             # sites (1, 0), (1, 1), (1, 3)
    assert np.flatnonzero(~c.boundary).tolist() == inner
    assert close(c.anchor_branch[inner], [[1, 2 * H], [2, 0], [1, 2 * H]])
    assert np.isnan(np.delete(c.anchor_branch, inner, axis=0)).all()


def test_a_repeated_paper_assembly_keeps_the_unit_cells_boundary_set():
    b = paper_assembly("B", repeat=(2, 1), diameter=2.0)
    # 4 x 4 sites without (0, 0) and (2, 0); inner grains at (1, 0) and (3, 0), anchors (d/2, sqrt 3 d/2)
    assert b.n_grains == 14 and b.name == "B x2x1" and close(b.cell, np.diag([8, 8 * H]))
    assert close(b.centres[:2], [[2, 0], [6, 0]])
    assert np.flatnonzero(~b.boundary).tolist() == [0, 1]
    assert close(b.anchor_branch[:2], [[1, 2 * H], [1, 2 * H]])
    c = paper_assembly("C", repeat=(1, 2))
    # 2 x 12 sites without (0, 0), (0, 3), (0, 6), (0, 9); inner: (1, 0), (1, 1), (1, 3) and the same 6 rows up
    assert c.n_grains == 20 and c.name == "C x1x2"
    inner = [tuple(np.round([x - (j % 2) / 2, j]).astype(int)) for (x, y) in c.centres[~c.boundary]
             for j in [int(round(y / H))]]
    assert inner == [(1, 0), (1, 1), (1, 3), (1, 6), (1, 7), (1, 9)]


@pytest.mark.parametrize("kw, words", [
    (dict(name="D"), "unknown paper assembly 'D'; expected 'A', 'B' or 'C'"),
    (dict(name="A", repeat=(0, 1)), "repeat must be two positive integers, got (0, 1)"),
    (dict(name="A", repeat=(1, 0)), "repeat must be two positive integers, got (1, 0)"),
    (dict(name="A", repeat=(1.0, 1)), "repeat must be two positive integers, got (1.0, 1)"),
    (dict(name="A", repeat=(1, True)), "repeat must be two positive integers, got (1, True)"),
    (dict(name="A", repeat=(1, 1, 1)), "repeat must be two positive integers, got (1, 1, 1)"),
    (dict(name="A", repeat=3), "repeat must be two positive integers, got 3"),
])
def test_paper_assembly_refusals_in_these_words(kw, words):
    with pytest.raises(ValueError) as e:
        paper_assembly(**kw)
    assert str(e.value) == words


# ------------------------------------------------------------------ tiling

def test_tile_places_copies_by_the_cells_columns_p_fastest():
    base = Assembly(centres=[[0.1, 0.2]], radii=[0.1], cell=[[1.0, 0.5], [0.0, 1.0]], name="one")
    t = tile(base, 2, 3)
    shifts = [(p, q) for q in range(3) for p in range(2)]         # copy p + nx q
    assert close(t.centres, [[0.1 + p + 0.5 * q, 0.2 + q] for p, q in shifts])
    assert close(t.cell, [[2.0, 1.5], [0.0, 3.0]]) and t.name == "one tiled 2x3" and close(t.radii, [0.1] * 6)
    assert tile(base, 1, 1).name == "one" and tile(base, 1, 1, 1).n_grains == 1


def test_tile_of_spheres_and_of_a_boundary_set():
    sc = lattices.simple_cubic(1, 1, 1)
    t = tile(sc, 1, 2, 3)
    assert close(t.centres, [[0, q, r] for r in range(3) for q in range(2)]) and close(t.cell, np.diag([1, 2, 3]))
    assert t.name == "sc 1x1x1 tiled 1x2x3"
    b = tile(paper_assembly("B"), 2, 1)
    assert b.boundary.tolist() == ([False] + [True] * 6) * 2
    assert close(b.anchor_branch[[0, 7]], [[0.5, H], [0.5, H]]) and np.isnan(b.anchor_branch[[1, 8]]).all()
    assert close(b.centres[7], [3, 0])


@pytest.mark.parametrize("args, words", [
    ((0, 1), "tile: nx must be an integer >= 1, got 0"),
    ((1, 1.0), "tile: ny must be an integer >= 1, got 1.0"),
    ((1, 1, True), "tile: nz must be an integer >= 1, got True"),
    ((1, 1, 2), "tile: a 2-D assembly has no third direction, got nz=2"),
])
def test_tile_refusals_in_these_words(args, words):
    with pytest.raises(ValueError) as e:
        tile(hexagonal(1, 2), *args)
    assert str(e.value) == words


# ------------------------------------------------------------------ cubic crystals

def test_cubic_crystals_by_hand():
    s = lattices.simple_cubic(2, 3, 1, diameter=2.0)
    assert close(s.centres, [[2 * i, 2 * j, 0] for j in range(3) for i in range(2)])   # i fastest, then j
    assert close(s.cell, np.diag([4, 6, 2])) and close(s.radii, [1.0] * 6) and s.name == "sc 2x3x1"
    b = lattices.bcc(1, 1, 2, diameter=math.sqrt(3))                    # a = 2 d / sqrt 3 = 2
    assert close(b.centres, [[0, 0, 0], [1, 1, 1], [0, 0, 2], [1, 1, 3]]) and close(b.cell, np.diag([2, 2, 4]))
    assert b.name == "bcc 1x1x2" and close(b.radii, [math.sqrt(3) / 2] * 4)
    f = lattices.fcc(2, 1, 1, diameter=math.sqrt(2))                    # a = sqrt 2 d = 2
    fcc = [[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]]
    assert close(f.centres, fcc + [[x + 2, y, z] for x, y, z in fcc]) and close(f.cell, np.diag([4, 2, 2]))
    d = lattices.diamond(1, 1, 1, diameter=math.sqrt(3))                # a = 4 d / sqrt 3 = 4
    want = [[2 * x, 2 * y, 2 * z] for x, y, z in fcc] + [[2 * x + 1, 2 * y + 1, 2 * z + 1] for x, y, z in fcc]
    assert close(d.centres, want) and close(d.cell, np.diag([4, 4, 4])) and d.name == "diamond 1x1x1"


def test_cells_are_numbered_x_fastest_then_y_then_z():
    s = lattices.cubic_crystal("sc", 1, 2, 2)              # the default diameter: 1 mm
    assert close(s.centres, [[0, 0, 0], [0, 1, 0], [0, 0, 1], [0, 1, 1]]) and close(s.radii, [0.5] * 4)
    s = lattices.simple_cubic(2, 2, 2)
    assert close(s.centres, [[i, j, k] for k in range(2) for j in range(2) for i in range(2)])


def test_the_default_diameter_is_1_mm_and_nearest_neighbours_touch():
    for build, kind, edge, z in ((lattices.simple_cubic, "sc", 1.0, 6), (lattices.bcc, "bcc", 2 / math.sqrt(3), 8),
                                 (lattices.fcc, "fcc", math.sqrt(2), 12), (lattices.diamond, "diamond",
                                                                           4 / math.sqrt(3), 4)):
        a = build(2, 2, 2)
        assert a.name == f"{kind} 2x2x2" and close(a.radii, [0.5] * a.n_grains)
        assert close(a.cell, np.diag([2 * edge] * 3))
        assert lattices.COORDINATION[kind] == z
        # the distances from sphere 0 to every sphere and periodic image: the nearest is d = 1, reached z times
        offs = core.image_offsets(3) * (2 * edge)
        r = np.linalg.norm((a.centres[None, :, :] + offs[:, None, :] - a.centres[0]).reshape(-1, 3), axis=1)
        r = np.sort(r[r > 1e-9])
        assert r[0] == pytest.approx(1.0, abs=POS) and int(np.sum(r < 1 + 1e-9)) == z


def test_the_fcc_packing_fraction_is_pi_over_3_sqrt2():
    assert lattices.fcc(1, 1, 1).packing_fraction == pytest.approx(math.pi / (3 * math.sqrt(2)), rel=1e-14)
    assert lattices.simple_cubic(1, 1, 1).packing_fraction == pytest.approx(math.pi / 6, rel=1e-14)


@pytest.mark.parametrize("args, words", [
    (("hcp", 1, 1, 1), "unknown cubic lattice 'hcp'; expected one of sc, bcc, fcc, diamond"),
    (("sc", 0, 1, 1), "sc crystal: nx must be a positive integer (conventional cells), got 0"),
    (("bcc", 1, 1.0, 1), "bcc crystal: ny must be a positive integer (conventional cells), got 1.0"),
    (("fcc", 1, 1, True), "fcc crystal: nz must be a positive integer (conventional cells), got True"),
    (("sc", 1, 1, 1, 0), "sc crystal: diameter must be a positive finite number of mm, got 0"),
    (("sc", 1, 1, 1, math.nan), "sc crystal: diameter must be a positive finite number of mm, got nan"),
    (("sc", 1, 1, 1, False), "sc crystal: diameter must be a positive finite number of mm, got False"),
    (("sc", 1, 1, 1, "1"), "sc crystal: diameter must be a positive finite number of mm, got '1'"),
])
def test_cubic_crystal_refusals_in_these_words(args, words):
    with pytest.raises(ValueError) as e:
        lattices.cubic_crystal(*args)
    assert str(e.value) == words


def test_numpy_counts_and_diameters_are_accepted():
    a = lattices.cubic_crystal("sc", np.int64(1), np.int32(1), np.int16(2), np.float32(2.0))
    assert a.n_grains == 2 and close(a.cell, np.diag([2, 2, 4]))


def test_vacancies_are_the_seeded_choice_and_keep_the_order():
    sc = lattices.simple_cubic(2, 2, 2)
    # round(0.25 * 8) = 2 sites, drawn as the docstring says: numpy.random.default_rng(7).choice(8, 2, replace=False)
    drop = set(np.random.default_rng(7).choice(8, size=2, replace=False).tolist())
    v = lattices.with_vacancies(sc, 0.25, 7)
    keep = [k for k in range(8) if k not in drop]
    assert v.n_grains == 6 and close(v.centres, sc.centres[keep]) and close(v.cell, sc.cell)
    assert v.name == "sc 2x2x2 vacancies 0.25 seed 7"
    assert lattices.with_vacancies(sc, 0.0, 1).n_grains == 8
    assert lattices.with_vacancies(sc, 0.3125, np.int64(1)).n_grains == 6     # round(2.5) = 2
    assert lattices.with_vacancies(sc, 0.9, 3).n_grains == 1                  # round(7.2) = 7 removed


@pytest.mark.parametrize("fraction, seed, words", [
    (1.0, 1, "vacancy fraction must be a number in [0, 1), got 1.0"),
    (-0.1, 1, "vacancy fraction must be a number in [0, 1), got -0.1"),
    (True, 1, "vacancy fraction must be a number in [0, 1), got True"),
    ("0.1", 1, "vacancy fraction must be a number in [0, 1), got '0.1'"),
    (0.1, 1.0, "seed must be an integer, got 1.0"),
    (0.1, True, "seed must be an integer, got True"),
])
def test_vacancy_refusals_in_these_words(fraction, seed, words):
    with pytest.raises(ValueError) as e:
        lattices.with_vacancies(lattices.simple_cubic(1, 1, 2), fraction, seed)
    assert str(e.value) == words


# ------------------------------------------------------------------ the record and its checks

def test_image_offsets_are_row_major_with_zero_in_the_middle():
    o2 = core.image_offsets(2)
    assert o2.tolist() == [[a, b] for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)]
    o3 = core.image_offsets(3)
    assert o3.shape == (27, 3) and o3[13].tolist() == [0, 0, 0] and o3[1].tolist() == [-1, -1, 0]


def test_cell_widths_of_an_oblique_cell():
    # columns a1 = (2, 0), a2 = (1, 1): area 2; width across the faces along a2 is 2 / |a2| = sqrt 2, along a1 1
    assert close(core.cell_widths([[2, 1], [0, 1]]), [math.sqrt(2), 1.0])
    assert close(core.cell_widths(np.diag([1.0, 2.0, 3.0])), [1, 2, 3])


def test_a_grain_as_wide_as_the_cell_is_accepted_and_a_wider_one_refused():
    cell = np.diag([1.0, 2.0])
    Assembly(centres=[[0.5, 0.5]], radii=[0.5], cell=cell)                  # diameter = the smallest width
    Assembly(centres=[[0.5, 0.5]], radii=[0.5 * (1 + 0.5e-9)], cell=cell)   # within the round-off allowance
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.5, 0.5], [0.5, 1.5]], radii=[0.2, 0.5 * (1 + 2e-9)], cell=cell)
    assert str(e.value) == ("assembly: grain 1 has diameter 1 mm, more than the periodic cell's smallest width 1 mm: it "
                            "would overlap periodic images beyond the nearest cells, which the contact search does not "
                            "see; enlarge the cell (tile it) or shrink the grains")
    core.check_images([], cell, "x")                                       # no grain: nothing to check
    with pytest.raises(ValueError, match=r"^here: grain 0 has diameter 2.2 mm, more than the periodic cell's "
                                         r"smallest width 2 mm"):
        core.check_images([1.1], np.diag([3.0, 2.0]), "here")


def _ok(**kw):
    base = dict(centres=[[0.25, 0.5], [0.75, 1.5]], radii=[0.2, 0.2], cell=np.diag([1.0, 2.0]))
    base.update(kw)
    return Assembly(**base)


@pytest.mark.parametrize("kw, words", [
    (dict(name=3), "name must be a str, got int"),
    (dict(cell=[[1, 0], [0, 1j]]), "cell must be a real numeric array [d, d] (d = 2 or 3), got complex values "
                                   "(dtype complex128)"),
    (dict(cell=[[True, False], [False, True]]), "cell must be a real numeric array [d, d] (d = 2 or 3), got boolean "
                                                "values (dtype bool)"),
    (dict(cell=[["1", "0"], ["0", "1"]]), "cell must be a real numeric array [d, d] (d = 2 or 3), got text values "
                                          "(dtype <U1)"),
    (dict(cell=[1.0, 2.0]), "cell must have shape [d, d] (d = 2 or 3), got [2]"),
    (dict(cell=np.eye(4)), "cell must have shape [2, 2] (disks) or [3, 3] (spheres), got [4, 4]"),
    (dict(cell=[[1.0, 0.0], [0.0, np.inf]]), "cell must be finite, got [[1.0, 0.0], [0.0, inf]]"),
    (dict(cell=[[1.0, 2.0], [0.5, 1.0]]), "cell is singular (its columns are the lattice vectors): "
                                          "[[1.0, 2.0], [0.5, 1.0]]"),
    (dict(cell=np.zeros((2, 2))), "cell is singular (its columns are the lattice vectors): [[0.0, 0.0], [0.0, 0.0]]"),
    (dict(radii=[], centres=np.zeros((0, 2))), "an assembly needs at least one grain"),
    (dict(radii=[0.2]), "centres has 2 rows but radii has 1 entries"),
    (dict(centres=[[0.25, 0.5, 0], [0.75, 1.5, 0]]),
     "centres must have shape [n, 2] (n = 2 radii, a [2, 2] cell), got [2, 3]"),
    (dict(radii=[0.2, np.nan]), "radius of grain 1 is not finite (nan)"),
    (dict(radii=[0.2, 0.0]), "radius of grain 1 must be positive, got 0.0"),
    (dict(radii=[-1.0, 0.2]), "radius of grain 0 must be positive, got -1.0"),
    (dict(centres=[[0.25, 0.5], [np.nan, 1.5]]), "centre of grain 1 is not finite ([nan, 1.5])"),
    (dict(centres=[[0.25, 2.5], [1.25, 1.5]]), "centre of grain 0 [0.25, 2.5] is outside the cell (fractional "
                                                "coordinates [0.25, 1.25], expected in [0, 1)); 2 grain(s) outside"),
    (dict(boundary=[1, 0]), "boundary must be a bool array [n], got dtype int64"),
    (dict(boundary=[[True, False]]), "boundary must have shape [2], got [1, 2]"),
    (dict(anchor_branch=[[0.0, 1.0]]), "anchor_branch must have shape [2, 2], got [1, 2]"),
    (dict(anchor_branch=[0.0, 1.0]), "anchor_branch must have shape [2, 2], got [2]"),
    (dict(anchor_branch=[[np.nan, np.nan], [1.0, -np.inf]]),
     "anchor_branch of grain 1 is infinite (use NaN rows for 'none')"),
])
def test_assembly_refusals_in_these_words(kw, words):
    with pytest.raises(ValueError) as e:
        _ok(**kw)
    assert str(e.value) == words


def test_a_cell_just_above_the_singularity_bound_is_accepted():
    # |det| = 1e-12 * 1.00...: the columns' norms multiply to ~1, the bound is |det| <= 1e-12 of that
    eps = 1e-11
    Assembly(centres=[[0.0, 0.0]], radii=[1e-12], cell=[[1.0, 1.0], [0.0, eps]])
    with pytest.raises(ValueError, match="singular"):
        Assembly(centres=[[0.0, 0.0]], radii=[1e-13], cell=[[1.0, 1.0], [0.0, 1e-13]])


def test_fractional_coordinates_at_the_tolerance():
    cell = np.diag([1.0, 2.0])
    tol = core.FRACTION_TOL
    Assembly(centres=[[-0.5 * tol, 0.5], [1.0 + 0.5 * tol, 1.5]], radii=[0.1, 0.1], cell=cell)
    for x in (-2 * tol, 1.0 + 2 * tol, 1.0 + tol):
        with pytest.raises(ValueError, match="outside the cell"):
            Assembly(centres=[[0.5, 0.5], [x, 1.5]], radii=[0.1, 0.1], cell=cell)


def test_empty_object_arrays_and_integer_arrays_are_read_as_numbers():
    a = Assembly(centres=[[0, 0], [1, 1]], radii=[np.int64(1), 1], cell=[[4, 0], [0, 4]])
    assert a.centres.dtype == float and a.radii.dtype == float and a.cell.dtype == float
    with pytest.raises(ValueError) as e:
        Assembly(centres=np.array([], dtype=object), radii=[0.1], cell=np.eye(2))
    assert str(e.value) == "centres must have shape [n, 2] (n = 1 radii, a [2, 2] cell), got [0]"
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.1, 0.1]], radii=[object()], cell=np.eye(2))
    assert str(e.value).startswith("radii must be a real numeric array [n], got non-numeric values (dtype object)")


def test_the_record_is_read_only_and_holds_copies():
    c = np.array([[0.25, 0.5], [0.75, 1.5]])
    b = np.array([True, False])
    an = np.array([[np.nan, np.nan], [0.5, 0.0]])
    a = _ok(centres=c, boundary=b, anchor_branch=an)
    c[0, 0] = 0.3
    b[0] = False
    an[1, 0] = 9.0
    assert a.centres[0, 0] == 0.25 and a.boundary.tolist() == [True, False] and a.anchor_branch[1, 0] == 0.5
    for arr in (a.centres, a.radii, a.cell, a.boundary, a.anchor_branch):
        assert not arr.flags.writeable
    assert a.n_grains == 2 and a.dim == 2 and isinstance(a.n_grains, int)


def test_duplicates_in_these_words():
    cell = np.diag([1.0, 2.0])
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.3, 0.3], [0.6, 1.0], [0.3, 0.3], [0.6, 1.0]], radii=[0.1] * 4, cell=cell)
    assert str(e.value) == "grains 0 and 2 are duplicates: both centred at [0.3, 0.3] (2 coincident centre(s) in all)"
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.6, 1.0], [1.0 - 1e-12, 0.3], [0.0, 0.3]], radii=[0.1] * 3, cell=cell)
    assert str(e.value) == ("grains 1 and 2 are duplicates: centres [0.999999999999, 0.3] and [0.0, 0.3] closer than "
                            "1e-10 mm (periodic distance)")
    # apart by just more than DUPLICATE_TOL * the smallest radius: two grains
    Assembly(centres=[[0.6, 1.0], [1.0 - 2e-10, 0.3], [0.0, 0.3]], radii=[0.1] * 3, cell=cell)
    # in 3-D, across a corner of the cell
    with pytest.raises(ValueError, match="grains 0 and 1 are duplicates"):
        Assembly(centres=[[0.0, 0.0, 0.0], [1 - 1e-12, 1 - 1e-12, 1 - 1e-12]], radii=[0.1] * 2, cell=np.eye(3))


def test_area_volume_and_packing_fraction_by_hand():
    a = _ok(cell=[[2.0, 1.0], [0.0, 3.0]], centres=[[0.5, 0.5], [2.0, 2.5]], radii=[0.5, 0.25])
    assert a.area == pytest.approx(6.0, rel=1e-15) and a.volume == pytest.approx(6.0, rel=1e-15)
    assert a.packing_fraction == pytest.approx(math.pi * (0.25 + 0.0625) / 6.0, rel=1e-15)
    s = Assembly(centres=[[0.5, 0.5, 0.5]], radii=[0.5], cell=np.diag([1.0, 2.0, 3.0]))
    assert s.volume == pytest.approx(6.0, rel=1e-15) and s.dim == 3
    assert s.packing_fraction == pytest.approx(4 / 3 * math.pi * 0.125 / 6.0, rel=1e-15)
    with pytest.raises(ValueError) as e:
        s.area
    assert str(e.value) == "a 3-D assembly has a volume, not an area: use Assembly.volume"
    flipped = _ok(cell=[[0.0, 2.0], [1.0, 0.0]], centres=[[0.5, 0.5], [1.5, 0.5]], radii=[0.2, 0.2])
    assert flipped.area == pytest.approx(2.0, rel=1e-15)                      # |det|, not det = -2


@pytest.mark.parametrize("kw, words", [
    (dict(radii=np.array([b"a", b"b"])), "radii must be a real numeric array [n], got bytes values (dtype |S1)"),
    (dict(radii=np.array(["2020-01-01"] * 2, dtype="datetime64[D]")),
     "radii must be a real numeric array [n], got datetime64[D] values (dtype datetime64[D])"),
])
def test_other_kinds_of_values_are_named(kw, words):
    with pytest.raises(ValueError) as e:
        _ok(**kw)
    assert str(e.value) == words


def test_a_ragged_cell_is_refused_naming_it():
    with pytest.raises(ValueError) as e:
        _ok(cell=[[1.0, 0.0], [0.0]])
    assert str(e.value).startswith("cell must be a numeric array [d, d] (d = 2 or 3): ")


@pytest.mark.parametrize("kw, start", [
    (dict(radii=[0.2, 1e-200]), "radius (mm) (grain 1) = 1e-200 is out of range: it must be of magnitude at most 1e+30"),
    (dict(centres=[[0.25, 0.5], [0.75, 1e-200]]), None),                     # a tiny coordinate is no error
    (dict(cell=np.diag([1.0, 2e200]), centres=[[0.25, 0.5], [0.75, 1.5]]),
     "cell (mm) (entry [1, 1]) = 2e+200 is out of range"),
    (dict(cell=np.diag([1e200, 2e200]), centres=[[1e199, 0.5], [2e199, 1.5]], radii=[0.2, 0.2]),
     "cell (mm) (entry [0, 0]) = 1e+200 is out of range"),
])
def test_magnitudes_out_of_range_are_named(kw, start):
    if start is None:
        assert _ok(**kw).centres[1, 1] == 1e-200
        return
    with pytest.raises(InputError) as e:
        _ok(**kw)
    assert str(e.value).startswith(start)


def test_the_duplicate_distance_is_that_of_the_smallest_grain():
    # DUPLICATE_TOL * min R = 1e-10 mm (R = 0.1 beside 0.5): centres 2e-10 apart are two grains
    cell = np.diag([1.0, 2.0])
    Assembly(centres=[[0.6, 1.0], [1.0 - 2e-10, 0.3], [0.0, 0.3]], radii=[0.5, 0.1, 0.1], cell=cell)
    with pytest.raises(ValueError, match="closer than 1e-10 mm"):
        Assembly(centres=[[0.6, 1.0], [1.0 - 0.5e-10, 0.3], [0.0, 0.3]], radii=[0.5, 0.1, 0.1], cell=cell)


def test_a_cell_smaller_than_the_duplicate_distance_is_named():
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.0, 0.0]], radii=[1.0], cell=np.diag([1e-12, 1e-12]))
    assert str(e.value) == "grain 0 coincides with its own periodic image: the cell is too small"


@pytest.mark.parametrize("centres", [[[0.5, 2.0], [0.5, 0.0]], [[0.5, 0.0], [0.5, 2.0]], [[1.0, 0.3], [0.0, 0.3]]])
def test_a_centre_on_the_far_edge_is_the_image_of_one_on_the_near_edge(centres):
    # y = 2 is y = 0 one cell up (fractional 1 is accepted within FRACTION_TOL): distance 0 to another grain's
    # image, a tie with the grain itself in the nearest-image search, whichever of the two it lists first
    with pytest.raises(ValueError) as e:
        Assembly(centres=centres, radii=[0.1, 0.1], cell=np.diag([1.0, 2.0]))
    assert str(e.value) == (f"grains 0 and 1 are duplicates: centres {centres[0]} and {centres[1]} closer than 1e-10 mm "
                            "(periodic distance)")


def test_identical_centres_are_found_whatever_their_order():
    # the pair at (0.2, 0.8) comes first by x, the pair at (0.6, 0.3) first by y: sorted by x, then y
    cell = np.diag([1.0, 2.0])
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.6, 0.3], [0.2, 0.8], [0.6, 0.3], [0.2, 0.8]], radii=[0.1] * 4, cell=cell)
    assert str(e.value) == "grains 1 and 3 are duplicates: both centred at [0.2, 0.8] (2 coincident centre(s) in all)"
    # one y shared by a third grain between the two identical ones
    with pytest.raises(ValueError) as e:
        Assembly(centres=[[0.3, 0.5], [0.6, 0.5], [0.3, 0.5]], radii=[0.1] * 3, cell=cell)
    assert str(e.value) == "grains 0 and 2 are duplicates: both centred at [0.3, 0.5] (1 coincident centre(s) in all)"


def test_the_singularity_bound_is_relative_to_the_product_of_the_column_lengths():
    # columns (1, 0) and (1, 1.2e-12): |det| = 1.2e-12, the column lengths multiply to 1 + 1e-24 (the Frobenius norm
    # of the cell would be sqrt 2 and refuse it); a grain small enough for the cell's widths
    Assembly(centres=[[0.0, 0.0]], radii=[1e-13], cell=[[1.0, 1.0], [0.0, 1.2e-12]])
    with pytest.raises(ValueError, match="singular"):
        Assembly(centres=[[0.0, 0.0]], radii=[1e-13], cell=[[1.0, 1.0], [0.0, 0.8e-12]])


def test_the_shapes_and_ranges_of_centres_and_anchors_in_these_words():
    with pytest.raises(ValueError) as e:
        _ok(centres=[[0.25, 0.5], [0.75, 1.5], [0.5, 1.0]])
    assert str(e.value) == "centres has 3 rows but radii has 2 entries"
    with pytest.raises(ValueError) as e:
        _ok(anchor_branch=[[0.0, 1.0, 2.0], [0.0, 1.0, 2.0]])
    assert str(e.value) == "anchor_branch must have shape [2, 2], got [2, 3]"
    with pytest.raises(InputError) as e:
        Assembly(centres=[[0.5, 0.5], [2e30, 0.5]], radii=[0.2, 0.2], cell=np.diag([1e30, 1e30]))
    assert str(e.value).startswith("centres (mm) (grain, coordinate [1, 0]) = 2e+30 is out of range: it must be of "
                                   "magnitude at most 1e+30")
    s = Assembly(centres=[[0.5, 0.5, 0.5]], radii=[0.5], cell=np.eye(3), anchor_branch=[[np.nan, np.nan, np.nan]],
                 boundary=[True])
    assert s.anchor_branch.shape == (1, 3) and s.boundary.tolist() == [True]
