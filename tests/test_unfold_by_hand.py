"""runtime/mechanics/unfold.py on inputs made by hand: a stand-in Bloch system with a diagonal stiffness (its modes
are the unit vectors, so every weight is a fraction written out here), the rule that says a range stopped at a
branch's end, the study's record of a lattice scaled to d = 2 mm (its keys, units, wave numbers and density by
hand), and the exact words of the refusals."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp

from grainmech.runtime.assembly import Assembly, hexagonal, paper_assembly
from grainmech.runtime.mechanics import unfold
from grainmech.runtime.mechanics.dispersion import THICKNESS, bloch_system

K_N = 17.5
EPS = np.finfo(float).eps


def stand_in(diagonal, mass=None):
    """Four grains (u1, u2 each, no rotation) with the stiffness ``diag(diagonal)`` at every k: the modes are the
    unit vectors, and a probe ``e`` has the weight ``m_a e_i^2 / sum m`` on the mode of grain a's DOF i."""
    diagonal = np.asarray(diagonal, dtype=float)
    mass = np.ones(8) if mass is None else np.asarray(mass, dtype=float)
    return SimpleNamespace(dim=2, n_dofs=8, kind=np.tile([0, 1], 4), mass=mass,
                           K=lambda k: sp.diags(diagonal * mass).tocsr())      # M^-1/2 K M^-1/2 = diag(diagonal)


def test_weights_on_unit_modes_are_the_grains_shares():
    bs = stand_in([1.0, 3.0, 1.0, 4.0, 2.0, 5.0, 2.0, 6.0])
    q = unfold.probes(bs, np.array([[1.0, 0.0], [0.6, 0.8]]))
    np.testing.assert_array_equal(q[:, 0], [0.5, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5, 0.0])     # 1 / sqrt(4)
    omega, w = unfold.weights(bs, np.array([0.3, 0.0]), q)
    np.testing.assert_allclose(omega ** 2, [1, 1, 2, 2, 3, 4, 5, 6], rtol=4 * EPS, atol=0)
    # x probe: the two levels 1 and 2 each hold two grains' u1, 1/4 each; the y probe 0.8^2 / 4 = 0.16 per grain
    np.testing.assert_allclose(w[:, 0], [0.5, 0.5, 0.5, 0.5, 0, 0, 0, 0], rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(w[:, 1], [0.18, 0.18, 0.18, 0.18, 0.16, 0.16, 0.16, 0.16], rtol=0, atol=4 * EPS)


def test_a_weight_of_exactly_one_half_is_not_dominant():
    """Two levels of the x probe each with exactly 1/2 (1/4 + 1/4, no rounding): no mode holds more than half, so
    the branch ends at the first k; the y probe has a mode with 1 / 4 + 3 / 4 = 1 (one level of four grains' u2)."""
    bs = stand_in([1.0, 3.0, 1.0, 3.0, 2.0, 3.0, 2.0, 3.0])
    r = unfold.unfolded_branches(bs, np.array([[0.1, 0.0], [0.2, 0.0]]), np.eye(2))
    np.testing.assert_array_equal(r["weight"][:, 0], [0.5, 0.5])
    assert np.isnan(r["omega"][:, 0]).all() and r["end_k"][0] == 0.1
    np.testing.assert_array_equal(r["omega_max_weight"][:, 0], [1.0, 1.0])      # the first of the tied levels
    np.testing.assert_allclose(r["weight"][:, 1], 1.0, rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(r["omega"][:, 1], math.sqrt(3.0), rtol=2 * EPS)
    assert r["end_k"][1] is None


def test_unequal_masses_weigh_the_grains():
    """Masses 1, 1, 3, 3 (per grain, both DOFs): the x probe's weight on grain a's u1 is m_a / 8."""
    mass = np.repeat([1.0, 1.0, 3.0, 3.0], 2)
    bs = stand_in([1.0, 5.0, 2.0, 6.0, 3.0, 7.0, 4.0, 8.0], mass)
    _, w = unfold.weights(bs, np.array([0.0, 0.5]), unfold.probes(bs, np.array([[1.0, 0.0]])))
    np.testing.assert_allclose(w[:, 0], [1 / 8, 1 / 8, 3 / 8, 3 / 8, 0, 0, 0, 0], rtol=0, atol=8 * EPS)


def test_a_zero_mode_has_omega_zero_and_round_off_negatives_are_clipped():
    floor = 64 * 8 * EPS * 6.0                  # the eigensolver's round-off allowance at |lambda|max = 6
    bs = stand_in([0.0, 3.0, -0.5 * floor, 4.0, 2.0, 5.0, 2.0, 6.0])
    omega, _ = unfold.weights(bs, np.array([0.1, 0.0]), unfold.probes(bs, np.eye(2)))
    assert omega[0] == 0.0 and omega[1] == 0.0


def test_a_negative_omega2_at_the_allowance_itself_is_clipped():
    # 64 n eps |lambda|max = 6 * 2^-43 exactly, and a diagonal matrix's eigenvalues are its entries, unrounded
    floor = 64 * 8 * EPS * 6.0
    bs = stand_in([-floor, 3.0, 1.0, 4.0, 2.0, 5.0, 2.0, 6.0])
    omega, _ = unfold.weights(bs, np.array([0.1, 0.0]), unfold.probes(bs, np.eye(2)))
    assert omega[0] == 0.0


def test_the_allowance_scales_with_the_largest_omega2_even_below_one():
    """Entries of order 1e-3 (rad/s)^2: the allowance is 64 n eps 6e-3, so -1.5 times that is refused."""
    floor = 64 * 8 * EPS * 6e-3
    bs = stand_in(np.array([-1.5 * floor / 1e-3, 3.0, 1.0, 4.0, 2.0, 5.0, 2.0, 6.0]) * 1e-3)
    with pytest.raises(FloatingPointError, match="negative beyond round-off"):
        unfold.weights(bs, np.array([0.1, 0.0]), unfold.probes(bs, np.eye(2)))


@pytest.mark.parametrize("low", [-2.0, -1.5, -1.0078125])      # the last: 64.5 / 64 of the allowance
def test_a_negative_omega2_beyond_round_off_is_refused(low):
    floor = 64 * 8 * EPS * 6.0
    bs = stand_in([low * floor, 3.0, 1.0, 4.0, 2.0, 5.0, 2.0, 6.0])
    with pytest.raises(FloatingPointError) as e:
        unfold.weights(bs, np.array([0.25, 0.5]), unfold.probes(bs, np.eye(2)))
    assert str(e.value) == (f"Bloch omega^2 at k = [0.25, 0.5] /mm: min {low * floor:.3e} is negative beyond "
                            "round-off or not finite: the stiffness is not positive semi-definite")


def test_a_non_finite_omega2_is_refused():
    bs = stand_in([np.inf, 3.0, 1.0, 4.0, 2.0, 5.0, 2.0, 6.0])
    with pytest.raises((FloatingPointError, np.linalg.LinAlgError, ValueError)):
        unfold.weights(bs, np.array([0.25, 0.5]), unfold.probes(bs, np.eye(2)))


def test_level_sums_at_a_split_equal_to_the_tolerance():
    # 1.5 - 1.0 = 0.5 exactly: a split equal to the tolerance joins the level, one above it does not
    w = np.array([[0.25], [0.5], [0.125]])
    np.testing.assert_array_equal(unfold.level_sums(np.array([0.0, 1.0, 1.5]), w, 0.5)[:, 0], [0.25, 0.625, 0.625])
    np.testing.assert_array_equal(unfold.level_sums(np.array([0.0, 1.0, 1.5]), w, 0.25)[:, 0], [0.25, 0.5, 0.125])


@pytest.mark.parametrize("k_last, first_end, expected", [
    (0.2, 0.3, True),               # the next |k| (0.3) is the first end
    (0.2, 0.25, True),              # ... or past it
    (0.2, 0.4, False),              # the model missed at 0.3, before the end at 0.4
    (0.3, 0.5, False),              # missed at 0.4; an end at the |k| after (0.5) does not count
    (0.5, 0.1, False),              # the whole line within tolerance: nothing after its last |k|
    (0.2, None, False),             # no branch ends
    (float("nan"), 0.1, True),      # a miss at the first |k|, which is an end
    (float("nan"), 0.2, False),     # a miss at the first |k|, before the end
])
def test_stopped_by_end_by_hand(k_last, first_end, expected):
    k = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    assert unfold.stopped_by_end(k, k_last, first_end) is expected


def scaled(asm, s: float) -> Assembly:
    return Assembly(centres=asm.centres * s, radii=asm.radii * s, cell=asm.cell * s, name=f"{asm.name} x{s:g}")


def test_the_study_record_of_a_scaled_lattice_by_hand():
    """The lattice with d = 2 mm (K_s = 0, one direction, n_k = 5): k_max = 2 pi / (2 d) = pi/2 per mm, the wave
    numbers j k_max / 4, the density rho pi R^2 t / (cell area / 2) per grain, the branches the one-grain lattice's
    at bond length 2, and the keys of the record."""
    from test_unfold import lattice_omega2

    asm = scaled(hexagonal(1, 2), 2.0)
    rho = 1800.0
    r = unfold.study_unfolded(asm, k_n=K_N, k_s=0.0, rho=rho, directions_deg=(90.0,), n_k=5)
    assert set(r) == {"assembly", "units", "mean_diameter_mm", "rho_bar", "k_max", "dominant", "directions"}
    assert r["assembly"] == "hexagonal 1x2 x2" and r["units"] == {"k": "1/mm", "omega": "rad/s"}
    assert r["mean_diameter_mm"] == 2.0 and r["dominant"] == 0.5
    assert r["k_max"] == pytest.approx(math.pi / 2, rel=2 * EPS)
    area = abs(np.linalg.det(asm.cell))
    assert r["rho_bar"] == pytest.approx(rho * 2 * math.pi * 1.0 ** 2 * THICKNESS / (area * THICKNESS), rel=8 * EPS)
    (e,) = r["directions"]
    assert set(e) == {"angle_deg", "k", "omega_max_weight", "weight", "polarisations", "end_k", "end_wavelength_d",
                      "models"}
    assert e["angle_deg"] == 90.0
    np.testing.assert_allclose(e["k"], [math.pi / 8 * j for j in (1, 2, 3, 4)], rtol=4 * EPS, atol=0)
    assert e["end_k"] == [None, None] and e["end_wavelength_d"] == [None, None]
    mass = rho * 1e-15 * math.pi * 1.0 ** 2 * THICKNESS          # kg/m^3 = 1e-15 kN s^2/mm^4, times mm^3
    kv = np.asarray(e["k"])[:, None] * np.array([0.0, 1.0])
    exact = lattice_omega2(kv, K_N, mass, d=2.0)
    np.testing.assert_allclose(np.sort(np.asarray(e["omega_max_weight"]) ** 2, axis=1), exact, rtol=1e-12)
    # along x2 (a mirror line) the long-wave polarisations are x1 (transverse, lower c) and x2
    np.testing.assert_allclose(np.abs(e["polarisations"]), [[1.0, 0.0], [0.0, 1.0]], rtol=0, atol=1e-12)
    assert set(e["models"]) == set(unfold.MODELS)
    for m in unfold.MODELS:
        assert set(e["models"][m]) == {"omega", "validity"} and len(e["models"][m]["omega"]) == 4
        assert [v["tol"] for v in e["models"][m]["validity"]] == [0.01, 0.05]


def test_the_branch_ends_as_wavelengths_in_diameters():
    """Assembly B scaled to twice its size: each end's wavelength is 2 pi / (end_k d_mean), d_mean the mean of the
    scaled diameters."""
    asm = scaled(paper_assembly("B"), 2.0)
    r = unfold.study_unfolded(asm, k_n=K_N, k_s=8.75, directions_deg=(90.0,), n_k=24)
    d_mean = float(np.mean(2 * asm.radii))
    assert r["mean_diameter_mm"] == pytest.approx(d_mean, rel=4 * EPS)
    (e,) = r["directions"]
    assert all(x is not None for x in e["end_k"])
    for k_end, lam in zip(e["end_k"], e["end_wavelength_d"]):
        assert lam == pytest.approx(2 * math.pi / (k_end * d_mean), rel=4 * EPS)


def test_the_constants_reach_the_bloch_system():
    """k_ns, G and rho passed to the study give the branches of unfolded_branches on the Bloch system built with
    them (each changes the spectrum of B)."""
    asm = paper_assembly("B")
    kw = dict(k_n=K_N, k_s=8.75, k_ns=1.5, G=0.7, rho=2000.0)
    r = unfold.study_unfolded(asm, directions_deg=(30.0,), n_k=6, **kw)
    (e,) = r["directions"]
    kv = np.asarray(e["k"])[:, None] * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    direct = unfold.unfolded_branches(bloch_system(asm, **kw), kv, np.asarray(e["polarisations"]))
    np.testing.assert_allclose(e["omega_max_weight"], direct["omega_max_weight"], rtol=1e-12)
    for drop in ("k_ns", "G", "rho"):
        other = unfold.study_unfolded(asm, directions_deg=(30.0,), n_k=6, **{**kw, drop: {"rho": 2650.0}.get(drop, 0.0)})
        assert np.max(np.abs(np.asarray(other["directions"][0]["omega_max_weight"])
                             - np.asarray(e["omega_max_weight"]))) > 1e-6 * np.max(e["omega_max_weight"])


def test_the_default_line_has_95_wave_vectors_to_two_diameters():
    r = unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=0.0, directions_deg=(0.0,))
    k = r["directions"][0]["k"]
    assert len(k) == 95 and k[-1] == pytest.approx(math.pi, rel=2 * EPS)
    assert r["directions"][0]["models"]["cauchy"]["validity"][0]["tol"] == 0.01


def test_the_size_bound_admits_600_dofs():
    """200 grains with rotations (K_s > 0): 600 DOFs, the largest cell the dense study accepts."""
    r = unfold.study_unfolded(hexagonal(10, 20), k_n=K_N, k_s=8.75, directions_deg=(0.0,), n_k=2)
    assert len(r["directions"][0]["k"]) == 1


@pytest.mark.parametrize("n_k", [2, 4096])
def test_n_k_at_its_bounds_is_accepted(n_k, monkeypatch):
    # the wave vectors are not decomposed here: the branches are replaced by a stand-in that records the line
    seen = {}

    def fake(bs, kv, pol):
        seen["m"] = kv.shape[0]
        m = kv.shape[0]
        return {"k": np.linalg.norm(kv, axis=1), "omega": np.ones((m, 2)), "omega_max_weight": np.ones((m, 2)),
                "weight": np.ones((m, 2)), "end_k": [None, None]}

    monkeypatch.setattr(unfold, "unfolded_branches", fake)
    unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=0.0, directions_deg=(0.0,), n_k=n_k)
    assert seen["m"] == n_k - 1


@pytest.mark.parametrize("n_k", [1, 4097, True])
def test_n_k_outside_its_bounds_is_refused(n_k):
    with pytest.raises(ValueError) as e:
        unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=0.0, n_k=n_k)
    assert str(e.value) == f"n_k must be an integer in 2..4096, got {n_k!r}"


def test_the_refusals_words():
    from grainmech.runtime.assembly.spec import from_spec

    with pytest.raises(ValueError) as e:
        unfold.study_unfolded(from_spec("sc:1:1:1"), k_n=K_N, k_s=8.75, k_ns=0.5)
    assert str(e.value) == "k_ns must be 0 for spheres: a contact isotropic in its tangent plane has no K_ns"
    with pytest.raises(ValueError) as e:
        unfold.study_unfolded(hexagonal(1, 2), k_n=K_N, k_s=8.75, G_t=0.0)
    assert str(e.value) == "G_t (twisting) is for spheres; disks have one rotation and G only"
    with pytest.raises(ValueError) as e:
        unfold.study_unfolded(hexagonal(16, 14), k_n=K_N, k_s=8.75)
    assert str(e.value) == ("study_unfolded decomposes the Bloch matrix densely at every wave vector: 672 DOFs is a "
                            "cell for the spectral functions (spectral_validity), not for unfolding")
    with pytest.raises(ValueError) as e:
        unfold.unfolded_branches(bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0), np.zeros((1, 2)), np.eye(2))
    assert str(e.value) == ("every wave vector must be finite and nonzero: at k = 0 a plane wave is a rigid "
                            "translation, whose weight is shared by the zero modes")
    with pytest.raises(ValueError) as e:
        unfold.unfolded_branches(bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0), np.ones((2, 3)), np.eye(2))
    assert str(e.value) == "wavevectors must be [m, 2] with m >= 1, got shape (2, 3)"


def test_integer_wave_vectors_are_read_as_floats():
    bs = bloch_system(hexagonal(1, 2), k_n=K_N, k_s=0.0)
    a = unfold.unfolded_branches(bs, np.array([[1, 0], [2, 1]]), np.eye(2))
    b = unfold.unfolded_branches(bs, np.array([[1.0, 0.0], [2.0, 1.0]]), np.eye(2))
    np.testing.assert_array_equal(a["omega_max_weight"], b["omega_max_weight"])


def last_within(k, disc, model, tol):
    """The last |k| before the first one where any branch's relative error exceeds tol (or has no dominant mode),
    by a plain loop over the wave vectors."""
    last = None
    for kk, wd, wm in zip(k, disc, model):
        if any(not (w_d > 0) or abs(w_m - w_d) / w_d > tol for w_d, w_m in zip(wd, wm)):
            break
        last = kk
    return last


def test_a_sphere_study_judges_all_three_branches_and_passes_the_twisting_stiffness():
    """bcc with G = 0.3, G_t = 0.1 kN mm along [1,1,1]: the record's key is the direction; the branches are those of
    unfolded_branches on the Bloch system built with G_t (another G_t moves them); each range is the plain loop's
    over all three branches."""
    from grainmech.runtime.assembly.spec import from_spec

    asm = from_spec("bcc:1:1:1")
    r = unfold.study_unfolded(asm, k_n=K_N, k_s=8.75, G=0.3, G_t=0.1, directions=((1, 1, 1),), n_k=33)
    (e,) = r["directions"]
    assert e["direction"] == [1.0, 1.0, 1.0] and "angle_deg" not in e
    kv = np.asarray(e["k"])[:, None] * np.ones(3) / math.sqrt(3)
    direct = unfold.unfolded_branches(bloch_system(asm, k_n=K_N, k_s=8.75, G=0.3, G_t=0.1), kv,
                                      np.asarray(e["polarisations"]))
    np.testing.assert_allclose(e["omega_max_weight"], direct["omega_max_weight"], rtol=1e-12)
    other = unfold.study_unfolded(asm, k_n=K_N, k_s=8.75, G=0.3, G_t=0.3, directions=((1, 1, 1),), n_k=33)
    assert np.max(np.abs(np.asarray(other["directions"][0]["omega_max_weight"]) - np.asarray(e["omega_max_weight"]))) \
        > 1e-6 * np.max(e["omega_max_weight"])
    disc = np.where(np.asarray(e["weight"]) > unfold.DOMINANT, np.asarray(e["omega_max_weight"]), np.nan)
    for m in unfold.MODELS:
        for v in e["models"][m]["validity"]:
            assert v["k_per_mm"] == last_within(e["k"], disc, e["models"][m]["omega"], v["tol"])
