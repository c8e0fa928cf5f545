"""The continua of sphere assemblies (runtime.mechanics.wave_models_3d) and ``grainmech dispersion`` on spheres.

References written here: the Christoffel matrix of an isotropic C (``Gamma = (lambda + mu) n n + mu I``), the
inertia-gradient branches by hand, the zone boundary of a cube, and the acoustic branches of fcc with
central springs from the closed form ``m omega^2 U = K_n sum_nn (1 - cos k.l) n n^T U`` (12 neighbours), on
which the Cauchy validity is found by a loop written here.
"""

import itertools
import json

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics import wave_models_3d as w3

KN, KS = 17.5, 8.75
#: the eigensolver of disks only (bloch_subspace.py), which sphere assemblies refuse
DISKS_ONLY_METHOD = "subspace"


def test_christoffel_of_an_isotropic_tensor_and_the_cauchy_branches():
    lam, mu = 3.0, 2.0
    C = np.zeros((6, 6))
    C[:3, :3] = lam
    C[[0, 1, 2], [0, 1, 2]] = lam + 2 * mu
    C[[3, 4, 5], [3, 4, 5]] = mu
    n = np.array([[0.36, 0.48, 0.8], [1.0, 0.0, 0.0]])
    G = w3.christoffel(C, n)
    want = np.array([(lam + mu) * np.outer(v, v) + mu * np.eye(3) for v in n])
    np.testing.assert_allclose(G, want, rtol=1e-15, atol=1e-15)      # sums of a few exact products
    k = 2.5 * n
    rho = 2000.0
    w = w3.cauchy_omega(C, k, rho)
    cs, cl = np.sqrt(mu / (rho * 1e-15)), np.sqrt((lam + 2 * mu) / (rho * 1e-15))
    np.testing.assert_allclose(w, 2.5 * np.array([[cs, cs, cl]] * 2), rtol=1e-14)
    with pytest.raises(ValueError, match=r"^C\^M of spheres is \[6, 6\]"):
        w3.christoffel(np.eye(3), n)


def test_inertia_gradient_lengths_and_branches_by_hand():
    c, d = np.array([10.0, 12.0, 30.0]), np.array([-0.5, 0.2, -3.0])
    l2 = w3.inertia_lengths(c, d)
    np.testing.assert_array_equal(l2, [0.05, 0.0, 0.1])      # -d/c where d < 0, else 0
    k = np.array([0.0, 1.0, 2.0])
    w = w3.inertia_gradient_omega(c, l2, k, 1000.0)
    rho = 1000.0 * 1e-15
    want = np.sqrt(c[None] * k[:, None] ** 2 / (rho * (1 + l2[None] * k[:, None] ** 2)))
    np.testing.assert_allclose(w, want, rtol=1e-15)
    # its expansion: rho omega^2 = c k^2 - c l^2 k^4 + ..., the assembly's d where d < 0
    eps = 1e-4
    small = rho * w3.inertia_gradient_omega(c, l2, np.array([eps]), 1000.0)[0] ** 2
    np.testing.assert_allclose((small - c * eps**2) / eps**4, np.minimum(d, 0), rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match=r"needs c > 0"):
        w3.inertia_lengths(np.array([1.0, 0.0, 1.0]), d)


def test_zone_boundary_of_a_cube():
    a = 1.3
    cell = np.eye(3) * a
    assert w3.zone_boundary_3d(cell, [1, 0, 0]) == pytest.approx(np.pi / a, rel=1e-15)
    assert w3.zone_boundary_3d(cell, [1, 1, 0]) == pytest.approx(np.pi * np.sqrt(2) / a, rel=1e-15)
    assert w3.zone_boundary_3d(cell, [1, 1, 1]) == pytest.approx(np.pi * np.sqrt(3) / a, rel=1e-15)


def fcc_acoustic(k, m):
    L = [np.array(s, float) / np.sqrt(2) for s in itertools.product((-1, 0, 1), repeat=3) if np.count_nonzero(s) == 2]
    D = sum(KN * (1 - np.cos(k @ l)) * np.outer(l, l) / (l @ l) for l in L)
    return np.sqrt(np.linalg.eigvalsh(D / m))


def test_study_follows_the_fcc_acoustic_branches_and_finds_the_cauchy_range_by_hand():
    asm = from_spec("fcc:1:1:1")
    v = (1.0, 2.0, 3.0)
    r = w3.study_3d(asm, k_n=KN, k_s=0.0, directions=[v], n_k=24)
    e = r["directions"][0]
    k = np.array(e["k"])
    n = np.array(v) / np.linalg.norm(v)
    m = 2650e-15 * 4 / 3 * np.pi * 0.125
    ref = np.array([fcc_acoustic(kk * n, m) for kk in k])
    # inside the conventional cell's first zone the followed acoustic branches are the primitive ones (eigh:
    # 1e-12 of the largest omega^2, so ~1e-6 of the largest omega on the zeros at k = 0)
    np.testing.assert_allclose(e["acoustic_omega"], ref, rtol=1e-10, atol=1e-6 * ref.max())
    assert e["zone_boundary"] == pytest.approx(w3.zone_boundary_3d(asm.cell, v), rel=0)
    # the Cauchy branches: C11 = 2 C12 = 2 C44 = 2 K_n / a, rho_bar = 4 m / a^3
    a = np.sqrt(2)
    rho = 4 * m / a**3
    C11, C12 = 2 * KN / a, KN / a
    # cubic: Gamma_ii = C11 n_i^2 + C44 (1 - n_i^2), Gamma_ij = (C12 + C44) n_i n_j, with C44 = C12
    G = 2 * C12 * np.outer(n, n)
    G[np.diag_indices(3)] = C11 * n**2 + C12 * (1 - n**2)
    wc = np.sqrt(np.linalg.eigvalsh(G) / rho)[None, :] * k[:, None]
    np.testing.assert_allclose(e["models"]["cauchy"]["omega"], wc, rtol=1e-10)
    for tol, got in zip((0.01, 0.05), e["models"]["cauchy"]["validity"]):
        err = np.max(np.abs(wc[1:] - ref[1:]) / ref[1:], axis=1)      # at k[1:], the k > 0
        bad = np.flatnonzero(err > tol)
        assert bad.size == 0 or bad[0] > 0                             # valid at the first k at least
        want_k = k[-1] if bad.size == 0 else k[bad[0]]                 # k[1:][bad[0] - 1], the last one within tol
        assert got["k_per_mm"] == pytest.approx(want_k, rel=1e-12)
        assert got["wavelength_in_diameters"] == pytest.approx(2 * np.pi / want_k, rel=1e-12)
    ig = e["models"]["inertia_gradient_longwave"]
    assert ig["stable"] is True and ig["fitted"] == [] and all(x >= 0 for x in ig["l2"])
    assert r["long_wave"]["c"][0] == pytest.approx(np.linalg.eigvalsh(G).tolist(), rel=1e-10)


def test_plane_models_are_refused_on_spheres_by_name():
    asm = from_spec("sc:1:1:1")
    for m in ("gradient", "micromorphic", "relaxed_micromorphic", "inertia_gradient"):
        with pytest.raises(ValueError, match=rf"^model '{m}' is 2-D only \(.*\); 'sc 1x1x1' is a 3-D assembly"):
            w3.study_3d(asm, k_n=KN, k_s=KS, models=("cauchy", m))
    with pytest.raises(ValueError, match=r"^unknown model 'foo'"):
        w3.study_3d(asm, k_n=KN, k_s=KS, models=("foo",))
    with pytest.raises(ValueError, match=r"^study_3d is for sphere assemblies"):
        w3.study_3d(from_spec("A"), k_n=KN, k_s=KS)
    from grainmech.runtime.mechanics.wave_models import study

    with pytest.raises(ValueError, match=r"is a 3-D assembly \(spheres\): use wave_models_3d.study_3d$"):
        study(asm, k_n=KN, k_s=KS)
    with pytest.raises(ValueError, match=r"^a 3-D direction is a finite nonzero vector"):
        w3.study_3d(asm, k_n=KN, k_s=KS, directions=[(0, 0, 0)])
    with pytest.raises(ValueError, match=r"'subspace' is for disks"):
        w3.study_3d(asm, k_n=KN, k_s=KS, method=DISKS_ONLY_METHOD)   # refused before bloch_subspace.py is reached


# ---- the command line ------------------------------------------------------------------------------------------

def run_cli(capsys, *argv):
    from grainmech.runtime.cli import main

    code = main(["dispersion", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_on_a_sphere_crystal_with_vector_directions(capsys):
    code, out, _ = run_cli(capsys, "--assembly", "sc:1:1:1", "--direction", "1,1,0", "--direction", "0,0,2",
                           "--nk", "6", "--json")
    assert code == 0
    r = json.loads(out)
    assert r["dim"] == 3 and [e["direction"] for e in r["directions"]] == [[1.0, 1.0, 0.0], [0.0, 0.0, 2.0]]
    assert set(r["directions"][0]["models"]) == {"cauchy", "inertia_gradient_longwave"}
    assert np.shape(r["directions"][1]["acoustic_omega"]) == (6, 3)
    code, out, _ = run_cli(capsys, "--assembly", "sc:1:1:1", "--nk", "4")      # text, default directions
    assert code == 0 and "direction (1, 1, 1)" in out and "inertia_gradient_longwave" in out
    code, out, _ = run_cli(capsys, "--assembly", "fcc:1:1:1", "--path", "0,0,0;1,0,0", "--nk", "2", "--ks", "0",
                           "--json")
    r = json.loads(out)
    assert code == 0 and r["wavevectors"] == [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]]
    assert np.shape(r["long_wave"]["c"]) == (len(w3.DIRECTIONS_3D), 3)


@pytest.mark.parametrize("argv,message", [
    (["--assembly", "sc:1:1:1", "--direction", "30"], "the assembly is 3-D (spheres), whose direction is a vector"),
    (["--assembly", "A", "--direction", "1,1,0"], "is a vector, but the assembly is 2-D (disks)"),
    (["--assembly", "sc:1:1:1", "--models", "micromorphic"], "model 'micromorphic' is 2-D only"),
    (["--assembly", "A", "--models", "relaxed"], "unknown model 'relaxed'"),
    (["--assembly", "sc:1:1:1", "--path", "0,0;1,1"], "a 2-D point on a 3-D assembly of spheres"),
    (["--assembly", "A", "--path", "0,0,0;1,1,1"], "a 3-D point on a 2-D assembly of disks"),
    (["--assembly", "sc:1:1:1", "--method", "subspace"], "--method subspace is for disks"),
    (["--assembly", "sc:1:1:1", "--spectral"], "--spectral is for disks (2-D) on the command line"),
    (["--assembly", "A", "--Gt", "0.1"], "--Gt (twisting stiffness) is for spheres"),
    (["--assembly", "sc:1:1:1", "--direction", "0,0,0"], "a 3-D direction must be a finite nonzero vector"),
])
def test_cli_refusals_name_the_mismatch(capsys, argv, message):
    code, _, err = run_cli(capsys, *argv, "--nk", "3")
    assert code != 0 and message in err


def test_align_degenerate_rotates_only_a_degenerate_level_onto_the_previous_modes():
    # three orthonormal modes (unit mass) at two wave vectors: at the second, the degenerate pair comes back in a
    # basis rotated by 40 degrees and the singlet unchanged; the alignment must undo the rotation exactly (the
    # polar factor of a rotation is the rotation itself) and leave the singlet alone
    e = np.eye(3, dtype=complex)
    t = np.deg2rad(40.0)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    modes = np.stack([e, np.concatenate([e[:, :2] @ R, e[:, 2:]], axis=1)])
    omega = np.array([[1.0, 1.0, 2.0], [1.5, 1.5, 2.5]])
    out = w3.align_degenerate(omega, modes, np.ones(3), 0)
    np.testing.assert_allclose(out[1], e, atol=1e-15)          # the pair back on e1, e2 (2x2 SVD round-off)
    np.testing.assert_array_equal(out[0], modes[0])
    # a split pair (frequencies 1e-6 apart, far above DEGENERATE_RTOL) has well-defined modes: untouched
    split = np.array([[1.0, 1.0, 2.0], [1.5, 1.5 * (1 + 1e-6), 2.5]])
    np.testing.assert_array_equal(w3.align_degenerate(split, modes, np.ones(3), 0)[1], modes[1])


def test_fcc_acoustic_branches_are_followed_through_the_folded_triples_along_a_body_diagonal():
    from grainmech.runtime.mechanics.dispersion import bloch_system, direction_3d, dispersion

    asm = from_spec("fcc:1:1:1")
    bs = bloch_system(asm, k_n=KN, k_s=KS)
    v = (1.0, 1.0, 1.0)
    kv = direction_3d(v, w3.zone_boundary_3d(asm.cell, v), 32)
    kmag = np.linalg.norm(kv, axis=1)
    _, acoustic, overlap = w3.followed_line(bs, kv, kmag, n_branches=6, method="auto")
    # reference, not by overlap: in the conventional cell of a Bravais crystal a folded branch (a plane wave at
    # k + G) has zero uniform translation (sum of exp(i G.x) over the 4 sites), an acoustic one does not; so the
    # acoustic branches are the three with the largest |sum_g m_g U_g|^2 (computed here from all 24 modes)
    full = dispersion(None, kv, bloch=bs, k_n=KN, k_s=KS, n_branches=24)
    ref = []
    for w, U in zip(full.omega, full.modes):
        t = np.stack([U[bs.kind == i] for i in range(3)])               # [3, n_spheres, 24]
        weight = np.sum(np.abs(np.einsum("g,igb->ib", bs.mass[bs.kind == 0], t)) ** 2, axis=0)
        ref.append(np.sort(w[np.argsort(-weight, kind="stable")[:3]]))
    ref = np.array(ref)
    # the longitudinal branch crosses two folded triples near k = 2.9/mm and is the 15th sorted branch there;
    # both sides are the same eigenvalues (eigh), so they agree to round-off (zeros at k = 0 to ~1e-6 of the top)
    np.testing.assert_allclose(np.sort(acoustic, axis=1)[1:], ref[1:], rtol=1e-12)
    assert np.all(overlap > 0.7)


def test_cli_out_folder_on_spheres_writes_the_record_and_the_figure(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "fcc"
    code, _, _ = run_cli(capsys, "--assembly", "fcc:1:1:1", "--nk", "4", "--direction", "1,2,3", "--out", str(out))
    assert code == 0 and (out / "dispersion.png").stat().st_size > 0
    r = json.loads((out / "dispersion.json").read_text())
    assert r["directions"][0]["direction"] == [1.0, 2.0, 3.0]
