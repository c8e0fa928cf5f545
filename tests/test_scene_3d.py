"""Scenes and `grainmech invert` on sphere (3-D) assemblies: FCC crystals against hand results.

Expected values are written here by hand: the affine C^M of an FCC crystal as a direct sum over
its twelve nearest-neighbour branch vectors, its cubic constants in closed form, the Voigt and
Reuss averages of a cubic crystal, and the least-squares fit of the isotropic closed form to them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from grainmech.errors import InputError
from grainmech.runtime.scenes import scene as sc

ROOT = Path(__file__).resolve().parents[1]
K_N, K_S = 17.5, 8.75
D = 1.0                                       # sphere diameter, mm
EDGE = math.sqrt(2.0) * D                     # FCC cubic cell edge with nearest neighbours touching
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def fcc_neighbours() -> np.ndarray:
    """The 12 nearest-neighbour branch vectors of FCC, (+-1, +-1, 0) d/sqrt 2 and permutations, [12, 3]."""
    out = []
    for zero in range(3):
        for s1 in (1, -1):
            for s2 in (1, -1):
                v = [s1, s2]
                v.insert(zero, 0)
                out.append(v)
    return np.array(out, float) * D / math.sqrt(2.0)


def fcc_C_M_direct(k_n: float, k_s: float, cells: int) -> np.ndarray:
    """Affine C^M (6x6 Voigt) by direct summation: each sphere's 12 contacts, each contact counted once
    (1/2), T_ijkl = (1/V) sum |l|^2 [k_n n_i n_j n_k n_l + k_s (d_ik - n_i n_k) n_j n_l], minor-symmetrised."""
    n_spheres = 4 * cells**3
    V = (cells * EDGE) ** 3
    T = np.zeros((3, 3, 3, 3))
    I3 = np.eye(3)
    for l in fcc_neighbours():
        L2 = l @ l
        n = l / math.sqrt(L2)
        K = k_n * np.outer(n, n) + k_s * (I3 - np.outer(n, n))
        T += 0.5 * n_spheres * L2 / V * np.einsum("ik,j,l->ijkl", K, n, n)
    T = (T + T.transpose(1, 0, 2, 3) + T.transpose(0, 1, 3, 2) + T.transpose(1, 0, 3, 2)) / 4
    return np.array([[T[i, j, k, l] for (k, l) in VOIGT] for (i, j) in VOIGT])


def cubic_constants(k_n: float, k_s: float):
    """(C11, C12, C44) of the FCC C^M by hand: with S = l^2 N_p = 6 d^2 / (a^3 / 4) and the moments of the
    six contact directions <n1^4> = 1/6, <n1^2 n2^2> = 1/12, <n1^2> = 1/3:
    C11 = S (k_n + k_s)/6, C12 = S (k_n - k_s)/12, C44 = S (k_n + k_s)/12."""
    S = 6 * D**2 / (EDGE**3 / 4)
    return S * (k_n + k_s) / 6, S * (k_n - k_s) / 12, S * (k_n + k_s) / 12, S


def isotropic_voigt(K: float, G: float) -> np.ndarray:
    M = np.zeros((6, 6))
    M[:3, :3] = K - 2 * G / 3
    M[np.arange(3), np.arange(3)] = K + 4 * G / 3
    M[np.arange(3, 6), np.arange(3, 6)] = G
    return M


def _scene(tmp_path, body: str, name: str = "s3", memory=None):
    p = tmp_path / f"{name}.toml"
    p.write_text(body)
    return sc.load_scene(p, out=tmp_path / "out", memory=memory)


CRYSTAL = """
[assembly]
builder = "crystal"
kind = "fcc"
nx = {n}
ny = {n}
nz = {n}
diameter = 1.0

[contacts]
k_n = 17.5
k_s = 8.75
{extra}
"""


def test_fcc_scene_C_M_equals_the_direct_sum_affine_and_periodic(tmp_path):
    expected = fcc_C_M_direct(K_N, K_S, 1)
    C11, C12, C44, _ = cubic_constants(K_N, K_S)
    assert np.allclose(expected, np.block(
        [[np.full((3, 3), C12) + np.eye(3) * (C11 - C12), np.zeros((3, 3))],
         [np.zeros((3, 3)), np.eye(3) * C44]]), rtol=0, atol=1e-12)   # the two hand routes agree
    for bc in ("affine", "periodic"):
        s = _scene(tmp_path, CRYSTAL.format(n=1, extra=f'[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "{bc}"\n'
                                            "[average]\nvrh = false\n[output]\nformats = [\"json\"]"), f"fcc_{bc}")
        assert s.dim == 3 and s.assembly.n_grains == 4
        r = sc.run_scene(s)
        C = np.array(r["identified"]["C_M"]["matrix"])
        assert C.shape == (6, 6)
        np.testing.assert_allclose(C, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
        # the closed form of eq. (29) on the sphere with the measured fabric reproduces it too
        np.testing.assert_allclose(np.array(r["closed_form"]["C_M"]["matrix"]), expected, rtol=0,
                                   atol=1e-12 * np.abs(expected).max())
        assert r["identified"]["C_M"]["labels"] == ["11", "22", "33", "23", "13", "12"]


def test_shipped_fcc_scene_runs_and_renders_3d(tmp_path):
    s = sc.load_scene(ROOT / "runtime/scenes/examples/fcc_periodic.toml", out=tmp_path / "out")
    assert s.dim == 3 and s.contacts.G_t == 0.25 and s.experiment.bc == "periodic"
    text = sc.format_plan(s, sc.plan(s))
    assert "32 spheres (3-D)" in text and "6 DOFs per sphere" in text and "27x27" in text
    r = sc.run_scene(s)
    # FCC is a Bravais lattice: the relaxed periodic C^M is the affine direct sum
    C = np.array(r["identified"]["C_M"]["matrix"])
    np.testing.assert_allclose(C, fcc_C_M_direct(K_N, K_S, 2), rtol=0, atol=1e-11)
    # the identified tensors have the 3-D sizes; with the measured density the closed forms C^M and
    # A^g + A^u are exact for the affine tensors, which the relaxed ones equal for C^M only
    assert np.array(r["identified"]["C_m"]["matrix"]).shape == (9, 9)
    assert np.array(r["identified"]["A"]["matrix"]).shape == (27, 27)
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert data["dim"] == 3 and data["contacts"] == {"k_n": 17.5, "k_s": 8.75, "G": 0.5, "G_t": 0.25}
    assert data["identified"]["C_m"]["labels"][-3:] == ["32", "31", "21"]
    assert data["identified"]["A"]["labels"][:3] == ["111", "112", "113"] and len(data["identified"]["A"]["labels"]) == 27
    md = (tmp_path / "out" / "results.md").read_text()
    assert "| | 11 | 22 | 33 | 23 | 13 | 12 |" in md and "G_t = 0.25 kN mm" in md and "e33" in md
    csv = (tmp_path / "out" / "results.csv").read_text()
    assert "identified,C_M,C_M_66," in csv and "identified,A,A_333333," in csv
    assert "inversion,A,G_t," in csv and csv.split("inversion,A,G_t,")[1].split("\n")[0].endswith("kN mm")


def test_affine_closed_forms_with_the_measured_density_equal_the_identified_tensors(tmp_path):
    """Eqs. (29)-(31) on the sphere, at the measured fabric (|l|^2 and |l|^4 weights), are the affine
    energies: the scene's closed forms and its affine identification are two independent routes."""
    s = _scene(tmp_path, CRYSTAL.format(n=1, extra="G = 0.4\nG_t = 0.1\n[experiment]\nbc = \"affine\"\n"
                                        "[average]\nvrh = false\n[output]\nformats = [\"json\"]"), "aff")
    r = sc.run_scene(s)
    for t in ("C_M", "C_m", "A"):
        a, b = np.array(r["identified"][t]["matrix"]), np.array(r["closed_form"][t]["matrix"])
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())


def test_hill_average_of_fcc_is_that_of_a_cubic_crystal_and_its_inversion(tmp_path):
    C11, C12, C44, S = cubic_constants(K_N, K_S)
    K = (C11 + 2 * C12) / 3
    G_V = (C11 - C12 + 3 * C44) / 5
    G_R = 5 * (C11 - C12) * C44 / (4 * C44 + 3 * (C11 - C12))
    G_H = (G_V + G_R) / 2
    s = _scene(tmp_path, CRYSTAL.format(n=1, extra='[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "periodic"\n'
                                        '[invert]\nenabled = true\nsource = "hill"\n[output]\nformats = ["json"]'),
               "hill")
    r = sc.run_scene(s)
    avg = r["average"]["C_M"]
    for which, G in (("voigt", G_V), ("reuss", G_R), ("hill", G_H)):
        np.testing.assert_allclose(np.array(avg[which]["matrix"]), isotropic_voigt(K, G), rtol=0, atol=1e-11)
    # the Hill tensor is isotropic, so the fit is exact: lambda + 2 mu/3 = S K_n/9 and mu = S (2 K_n + 3 K_s)/30
    # (conventions, isotropic C^M) give K_n = 9 K / S (= k_n: the bulk modulus of FCC is S k_n / 9) and K_s
    inv = r["inversion"]["C_M"]
    assert math.isclose(inv["constants"]["K_n^M"], 9 * K / S, rel_tol=1e-12)
    assert math.isclose(inv["constants"]["K_n^M"], K_N, rel_tol=1e-12)
    assert math.isclose(inv["constants"]["K_s^M"], (30 * G_H / S - 2 * 9 * K / S) / 3, rel_tol=1e-12)
    assert inv["rel_residual"] < 1e-12


def _hand_least_squares(k_n: float, k_s: float) -> np.ndarray:
    """The isotropic C^M at unit constants (conventions: lambda = S (k_n - k_s)/15, mu = S (2 k_n + 3 k_s)/30)
    fitted to the cubic FCC one on the upper triangle: the 21 entries are 3 copies each of C11, C12 and C44
    (the rest are 0 in both), so the fit is the 3x2 least squares of (C11, C12, C44)/S."""
    A = np.array([[3 / 15, 2 / 15], [1 / 15, -1 / 15], [2 / 30, 3 / 30]])    # (lambda + 2 mu, lambda, mu)/S
    y = np.array([(k_n + k_s) / 6, (k_n - k_s) / 12, (k_n + k_s) / 12])
    return np.linalg.solve(A.T @ A, A.T @ y)


def test_unit_cell_inversion_of_fcc_is_the_hand_least_squares(tmp_path):
    want = _hand_least_squares(K_N, K_S)
    for density, expected in (("isotropic", want), ("measured", np.array([K_N, K_S]))):
        s = _scene(tmp_path, CRYSTAL.format(n=1, extra='[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "periodic"\n'
                                            f'[average]\nvrh = false\n[invert]\nenabled = true\ndensity = "{density}"\n'
                                            '[output]\nformats = ["json"]'), f"inv_{density}")
        r = sc.run_scene(s)
        c = r["inversion"]["C_M"]["constants"]
        np.testing.assert_allclose([c["K_n^M"], c["K_s^M"]], expected, rtol=1e-12)


def test_invert_cli_on_an_fcc_crystal(capsys):
    from grainmech.runtime.cli import main

    assert main(["invert", "--assembly", "fcc:1:1:1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dim"] == 3
    c = out["inversions"]["C_M"]["constants"]
    # FCC in the paper's mode: a Bravais lattice relaxes affinely, so C^M is the cubic one above
    np.testing.assert_allclose([c["K_n^M"], c["K_s^M"]], _hand_least_squares(K_N, K_S), rtol=1e-10)
    assert set(out["inversions"]["A"]["constants"]) == {"K_n^g", "K_s^g", "G", "G_t"}
    assert main(["invert", "--assembly", "fcc:1:1:1", "--density", "measured"]) == 0
    text = capsys.readouterr().out
    assert "3-D spheres: C_M 6x6" in text and "relative residual" in text
    line = next(x for x in text.splitlines() if x.strip().startswith("G_t"))
    assert line.rstrip().endswith("kN mm")
    kn = next(x for x in text.splitlines() if x.strip().startswith("K_n^M"))
    assert math.isclose(float(kn.split()[1]), K_N, rel_tol=1e-5)     # measured density: exact, 6 digits printed


def test_invert_cli_reads_the_json_of_identify_on_spheres(tmp_path, capsys):
    from grainmech.runtime.cli import main

    assert main(["identify", "--assembly", "fcc:1:1:1", "--bc", "affine", "--kn", "10", "--ks", "4", "--json"]) == 0
    f = tmp_path / "id.json"
    f.write_text(capsys.readouterr().out)
    assert main(["invert", "--tensors", str(f), "--density", "measured", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["inversions"]["C_M"]["constants"]
    np.testing.assert_allclose([c["K_n^M"], c["K_s^M"]], [10.0, 4.0], rtol=1e-12)
    data = json.loads(f.read_text())
    data["fabric"] = {"N_p": 1.0, "l2N_p": 1.0, "l4N_p": 1.0, "harmonics": {}, "harmonics_l2": {},
                      "harmonics_l4": {}}
    f.write_text(json.dumps(data))
    assert main(["invert", "--tensors", str(f)]) != 0
    assert "3-D size 6" in capsys.readouterr().err


def test_sphere_assembly_from_a_file(tmp_path):
    from grainmech.runtime.assembly import save
    from grainmech.runtime.assembly.lattices import fcc

    save(fcc(1, 1, 1), tmp_path / "fcc.npz")
    s = _scene(tmp_path, '[assembly]\nbuilder = "file"\npath = "fcc.npz"\n[contacts]\nk_n = 17.5\nk_s = 8.75\n'
                         '[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "affine"\n[average]\nvrh = false\n'
                         '[output]\nformats = ["json"]', "file3")
    assert s.dim == 3 and s.assembly.n_grains == 4
    r = sc.run_scene(s)
    np.testing.assert_allclose(np.array(r["identified"]["C_M"]["matrix"]), fcc_C_M_direct(K_N, K_S, 1), atol=1e-12)
    assert r["assembly"]["volume_mm3"] == pytest.approx(EDGE**3, rel=1e-12)


@pytest.mark.parametrize("body,where", [
    (CRYSTAL.format(n=1, extra="k_ns = 1.0"), "[contacts] k_ns:"),
    (CRYSTAL.format(n=1, extra="G_t = -1.0"), "[contacts] G_t:"),
    ('[assembly]\nbuilder = "hexagonal"\nnx = 2\nny = 2\n[contacts]\nk_n = 1.0\nk_s = 0.5\nG_t = 0.1', "[contacts] G_t:"),
    ('[fabric]\nl = 1.0\nN_p = 1.0\n[contacts]\nk_n = 1.0\nk_s = 0.5\nG_t = 0.1', "[contacts] G_t:"),
    (CRYSTAL.format(n=1, extra='[density]\nkind = "fourier"\ncoefficients = {a2 = 0.1}'), "[density] kind:"),
    (CRYSTAL.format(n=1, extra="").replace('"fcc"', '"hcp"'), "[assembly] kind:"),
    (CRYSTAL.format(n=1, extra="").replace("nz = 1", "nz = 0"), "[assembly] nz:"),
])
def test_bad_3d_input_names_the_key(tmp_path, body, where):
    with pytest.raises(InputError) as e:
        _scene(tmp_path, body, "bad")
    assert f"bad.toml: {where}" in str(e.value)


def test_plan_refuses_spheres_beyond_the_machine_with_the_3d_estimate(tmp_path):
    from grainmech.runtime.assembly import limits

    memory = 600_000
    # the 2-D rule would let 32 grains through (512 kB); the sphere estimate (a benchmark fit: 721 kB with CHOLMOD,
    # 1.6 MB with SuperLU) does not
    assert limits.identify_bytes(32, 2) < memory < limits.identify_bytes(32, 3)
    s = _scene(tmp_path, CRYSTAL.format(n=2, extra=""), "big", memory=memory)
    assert s.refusals and "spheres" in s.refusals[0]
    text = sc.format_plan(s, sc.plan(s))
    assert "REFUSED" in text and "build assembly" in text
    from grainmech.errors import RefusedError

    with pytest.raises(RefusedError):
        sc.run_scene(s)
    assert not (tmp_path / "out").exists()


def test_plan_of_a_cg_scene_uses_the_estimate_without_a_factor(tmp_path):
    from grainmech.runtime.assembly import limits

    # 256 spheres: the factorisation's estimate (11.5 MB with CHOLMOD, 40 MB with SuperLU) is above this memory, the
    # CG one (30 kB per sphere, 7.7 MB) below
    memory = 9_000_000
    assert limits.identify_bytes(256, 3, "cg") < memory < limits.identify_bytes(256, 3)
    direct = _scene(tmp_path, CRYSTAL.format(n=4, extra=""), "direct", memory=memory)
    assert direct.refusals
    cg = _scene(tmp_path, CRYSTAL.format(n=4, extra='[experiment]\nbc = "periodic"\nsolver = "cg"'), "cg",
                memory=memory)
    assert not cg.refusals


def test_docs_sphere_example_is_a_valid_scene(tmp_path):
    text = (ROOT / "docs" / "scenes.md").read_text(encoding="utf-8")
    block = text.split("## Sphere (3-D) assemblies", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    s = _scene(tmp_path, block, "doc3")
    assert s.dim == 3 and s.assembly.options == {"kind": "fcc", "nx": 2, "ny": 2, "nz": 2, "diameter": 1.0}
    assert (s.contacts.G, s.contacts.G_t, s.density.kind) == (0.5, 0.25, "measured")


def test_store_assembly_of_spheres_is_3d(tmp_path):
    """An ensemble's stored assembly file (``validate.store_assembly``) keeps its dimension."""
    from grainmech.runtime.assembly import save
    from grainmech.runtime.assembly.lattices import bcc
    from grainmech.runtime.scenes.validate import store_assembly

    save(bcc(1, 1, 2), tmp_path / "b.npz")
    a = store_assembly(tmp_path / "b.npz", tmp_path)
    assert (a.dim, a.n_grains) == (3, 4)


def test_sphere_scene_with_an_angle_direction_is_refused_before_any_work(tmp_path):
    # [dispersion] on spheres takes direction vectors (tests/test_disorder_3d.py): an angle, the disks' form, is
    # refused by the validator, naming the key, instead of being reinterpreted or failing after the identification
    from grainmech.errors import InputError
    from grainmech.runtime.scenes.validate import load_scene

    p = tmp_path / "s.toml"
    p.write_text('name = "s"\n[assembly]\nbuilder = "crystal"\nkind = "fcc"\nnx = 1\nny = 1\nnz = 1\n'
                 '[contacts]\nk_n = 17.5\nk_s = 8.75\n[dispersion]\ndirections = [0.0]\n')
    with pytest.raises(InputError, match=r"\[dispersion\] directions: 0.0 is an angle, the direction of disks"):
        load_scene(p)


def test_sphere_scene_sets_the_sphere_continua_beside_the_branches(tmp_path):
    """[dispersion] models on spheres runs wave_models_3d.study_3d: per model and direction stable and the
    validity ranges, the optical model's lowest optical branch, in the document, the Markdown and the CSV."""
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.assembly.lattices import simple_cubic

    body = CRYSTAL.replace('kind = "fcc"', 'kind = "sc"').format(
        n=1, extra='[tensors]\nwanted = ["C_M"]\n[experiment]\nbc = "periodic"\n[average]\nvrh = false\n'
                   '[dispersion]\ndirections = [[1.0, 2.0, 3.0]]\nn_k = 8\nmodels = ["cauchy", '
                   '"inertia_gradient_optical"]\n')
    s = _scene(tmp_path, body)
    assert "continua beside the branches" in [st.name for st in sc.plan(s)]
    doc = sc.run_scene(s)
    cont = doc["dispersion"]["continua"]
    assert set(cont["models"]) == {"cauchy", "inertia_gradient_optical"}
    (row,) = cont["models"]["inertia_gradient_optical"]
    bs = bloch_system(simple_cubic(1, 1, 1), k_n=K_N, k_s=K_S)
    w0 = math.sqrt(8 * K_S * 0.25 / bs.mass[bs.kind == 3][0])      # the uniform rotation (test_optical_hfh_by_hand)
    assert row["direction"] == [1.0, 2.0, 3.0] and row["stable"] is True
    assert row["optical"]["cutoff_rad_s"] == pytest.approx(w0, rel=1e-12) and "optical" not in cont["models"]["cauchy"][0]
    md, csv = (s.output.dir / "results.md").read_text(), (s.output.dir / "results.csv").read_text()
    assert "| inertia_gradient_optical | [1, 2, 3] | True |" in md
    assert 'continua,"[1, 2, 3]",inertia_gradient_optical 1 % wavelength,' in csv
