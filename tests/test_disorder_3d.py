"""The 3-D disorder study as a scene (issue #26): jammed sphere packings as a scene assembly, [dispersion] and
[ensemble.spectral] on spheres, the labels of the acoustic branches, the laws in D = 3, the shipped scenes.

Independent references: the labels against synthetic branches whose polarisations are written here; on an FCC
crystal with central springs the Christoffel matrix and the k^4 matrix of the 12-neighbour sums
``(1/2v) sum K_n (e.l)^2 n n`` and ``-(1/24v) sum K_n (e.l)^4 n n`` (one sphere per primitive cell of volume
``v = a^3/4``: no relaxation, so these are exact) evaluated on the polarisations of ``[110]`` by symmetry
(``[110]``, ``[1-10]``, ``[001]``), whose transverse speeds are the hand values ``(C11 - C12)/2 = k/(2a)`` and
``C44 = k/a``; a packing's member against :func:`long_wave` called directly with the rule applied here; the mode
spacing by hand; the nearest reciprocal-lattice vector against a brute-force search.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from grainmech.errors import InputError
from grainmech.runtime.mechanics.longwave_labels import label_branches
from grainmech.runtime.scenes import scene as sc

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "runtime" / "scenes" / "examples"
KN, KS = 17.5, 8.75


def write(tmp_path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


SPHERES = ('name = "s"\n[assembly]\nbuilder = "spheres"\nn_grains = 64\nseed = 3\noverlap = 1e-2\n'
           '[contacts]\nk_n = 17.5\nk_s = 8.75\n[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "periodic"\n'
           '[average]\nvrh = false\n')


# ----------------------------------------------------------------------------- the labelling rule

def test_longitudinal_branch_is_chosen_by_polarisation_and_the_pair_is_averaged():
    # branch 1 (index 1) is longitudinal although branch 2 is faster: sorting by c would call it T2
    out = label_branches([[10.0, 25.0, 30.0]], [[-1.0, -5.0, -3.0]], [[0.02, 0.97, 0.01]])
    assert out["c"].tolist() == [[20.0, 25.0]] and out["d"].tolist() == [[-2.0, -5.0]]
    assert out["longitudinal_branch"].tolist() == [1] and out["transverse_split_c"].tolist() == [20.0]
    # equal shares: the first (the slower) is the longitudinal one, as documented
    tie = label_branches([[1.0, 2.0, 4.0]], [[0.0, 0.0, 0.0]], [[0.5, 0.5, 0.0]])
    assert tie["longitudinal_branch"].tolist() == [0] and tie["c"].tolist() == [[3.0, 1.0]]
    with pytest.raises(ValueError, match="one shape"):
        label_branches([[1.0, 2.0]], [[1.0, 2.0]], [[0.5, 0.5]])
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        label_branches([[1.0, 2.0, 3.0]], [[1.0, 2.0, 3.0]], [[0.0, 1.5, 0.0]])


def fcc_neighbours(d: float = 1.0) -> np.ndarray:
    """The 12 nearest-neighbour branch vectors of FCC of contact distance d: (+-1, +-1, 0) d/sqrt 2 and permutations."""
    out = [np.array(s, float) * d / math.sqrt(2.0) for s in itertools.product((-1, 0, 1), repeat=3)
           if np.count_nonzero(s) == 2]
    return np.array(out)


@pytest.mark.parametrize("direction", [(1.0, 1.0, 0.0), (1.0, 0.0, 0.0)])
def test_fcc_crystal_transverse_pair_split_by_hand_known_amounts(tmp_path, direction):
    """Along [110] the FCC transverse pair is split, k/(2a) and k/a; along [100] it is degenerate (C44 twice):
    the scene reports their mean and the split, and L on the polarisation along the direction."""
    p = write(tmp_path, 'name = "f"\n[assembly]\nbuilder = "crystal"\nkind = "fcc"\nnx = 2\nny = 2\nnz = 2\n'
                        '[contacts]\nk_n = 17.5\nk_s = 0.0\n[tensors]\nwanted = ["C_M"]\n[experiment]\n'
                        f'bc = "periodic"\n[average]\nvrh = false\n[dispersion]\ndirections = [{list(direction)}]\n'
                        'n_k = 2\nbranches = 3\n')
    lw = sc.run_scene(sc.load_scene(p))["dispersion"]["long_wave"]
    a = math.sqrt(2.0)                               # cubic edge for touching unit spheres
    v = a**3 / 4                                     # volume per sphere
    e = np.array(direction) / np.linalg.norm(direction)
    L = fcc_neighbours()
    nn = [np.outer(l, l) / (l @ l) for l in L]
    Gam = sum(KN * (e @ l) ** 2 * m for l, m in zip(L, nn)) / (2 * v)
    M4 = -sum(KN * (e @ l) ** 4 * m for l, m in zip(L, nn)) / (24 * v)
    if direction[1]:
        pols = [np.array([1.0, -1.0, 0.0]) / a, np.array([0.0, 0.0, 1.0])]
        c_hand = [KN / (2 * a), KN / a]              # (C11 - C12)/2 and C44 with C11 = 2k/a, C12 = C44 = k/a
        c_L_hand = 2.5 * KN / a                      # (C11 + C12 + 2 C44)/2
    else:
        pols = [np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])]
        c_hand = [KN / a, KN / a]                    # C44 twice
        c_L_hand = 2 * KN / a                        # C11
    # the 12-neighbour sums reproduce the hand speeds (the polarisations are their eigenvectors by symmetry)
    assert [q @ Gam @ q for q in pols] == pytest.approx(c_hand, rel=1e-14)
    assert e @ Gam @ e == pytest.approx(c_L_hand, rel=1e-14)
    d_hand = [q @ M4 @ q for q in pols]
    # the expansion solves one factorisation of K_ff of 32 spheres (condition ~1e2) and sums a few hundred
    # contacts: 1e-12 relative leaves 1e3 times the round-off of those sums
    assert lw["c"][0] == pytest.approx([np.mean(c_hand), c_L_hand], rel=1e-12)
    assert lw["d"][0] == pytest.approx([np.mean(d_hand), e @ M4 @ e], rel=1e-12)
    assert lw["transverse_split_c"][0] == pytest.approx(abs(c_hand[1] - c_hand[0]), abs=1e-12 * KN)
    assert lw["longitudinal_share"][0] == pytest.approx(1.0, abs=1e-12) and lw["branches"] == ["T", "L"]
    # the three branches by ascending c are kept beside the labels: sorting would give T1 = k/(2a), not the mean
    assert lw["sorted"]["c"][0] == pytest.approx(sorted(c_hand + [c_L_hand]), rel=1e-12)


# ----------------------------------------------------------------------------- a packing's member

def test_packing_member_quantities_equal_long_wave_called_directly(tmp_path):
    from grainmech.runtime.ensembles.stats import quantities
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.packing import spheres

    dirs = [[1.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    p = write(tmp_path, SPHERES + f"[dispersion]\ndirections = {dirs}\nn_k = 2\nbranches = 3\n")
    res = sc.run_scene(sc.load_scene(p))
    lw_doc = res["dispersion"]["long_wave"]
    lw = long_wave(spheres(64, 3, overlap=1e-2), k_n=KN, k_s=KS)
    n = np.array(dirs) / np.linalg.norm(dirs, axis=1)[:, None]
    c, d = lw.coefficients(n)
    q = quantities(res)
    for i, (u, name) in enumerate(zip(n, ("[1,0,0]", "[1,1,1]"))):
        _, A = np.linalg.eigh(lw.christoffel(u[None, :])[0])    # polarisations of the Christoffel matrix
        share = (u @ A) ** 2
        iL = int(np.argmax(share))
        pair = [j for j in range(3) if j != iL]
        assert iL == 2 and share[iL] > 0.9                   # a packing's L is the fastest and nearly pure
        want_c = [c[i, pair].mean(), c[i, iL]]
        want_d = [d[i, pair].mean(), d[i, iL]]
        # the same functions on the same packing: equal to round-off of the mean of two numbers
        assert lw_doc["c"][i] == pytest.approx(want_c, rel=4 * np.finfo(float).eps)
        assert lw_doc["d"][i] == pytest.approx(want_d, rel=4 * np.finfo(float).eps)
        assert lw_doc["transverse_split_c"][i] == pytest.approx(abs(c[i, pair[1]] - c[i, pair[0]]), rel=1e-12)
        assert q[f"long_wave:d_{name}_1"] == lw_doc["d"][i][0] and q[f"long_wave:c_{name}_2"] == lw_doc["c"][i][1]
    assert res["dispersion"]["directions"][1]["direction"] == [1.0, 1.0, 1.0]
    md = (tmp_path / "out" / "s" / "results.md").read_text()
    assert "| [1, 1, 1] |" in md and "T: the mean of the other two" in md


def test_mode_spacing_and_lattice_vectors_in_3d():
    from grainmech.runtime.ensembles.member import mode_spacings
    from grainmech.runtime.mechanics.spectral import check_wavevector, lattice_wavevectors_3d

    # g(omega) = V omega^2 sum c^-3 / (2 pi^2): V = 8, k = 1, c = 2, 1, 1 -> sum = 2.125
    got = mode_spacings(2.0 * np.eye(3), 1.0, [2.0, 1.0, 1.0])
    assert got == pytest.approx([2 * math.pi**2 / (8 * 4 * 2.125), 2 * math.pi**2 / (8 * 2.125)] + [
        2 * math.pi**2 / (8 * 2.125)], rel=1e-15)
    # 2-D unchanged: 2 pi / (A omega sum c^-2)
    assert mode_spacings(np.eye(2), 1.0, [1.0, 1.0]) == pytest.approx([math.pi, math.pi], rel=1e-15)
    cell = np.array([[0.3, 0.01, 0.0], [0.0, 0.31, 0.02], [0.0, 0.0, 0.29]])
    b = 2 * np.pi * np.linalg.inv(cell).T
    brute = np.array([b @ np.array(ijk, float) for ijk in itertools.product(range(-8, 9), repeat=3)])
    for v, mag in (((1.0, 0.0, 0.0), 40.0), ((1.0, 2.0, -0.5), 75.0), ((0.0, 0.0, 1.0), 21.0)):
        k = lattice_wavevectors_3d(cell, v, [mag])[0]
        target = mag * np.array(v) / np.linalg.norm(v)
        best = brute[np.argmin(np.sum((brute - target) ** 2, axis=1))]
        assert np.allclose(k, best, rtol=0, atol=1e-12 * mag) and check_wavevector(cell, k) is not None
    with pytest.raises(ValueError, match="nearer to k = 0"):
        lattice_wavevectors_3d(cell, (1.0, 0.0, 0.0), [1.0])
    with pytest.raises(ValueError, match="nonzero direction"):
        lattice_wavevectors_3d(cell, (0.0, 0.0, 0.0), [40.0])


# ----------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("extra, match", [
    ("", None),
    ("[dispersion]\ndirections = [0.0]\n", r"\[dispersion\] directions: 0.0 is an angle, the direction of disks"),
    ("[dispersion]\ndirections = [[1.0, 0.0]]\n", r"\[dispersion\] directions: expected a vector of three numbers"),
    ("[dispersion]\ndirections = [[0.0, 0.0, 0.0]]\n", r"\[dispersion\] directions: .*zero vector"),
    ("[dispersion]\nmethod = \"subspace\"\n", r"\[dispersion\] method: 'subspace'.*disks"),
    ("[dispersion]\nmodels = [\"relaxed_micromorphic\"]\n", r"\[dispersion\] models: model 'relaxed_micromorphic' is "
                                                            r"2-D only \(its micro-distortion has the plane's four "
                                                            r"components\)"),
    ("[dispersion]\nmodels = [\"cauchy\", \"foo\"]\n", r"\[dispersion\] models: unknown model 'foo'"),
])
def test_sphere_dispersion_refusals_name_the_key(tmp_path, extra, match):
    p = write(tmp_path, SPHERES + extra)
    if match is None:
        assert sc.load_scene(p).assembly.dim == 3
        return
    with pytest.raises(InputError, match=match):
        sc.load_scene(p)


@pytest.mark.parametrize("change, match", [
    (("n_grains = 64", "n_grains = 10"), r"\[assembly\] n_grains: n_grains must be an integer >= 64"),
    (("overlap = 1e-2", "overlap = 0.5"), r"\[assembly\] overlap: overlap must be in \(0, 0.1\)"),
    (("seed = 3\n", ""), r"\[assembly\] seed: missing"),
    (("overlap = 1e-2", "overlap = 1e-2\nprotocol = \"slow\""), r"\[assembly\] protocol: protocol must be one of"),
    (("overlap = 1e-2", "overlap = 1e-2\nnx = 2"), r"\[assembly\] nx: does not apply to builder 'spheres'"),
    (("k_s = 8.75", "k_s = 8.75\nk_ns = 1.0"), r"\[contacts\] k_ns"),
])
def test_sphere_packing_assembly_refusals_name_the_key(tmp_path, change, match):
    with pytest.raises(InputError, match=match):
        sc.load_scene(write(tmp_path, SPHERES.replace(*change)))


def test_disk_scene_refuses_a_vector_direction(tmp_path):
    p = write(tmp_path, 'name = "d"\n[assembly]\nbuilder = "hexagonal"\nnx = 4\nny = 4\n[contacts]\nk_n = 17.5\n'
                        'k_s = 8.75\n[dispersion]\ndirections = [[1.0, 0.0, 0.0]]\n')
    with pytest.raises(InputError, match=r"\[dispersion\] directions: .* is a vector, the direction of spheres"):
        sc.load_scene(p)


ENS = ('\n[dispersion]\ndirections = [[1.0, 0.0, 0.0]]\nn_k = 2\nbranches = 3\n[ensemble]\nseeds = 2\n'
       '[ensemble.sweep]\n"assembly.n_grains" = [10, 64]\n')


@pytest.mark.parametrize("spectral, match", [
    ("direction = 0.0", r"\[ensemble\] spectral 'direction': 0.0 is an angle, the direction of disks"),
    ("direction = [1.0, 0.0]", r"\[ensemble\] spectral 'direction': expected a nonzero vector of three"),
    ("polarisations = [\"transverse\"]", r"\[ensemble\] spectral 'polarisations': expected distinct names among "
                                        r"longitudinal, transverse1, transverse2 \(spheres\)"),
])
def test_sphere_ensemble_spectral_refusals_name_the_key(tmp_path, spectral, match):
    from grainmech.runtime.ensembles.ensemble import load_ensemble

    p = write(tmp_path, SPHERES + ENS + f"[ensemble.spectral]\nk = [40.0]\n{spectral}\n", "e.toml")
    with pytest.raises(InputError, match=match):
        load_ensemble(p, store=tmp_path / "store")


def test_sphere_ensemble_seeds_packings_and_a_bad_member(tmp_path):
    from grainmech.runtime.ensembles.ensemble import load_ensemble, spectral_config

    ens = load_ensemble(write(tmp_path, SPHERES + ENS + "[ensemble.spectral]\nk = [40.0]\n", "e.toml"),
                        store=tmp_path / "store")
    assert [(m.overrides["assembly.n_grains"], m.seed) for m in ens.members] == [(10, 3), (10, 4), (64, 3), (64, 4)]
    bad, good = ens.members[:2], ens.members[2:]
    assert all("bad input" in m.error and "[assembly] n_grains" in m.error for m in bad)
    assert [m.packing_inputs["seed"] for m in good] == [3, 4] and good[0].packing_key != good[1].packing_key
    assert good[0].inputs["spectral"] == {"k": [40.0], "direction": [1.0, 0.0, 0.0], "steps": 1000,
                                          "polarisations": ["longitudinal", "transverse1", "transverse2"]}
    # disks keep their angle
    assert spectral_config(Path("e.toml"), {"k": [4.0]}, 2)["direction"] == 0.0
    with pytest.raises(InputError, match="is a vector, the direction of spheres"):
        spectral_config(Path("e.toml"), {"k": [4.0], "direction": [1.0, 0.0, 0.0]}, 2)


# ----------------------------------------------------------------------------- the shipped scenes

def test_shipped_3d_study_holds_the_records_members_and_its_reduced_check(tmp_path):
    """disorder_scaling_3d.toml sweeps N = 500 .. 32000 with seeds 1 .. 8 at both overlaps (issue #26: 1e3 .. 3e4
    spheres, at least 8 seeds); the hand-loop record's members and the reduced check scene's are members of the
    full study (same keys: the store serves them all)."""
    from grainmech.runtime.ensembles.ensemble import load_ensemble

    full = load_ensemble(EXAMPLES / "disorder_scaling_3d.toml", store=tmp_path / "store")
    rec = json.loads((ROOT / "docs/bench/disorder_scaling_3d.json").read_text(encoding="utf-8"))
    got = {(m.overrides["assembly.n_grains"], m.seed, m.overrides["assembly.overlap"]) for m in full.members}
    sizes, seeds, overlaps = (500, 1000, 2000, 4000, 8000, 16000, 32000), range(1, 9), (1e-2, 1e-3)
    assert got == {(n, s, o) for n in sizes for s in seeds for o in overlaps} and len(full.members) == 112
    assert {(r["n_grains"], r["seed"], r["overlap"]) for r in rec["members"]} <= got and len(rec["members"]) == 48
    assert all(m.error is None and m.scene.dim == 3 for m in full.members)
    reduced = load_ensemble(ROOT / "docs/bench/disorder_scaling_3d_reduced.toml", store=tmp_path / "store")
    assert {m.key for m in reduced.members} <= {m.key for m in full.members} and len(reduced.members) == 8


def test_small_3d_disorder_scaling_scene_reports_laws_in_3d(tmp_path):
    from grainmech.runtime.ensembles.ensemble import load_ensemble
    from grainmech.runtime.ensembles.run import run_ensemble

    scene = tmp_path / "disorder_scaling_3d_small.toml"       # its outputs go to out/ beside it
    scene.write_text((EXAMPLES / "disorder_scaling_3d_small.toml").read_text())
    ens = load_ensemble(scene, store=tmp_path / "store")
    doc = run_ensemble(ens, n_workers=1, progress=False)
    assert doc["counts"] == {"members": 6, "ran": 6, "skipped": 0, "done": 6, "failed": 0}
    (grp,) = doc["laws"]
    assert grp["sizes"] == [64, 96, 128] and grp["L"] == pytest.approx([n ** (1 / 3) for n in (64, 96, 128)])
    assert set(grp["d"]) == {f"long_wave:{k}_[1,0,0]_{b}" for k in "cd" for b in (1, 2)}
    assert grp["verdict"]["dim"] == 3
    pols = {row["polarisation"] for row in grp["damping"]}
    assert pols == {"longitudinal", "transverse1", "transverse2"}
    fitted = [row["laws"] for row in grp["damping"] if "laws" in row]
    assert fitted and all(f["dim"] == 3 and f["fits"]["rayleigh"]["formula"] == "Gamma = a k^(4)" for f in fitted)
    text = (tmp_path / "out" / "disorder_scaling_3d_small" / "ensemble.md").read_text()
    assert "### Verdict (3-D" in text and "long_wave:d_[1,0,0]_2" in text


def test_the_3d_scene_paragraphs_quote_their_records():
    """docs/dispersion.md "The 3-D study as a scene": the relabelled table is its record's
    (docs/bench/disorder_scaling_3d_relabelled.json), formatted as the page prints it, and the reduced rerun's
    claims are those of docs/bench/disorder_scaling_3d_check.json."""
    text = (ROOT / "docs/dispersion.md").read_text(encoding="utf-8")
    section = text[text.index("**The 3-D study as a scene.**"):text.index("## Cosserat continuum")]
    rec = json.loads((ROOT / "docs/bench/disorder_scaling_3d_relabelled.json").read_text(encoding="utf-8"))
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines() if line.startswith("| d_")]
    assert len(rows) == 2 * len(rec["overlaps"])
    st = {(s["overlap"], s["n_grains"], s["quantity"]): s for s in rec["statistics"]}
    groups = {g["values"]["assembly.overlap"]: g for g in rec["laws"]}
    g4 = lambda x: f"{x:.4g}"                                       # noqa: E731
    for name, ov, *cells in rows:
        ov = float(ov)
        means, (p_const, log, verdict) = cells[:-3], cells[-3:]
        assert means == [f"{g4(st[(ov, n, name)]['mean'])} +- {st[(ov, n, name)]['std']:.2g}" for n in rec["sizes"]]
        r = groups[ov]["d"][f"long_wave:d_[1,0,0]_{1 if name == 'd_T' else 2}"]
        b = r["fits"]["log"]["params"]["b"]
        assert p_const == f"{r['fits']['constant']['p_value']:.2g}" and verdict == f"**{r['verdict']}**"
        assert log == f"{g4(b['value'])} [{g4(b['ci_low'])}, {g4(b['ci_high'])}]; {r['fits']['log']['p_value']:.2g}"
    assert f"smallest `c_L / c_T2` is {rec['min_c_L_over_c_T2']:.3g}" in section
    chk = json.loads((ROOT / "docs/bench/disorder_scaling_3d_check.json").read_text(encoding="utf-8"))
    cmp_ = chk["comparison"]
    assert chk["status"] == "complete: all 8 members done" and cmp_["n"] == cmp_["identical"] == 8
    assert cmp_["max_rel_diff_c"] == cmp_["max_rel_diff_d"] == 0.0 and cmp_["longitudinal_is_fastest"]
    assert "all 8 members' three sorted `c` and `d` are identical" in section
    assert f"took {chk['member_seconds_sum']:.0f} s of member" in " ".join(section.split())
    shares = [m["longitudinal_share"] for m in chk["members"]]
    assert f"{min(shares):.3f} to {max(shares):.3f}" in section
    pt = {(p["values"]["assembly.overlap"], p["values"]["assembly.n_grains"]): p["statistics"] for p in chk["points"]}
    ks = [pt[(0.01, 500)][f"spectral:k_longitudinal_k{k}"]["mean"] for k in (10, 20, 40, 60)]
    flat = " ".join(section.split())
    assert f"({ks[0]:.1f}, {ks[2]:.1f} and {ks[3]:.1f} /mm at N = 500" in flat and ks[0] == ks[1]
    fitted = {(g["values"]["assembly.overlap"], row["values"]["assembly.n_grains"], row["polarisation"])
              for g in chk["laws"] for row in g["damping"] if "laws" in row}
    assert fitted == {(ov, 500, pol) for ov in (0.01, 0.001) for pol in ("longitudinal", "transverse1", "transverse2")} \
        | {(0.001, 1000, "longitudinal")}


def test_plan_and_outputs_of_a_sphere_dispersion(tmp_path):
    import csv

    p = write(tmp_path, SPHERES + "[dispersion]\ndirections = [[1.0, 1.0, 0.0]]\nn_k = 2\nbranches = 3\n")
    scene = sc.load_scene(p)
    steps = {st.name: st for st in sc.plan(scene)}
    assert steps["dispersion (Bloch waves)"].status == "run" and "along [1, 1, 0]," in steps["dispersion (Bloch waves)"].reason
    assert "T the mean of the transverse pair" in steps["long-wave expansion"].reason
    res = sc.run_scene(scene)
    rows = list(csv.reader((tmp_path / "out" / "s" / "results.csv").read_text().splitlines()))
    lw = [r for r in rows if r[0] == "long_wave"]
    assert [r[1:3] for r in lw] == [["[1, 1, 0]", "c branch T"], ["[1, 1, 0]", "d branch T"],
                                    ["[1, 1, 0]", "c branch L"], ["[1, 1, 0]", "d branch L"]]
    assert float(lw[0][3]) == res["dispersion"]["long_wave"]["c"][0][0]       # repr round trip: exact
    assert any(r[0] == "dispersion" and r[1] == "[1, 1, 0]" for r in rows)


def test_member_spectral_payload_of_an_fcc_crystal_is_its_closed_form_delta():
    """[ensemble.spectral] on spheres, the member's payload: along [100] of fcc with central springs each
    polarisation is an eigenvector of the closed-form dynamical matrix ``K_n sum_nn (1 - cos k.l) n n^T / m``, so
    each line is one delta at that frequency (no width), at the lattice vector nearest to the requested |k|."""
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.ensembles.member import spectral_payload
    from grainmech.runtime.scenes.schema import ContactsConfig

    asm = from_spec("fcc:2:2:2")
    a = math.sqrt(2.0)
    spec = {"k": [2.3, 0.5], "direction": [1.0, 0.0, 0.0], "steps": 20,
            "polarisations": ["longitudinal", "transverse1", "transverse2"]}
    out = spectral_payload(asm, spec, ContactsConfig(k_n=KN, k_s=0.0), 2650.0)
    (row,) = out["wavevectors"]
    assert out["direction"] == [1.0, 0.0, 0.0] and [s["k_requested"] for s in out["skipped"]] == [0.5]
    k = np.array([2 * np.pi / (2 * a), 0.0, 0.0])         # |b_1| of the 2a cube: the vector nearest 2.3 /mm
    assert np.allclose(row["wavevector"], k, rtol=0, atol=1e-12) and row["k"] == pytest.approx(k[0], rel=1e-15)
    m = 2650.0 * 1e-15 * 4.0 / 3.0 * np.pi * 0.5**3       # kN s^2/mm of a unit sphere
    D = sum(KN * (1 - np.cos(k @ l)) * np.outer(l, l) / (l @ l) for l in fcc_neighbours()) / m
    want = {"longitudinal": math.sqrt(D[0, 0]), "transverse1": math.sqrt(D[1, 1]), "transverse2": math.sqrt(D[2, 2])}
    assert np.count_nonzero(D - np.diag(np.diag(D))) == 0  # the axes are its eigenvectors along [100]
    for pol, v in row["polarisations"].items():
        # a single Gauss node (the recursion stops at an invariant subspace): its frequency to the Ritz value's
        # round-off, and a width that is the root finder's residual only (the bound of tests/test_spectral_3d.py)
        assert v["omega"] == pytest.approx(want[pol], rel=1e-8) and abs(v["gamma"]) <= 1e-6 * v["eta"]
        assert v["mode_spacing"] > 0
