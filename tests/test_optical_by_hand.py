"""The lowest optical branch (runtime/mechanics/optical.py) against hand-made branches and hand-derived cut-offs."""

import numpy as np
import pytest

from grainmech.runtime.mechanics import optical
from grainmech.runtime.mechanics.wave_models import MISSED_REASON

# the line of every hand-made case: |k| = 0, 0.1, ..., 3 1/mm, grains of 1 mm
K = np.linspace(0.0, 3.0, 31)


def _hand_branch(e1_until, e5_until):
    """A discrete branch ``w_d = 1e6 (1 + k^2)`` and a model branch ``w_d (1 + e(k))`` whose relative error is just
    below 1 % up to ``|k| = e1_until``, between 1 % and 5 % up to ``e5_until``, just above 5 % beyond."""
    wd = 1e6 * (1.0 + K**2)
    e = np.where(K <= e1_until + 1e-12, 0.0099, np.where(K <= e5_until + 1e-12, 0.0499, 0.0501))
    return wd, wd * (1.0 + e)


def test_hand_made_branches_just_inside_and_outside_the_cutoffs_give_the_wavelengths():
    wd, wm = _hand_branch(1.0, 2.0)
    v1, v5 = optical.branch_validity(K, wd, wm, (0.01, 0.05), diameter=1.0)
    # by hand: the last |k| within 1 % is 1.0 /mm (wavelength 2 pi d), within 5 % 2.0 /mm (pi d)
    assert v1["k_per_mm"] == pytest.approx(1.0, rel=1e-15)          # a sampled |k|, taken, not computed
    assert v1["wavelength_in_diameters"] == pytest.approx(2 * np.pi, rel=1e-14)   # 2 pi / k: one division
    assert v5["wavelength_in_diameters"] == pytest.approx(np.pi, rel=1e-14)
    assert v1["omega_rad_s"] == pytest.approx(2e6, rel=1e-14)        # the discrete branch there, 1e6 (1 + 1)
    assert not v1["whole_range"] and not v5["whole_range"]
    # errors just below the tolerance over the whole line: whole range, up to the last sampled |k| = 3 /mm
    wm_in = wd * 1.0099
    assert optical.branch_validity(K, wd, wm_in, (0.01,), 1.0)[0]["whole_range"] is True
    assert optical.branch_validity(K, wd, wm_in, (0.01,), 1.0)[0]["k_per_mm"] == pytest.approx(3.0, rel=1e-15)


def test_a_cutoff_outside_the_tolerance_is_null_even_if_the_branch_joins_later():
    wd = 1e6 * (1.0 + K**2)
    wm = wd.copy()
    wm[0] *= 1.0101       # only the k = 0 cut-off misses 1 % (and stays within 5 %)
    v1, v5 = optical.branch_validity(K, wd, wm, (0.01, 0.05), 1.0)
    assert v1["wavelength_in_diameters"] is None and v1["null"] == optical.CUTOFF_REASON
    assert v5["whole_range"] is True
    # a miss at the first |k| > 0 is wave_models.validity's null
    wm = wd * 1.02
    wm[0] = wd[0]
    assert optical.branch_validity(K, wd, wm, (0.01,), 1.0)[0]["null"] == MISSED_REASON


def test_branch_validity_refuses_a_line_that_does_not_start_at_k0():
    with pytest.raises(ValueError, match="k = 0"):
        optical.branch_validity(K + 0.1, 1e6 + K, 1e6 + K, (0.01,), 1.0)


def _crossing_line():
    """Three branches with hand-chosen orthogonal modes (unit mass): acoustic ``w = k`` (mode e3), optical A
    ``w = 1 + k`` (mode e1, the lowest at k = 0) and optical B ``w = 2 - k/2`` (mode e2), which A crosses at
    ``k = 2/3``; the arrays are sorted per wave vector as an eigensolver returns them."""
    k = np.linspace(0.0, 1.5, 16)       # 2/3 is not sampled: no exact tie
    w = np.stack([k, 1.0 + k, 2.0 - 0.5 * k], axis=1)
    E = np.eye(3)[:, [2, 0, 1]]          # column b: the mode of branch b
    order = np.argsort(w, axis=1)
    omega = np.take_along_axis(w, order, axis=1)
    modes = np.stack([E[:, o] for o in order])
    return k, omega, modes


def test_the_followed_optical_branch_is_the_one_whose_mode_continues_through_a_crossing():
    k, omega, modes = _crossing_line()
    br = optical.follow_optical(omega, modes, np.ones(3), k)
    np.testing.assert_allclose(br.omega, 1.0 + k, rtol=0, atol=1e-15)   # optical A by hand, not the sorted one
    assert br.cutoff == 1.0 and br.multiplicity == 1
    # the sorted second branch turns at the crossing: past 2/3 it is B
    assert np.max(np.abs(omega[:, 1] - (1.0 + k))) > 0.5
    assert br.min_overlap == pytest.approx(1.0, abs=1e-15)               # orthogonal fixed modes: overlaps 0 or 1


def test_a_degenerate_cutoff_follows_every_member_and_takes_the_lowest():
    # a doubly degenerate k = 0 cut-off (w = 1) that splits into 1 + k (mode e1) and 1 + 2k (mode e2); at k = 0 the
    # solver returned the basis rotated by 45 degrees, so neither member is a branch by itself
    k = np.linspace(0.0, 1.0, 11)
    omega = np.stack([k, 1.0 + k, 1.0 + 2.0 * k], axis=1)
    modes = np.stack([np.eye(3)[:, [2, 0, 1]]] * k.size)
    c = np.sqrt(0.5)
    modes[0][:, 1:] = np.array([[c, c], [c, -c], [0.0, 0.0]])
    br = optical.follow_optical(omega, modes, np.ones(3), k)
    assert br.multiplicity == 2 and br.members == (1, 2)
    np.testing.assert_allclose(br.omega, 1.0 + k, rtol=0, atol=1e-15)   # the lower of the two, by hand


def test_lowest_optical_skips_the_zero_modes_and_refuses_an_all_zero_spectrum():
    assert optical.lowest_optical(np.array([0.0, 1e-7, 3.0, 5.0])) == (2,)       # 1e-7^2 / 25 below ZERO_TOL
    with pytest.raises(ValueError, match="no nonzero frequency"):
        optical.lowest_optical(np.zeros(3))
    assert optical.lowest_optical(np.zeros(3), candidates=np.array([1, 2]), nonzero=False) == (1, 2)


M_DISK = 2650.0 * 1e-15 * np.pi * 0.5**2     # kN s^2/mm: rho pi R^2 t, d = 1 mm, t = 1 mm (docs/dispersion.md)


@pytest.mark.parametrize("G", [0.0, 4.375])
def test_hexagonal_rotational_cutoff_by_hand(G):
    """The uniform rotation ``w`` of the hexagonal lattice slides each contact by ``delta_s = -(R + R) w = -d w``
    and leaves ``theta = 0``, so ``G`` does not enter; each grain has 6 contacts, each shared by two grains:
    energy per grain ``3 * 1/2 K_s d^2 w^2``, rotary inertia ``I = m R^2/2 = m d^2/8``:
    ``omega^2 = 3 K_s d^2 / I = 24 K_s / m``."""
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion

    bs = bloch_system(hexagonal(1, 2), k_n=17.5, k_s=8.75, G=G)
    res = dispersion(None, np.zeros((1, 2)), bloch=bs, n_branches=6, k_n=17.5, k_s=8.75, return_modes=True,
                     method="dense")
    # the uniform rotation: the k = 0 mode (U^H M U = 1) with the largest weight |sum_g I_g W_g|^2 / sum_g I_g; the
    # 2-grain cell also has the staggered rotation, another pure rotation
    rows = bs.kind == 2
    weight = np.abs(bs.mass[rows] @ res.modes[0][rows]) ** 2 / bs.mass[rows].sum()
    rot = int(np.argmax(weight))
    assert weight[rot] == pytest.approx(1.0, abs=1e-12)   # the uniform rotation itself (dense eigh round-off)
    # 6x6 dense Hermitian eigenproblem: omega^2 to a few ulps of the largest eigenvalue (1e-12 covers it)
    assert res.omega[0, rot] == pytest.approx(np.sqrt(24 * 8.75 / M_DISK), rel=1e-12)


def test_hexagonal_lowest_optical_branch_is_the_folded_M_point_mode_by_hand():
    """The 2-grain cell (d x sqrt3 d) folds the primitive lattice's M point ``q = (0, 2 pi / (sqrt3 d))`` onto
    ``k = 0``.  With central springs only, ``q.l = 0`` for ``l = (d, 0)`` and ``pi`` for the two others, so the
    dynamical matrix is ``(2 K_n / m) sum (1 - cos q.l) n n = (K_n/m) diag(2, 6)``: the lowest optical cut-off is
    ``sqrt(2 K_n / m)``."""
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.mechanics.dispersion import bloch_system, direction, dispersion

    bs = bloch_system(hexagonal(1, 2), k_n=17.5, k_s=0.0)
    kv = direction(0.0, np.pi, 12)
    res = dispersion(None, kv, bloch=bs, n_branches=bs.n_dofs, k_n=17.5, k_s=0.0, return_modes=True, method="dense")
    br = optical.discrete_optical(res, bs.mass, np.hypot(kv[:, 0], kv[:, 1]))
    assert br.cutoff == pytest.approx(np.sqrt(2 * 17.5 / M_DISK), rel=1e-12)   # 4x4 dense eigh round-off
    assert br.multiplicity == 1


def test_study_carries_the_optical_entries_beside_the_acoustic_validity():
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.mechanics.wave_models import study

    r = study(hexagonal(1, 2), k_n=17.5, k_s=0.0, directions_deg=(0.0,), models=("cauchy", "micromorphic"), n_k=12)
    e = r["directions"][0]
    opt = e["optical"]
    assert opt["discrete"]["cutoff_rad_s"] == pytest.approx(np.sqrt(2 * 17.5 / M_DISK), rel=1e-12)   # by hand, above
    assert opt["models"]["cauchy"] == {"validity": None, "null": optical.NO_OPTICAL_REASON}
    assert set(e["models"]["cauchy"]) == {"omega", "validity", "stable"}    # the acoustic entry is unchanged
    mic = opt["models"]["micromorphic"]
    # the paper protocol's C^m vanishes on the hexagonal cell (Table 1, assembly A): its optical cut-off is 0
    assert mic["cutoff_rad_s"] == pytest.approx(0.0, abs=1e-6 * mic["discrete_cutoff_rad_s"])
    assert all(v["null"] == optical.CUTOFF_REASON for v in mic["validity"])


def test_cli_dispersion_json_and_text_show_the_optical_branch(capsys):
    import json

    from grainmech.runtime.cli import main

    args = ["dispersion", "--assembly", "A", "--nk", "8", "--direction", "0", "--ks", "0", "--models", "cauchy,micromorphic"]
    assert main(args + ["--json"]) == 0
    opt = json.loads(capsys.readouterr().out)["directions"][0]["optical"]
    # A with central springs only is the hexagonal(1, 2) cell: the folded M-point cut-off sqrt(2 K_n / m), by hand
    assert opt["discrete"]["cutoff_rad_s"] == pytest.approx(np.sqrt(2 * 17.5 / M_DISK), rel=1e-12)
    assert opt["models"]["cauchy"]["null"] == optical.NO_OPTICAL_REASON
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "lowest optical branch: cut-off 4.1008e+06 rad/s" in text     # sqrt(2 * 17.5 / M_DISK) to 5 digits
