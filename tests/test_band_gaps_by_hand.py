"""Band gaps (runtime/mechanics/band_gaps.py) against closed forms, hand-made spectra and an independent dense
Bloch computation of the hexagonal lattice with rotating grains."""

import numpy as np
import pytest

from grainmech.runtime.mechanics import band_gaps as bg


def diatomic(q, K=1.0, m=1.0, M=3.0, a=1.0):
    """The 1-D diatomic chain (masses m, M alternating, springs K, period a): ``omega^2 = K s +- K sqrt(s^2 -
    4 sin^2(q a/2) / (m M))``, ``s = 1/m + 1/M``; [len(q), 2] ascending."""
    s = 1.0 / m + 1.0 / M
    r = np.sqrt(s**2 - 4.0 * np.sin(q * a / 2.0) ** 2 / (m * M))
    return np.sqrt(np.stack([K * (s - r), K * (s + r)], axis=1))


def test_diatomic_chain_gap_between_sqrt_2K_over_M_and_sqrt_2K_over_m():
    q = np.linspace(0.0, np.pi, 65)            # the zone boundary q = pi/a sampled: both edges are samples
    gaps = bg.gaps(diatomic(q))
    assert len(gaps) == 1 and gaps[0].below == 0
    # closed form: the acoustic top sqrt(2K/M), the optical bottom sqrt(2K/m), both at q = pi/a; the chain's formula
    # at sin = 1 has round-off of a few ulps (1e-14 covers it)
    assert gaps[0].lower == pytest.approx(np.sqrt(2.0 / 3.0), rel=1e-14)
    assert gaps[0].upper == pytest.approx(np.sqrt(2.0), rel=1e-14)
    assert gaps[0].resolved


def test_an_unsampled_zone_boundary_leaves_the_true_edges_within_the_stated_uncertainty():
    q = np.linspace(0.0, np.pi * (1.0 - 1.0 / 40.0), 40)   # stops one step short of the zone boundary
    g = bg.gaps(diatomic(q))[0]
    assert np.sqrt(2.0 / 3.0) - g.lower <= g.lower_uncertainty      # the true top lies above the sampled one
    assert g.upper - np.sqrt(2.0) <= g.upper_uncertainty            # the true bottom lies below the sampled one
    assert np.sqrt(2.0 / 3.0) > g.lower and g.upper > np.sqrt(2.0)


def test_an_empty_interval_constructed_by_hand():
    # two directions, three bands: band 1 reaches 5 (direction 1) and band 2 comes down to 7 (direction 0)
    w = np.array([[[0.0, 2.0, 7.5], [1.0, 3.0, 7.0], [2.0, 4.0, 9.0]],
                  [[0.0, 2.5, 8.0], [1.0, 4.5, 8.0], [1.5, 5.0, 9.0]]])
    gaps = bg.gaps(w)
    assert len(gaps) == 1
    g = gaps[0]
    assert (g.below, g.lower, g.upper) == (1, 5.0, 7.0)
    # uncertainties by hand: band 1's maximum 5.0 at (1, 2): neighbours 4.5 (k) and 4.0 (direction) -> 1.0;
    # band 2's minimum 7.0 at (0, 1): neighbours 7.5, 9.0 (k), 8.0 (direction) -> 2.0
    assert (g.lower_uncertainty, g.upper_uncertainty) == (1.0, 2.0)
    assert g.resolved is False          # width 2 is not more than 1 + 2
    assert g.to_dict()["relative_width"] == pytest.approx(2.0 / 6.0, rel=1e-15)
    # per direction: direction 0 has 4 .. 7 (its bands 0 and 1 touch at 2.0: no gap), direction 1 has 1.5 .. 2.5
    # and 5 .. 8; over both, band 1 comes down to 2.0 where band 0 reaches 2.0, so the lower one is not complete
    per = bg.directional_gaps(w)
    assert [(x.lower, x.upper) for x in per[0]] == [(4.0, 7.0)]
    assert [(x.lower, x.upper) for x in per[1]] == [(1.5, 2.5), (5.0, 8.0)]


def test_a_spectrum_without_gaps_gives_none():
    q = np.linspace(0.0, np.pi, 33)
    # the monatomic chain folded into a 2-site cell: its two bands meet at the fold without a gap ...
    w1 = 2.0 * np.abs(np.sin(q / 4.0))
    w2 = 2.0 * np.abs(np.sin((2 * np.pi - q) / 4.0))
    assert bg.gaps(np.stack([w1, w2], axis=1)) == []
    # ... and two directions whose bands overlap although each one alone has a gap
    a = np.stack([np.linspace(0, 1, 5), np.linspace(2, 3, 5)], axis=1)
    b = np.stack([np.linspace(0, 2.5, 5), np.linspace(2.6, 4, 5)], axis=1)
    assert bg.gaps(np.stack([a, b])) == []
    assert [len(x) for x in bg.directional_gaps(np.stack([a, b]))] == [1, 1]


def test_nan_is_no_branch_and_bad_input_is_refused():
    w = np.array([[0.0, np.nan], [1.0, np.nan], [2.0, 4.0]])
    assert [(g.lower, g.upper) for g in bg.gaps(w)] == [(2.0, 4.0)]
    with pytest.raises(ValueError, match="ascending"):
        bg.gaps(np.array([[1.0, 0.5]]))
    with pytest.raises(ValueError, match="non-negative"):
        bg.gaps(np.array([[-1.0, 0.5]]))
    with pytest.raises(ValueError, match="shape"):
        bg.gaps(np.zeros(3))


def test_compare_matches_misses_and_flags_spurious_gaps():
    d = [bg.Gap(0, 1.0, 2.0, 0.0, 0.0), bg.Gap(1, 5.0, 6.0, 0.0, 0.0)]
    m = [bg.Gap(0, 1.1, 1.9, 0.0, 0.0), bg.Gap(1, 3.0, 4.0, 0.0, 0.0), bg.Gap(2, 9.0, 9.5, 0.0, 0.0)]
    c = bg.compare(d, m, ceiling=8.0)
    assert len(c["matched"]) == 1
    assert c["matched"][0]["lower_relative_error"] == pytest.approx(0.1, rel=1e-14)    # (1.1 - 1) / 1
    assert c["matched"][0]["upper_relative_error"] == pytest.approx(-0.05, rel=1e-14)  # (1.9 - 2) / 2
    assert c["matched"][0]["width_ratio"] == pytest.approx(0.8, rel=1e-14)
    assert [g["lower_rad_s"] for g in c["missed"]] == [5.0]
    assert [g["lower_rad_s"] for g in c["spurious"]] == [3.0]      # 9.0 lies above the ceiling: not compared


# --- an independent dense Bloch computation: the primitive hexagonal lattice with rotating grains --------------

KN, KS, G, D, R = 17.5, 8.75, 4.375, 1.0, 0.5
MASS = 2650.0 * 1e-15 * np.pi * R**2          # kN s^2/mm (docs/dispersion.md, "Units")
INERTIA = MASS * R**2 / 2.0


def primitive_hexagonal_bands(n=60):
    """The 3 bands of the 1-grain hexagonal lattice on an n x n grid of its reciprocal cell, written contact by
    contact apart from the code: neighbour ``l = d (cos 60c, sin 60c)``, ``p = exp(i k.l)``, the contact's
    ``(delta_n, delta_s, theta)`` rows ``[n (p - 1), s (p - 1), -R (1 + p)]`` and ``[0, 0, p - 1]``,
    ``K = 1/2 sum_c B^H diag(K_n, K_s, G) B`` over the 6 neighbours (each contact counted from both grains)."""
    a = np.array([[D, D / 2.0], [0.0, np.sqrt(3.0) / 2.0 * D]])
    b = 2.0 * np.pi * np.linalg.inv(a).T
    Mh = np.diag(1.0 / np.sqrt([MASS, MASS, INERTIA]))
    out = np.empty((n, n, 3))
    for i in range(n):
        for j in range(n):
            k = b @ np.array([i / n, j / n])
            Kk = np.zeros((3, 3), dtype=complex)
            for c in range(6):
                t = np.pi / 3.0 * c
                nn, ss = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
                p = np.exp(1j * D * (k @ nn))
                B = np.array([[nn[0] * (p - 1), nn[1] * (p - 1), 0.0], [ss[0] * (p - 1), ss[1] * (p - 1), -R * (1 + p)],
                              [0.0, 0.0, p - 1]])
                Kk += 0.5 * B.conj().T @ np.diag([KN, KS, G]) @ B
            out[i, j] = np.sqrt(np.clip(np.linalg.eigvalsh(Mh @ Kk @ Mh), 0.0, None))
    return out


def test_hexagonal_lattice_with_rotations_gap_against_an_independent_dense_computation():
    from grainmech.runtime.assembly import hexagonal
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary
    from grainmech.runtime.mechanics.dispersion import bloch_system, direction, dispersion

    ref = primitive_hexagonal_bands()
    # the reference's own resolution: the largest change of band 1 (2) from its grid maximum (minimum) to the
    # neighbouring grid points (the grid is periodic over the reciprocal cell)
    def grid_edge(band, pick):
        i, j = np.unravel_index(pick(band), band.shape)
        near = [band[(i + di) % band.shape[0], (j + dj) % band.shape[1]] for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        return band[i, j], max(abs(x - band[i, j]) for x in near)

    top, top_unc = grid_edge(ref[..., 1], np.argmax)
    bottom, bottom_unc = grid_edge(ref[..., 2], np.argmin)

    # the code: the 2-grain cell (which folds the same bands: a complete gap does not depend on the cell), rays
    # from k = 0 to its zone boundary every 15 deg
    bs = bloch_system(hexagonal(1, 2), k_n=KN, k_s=KS, G=G)
    rec = reciprocal(bs.cell)
    w = []
    for ang in np.arange(0.0, 180.0, 15.0):
        t = np.deg2rad(ang)
        kv = direction(ang, zone_boundary(rec, (np.cos(t), np.sin(t))), 24)
        w.append(dispersion(None, kv, bloch=bs, n_branches=6, k_n=KN, k_s=KS, G=G, method="dense").omega)
    gaps = bg.gaps(np.stack(w))
    assert len(gaps) == 1 and gaps[0].below == 3      # the 2-grain cell's bands 3 | 4: primitive bands 1 | 2
    g = gaps[0]
    # the upper edge is the rotational cut-off at k = 0, a sample of both: sqrt(24 K_s / m) by hand
    # (tests/test_optical_by_hand.py) and the reference, to the round-off of the two eigensolvers
    assert g.upper == pytest.approx(np.sqrt(24 * KS / MASS), rel=1e-12)
    assert bottom == pytest.approx(np.sqrt(24 * KS / MASS), rel=1e-12)
    # the lower edge lies inside the zone: the two samplings agree within their stated resolutions
    assert abs(g.lower - top) <= g.lower_uncertainty + top_unc
    assert g.resolved


# ---------------------------------------------------------------- the records and refusals word for word

def test_a_gaps_record_word_for_word():
    g = bg.Gap(2, 4.0, 6.0, 0.25, 0.5)
    assert g.to_dict() == {"between_bands": [2, 3], "lower_rad_s": 4.0, "upper_rad_s": 6.0, "width_rad_s": 2.0,
                           "relative_width": 0.4, "lower_uncertainty_rad_s": 0.25, "upper_uncertainty_rad_s": 0.5,
                           "resolved": True}


@pytest.mark.parametrize("omega, words", [
    ([["a", "b"]], "omega must be a numeric array [n_directions, m, n_branches] in rad/s"),
    (np.zeros((1, 1, 1, 1)), "omega must have shape [n_directions, m, n_branches] (or [m, n_branches] for one line), "
                             "got [1, 1, 1, 1]"),
    ([[1.0, np.inf]], "omega must hold finite non-negative frequencies (NaN where no wave propagates)"),
    ([[1.0, -1.0]], "omega must hold finite non-negative frequencies (NaN where no wave propagates)"),
    ([[2.0, 1.0]], "omega must be ascending over the branches at each wave vector (sorted bands)"),
])
def test_refusals_word_for_word(omega, words):
    with pytest.raises(ValueError) as e:
        bg.gaps(omega)
    assert str(e.value) == words


def test_ascending_is_checked_over_the_branches_only_and_nan_is_no_branch():
    # descending along k (axis 1) or over directions (axis 0) is allowed; only the branch axis must ascend
    w = np.array([[[1.0, 5.0], [0.5, 4.0]], [[0.9, 4.5], [0.4, 3.0]]])
    assert [(g.lower, g.upper) for g in bg.gaps(w)] == [(1.0, 3.0)]
    with np.errstate(all="raise"):                   # NaN beside a number: no warning escapes the check
        assert bg.gaps([[1.0, np.nan], [1.0, 2.0]])[0].upper == 2.0


def test_the_top_is_the_highest_sampled_frequency_nan_ignored():
    assert bg.top([[[1.0, np.nan], [2.0, 7.5]]]) == 7.5
    with pytest.raises(ValueError, match="ascending"):
        bg.top([[2.0, 1.0]])


def test_edge_uncertainty_reads_the_four_neighbours_in_both_axes():
    # the top of band 0 at (direction 1, wave vector 0): its neighbours are (1, 1) and (0, 0), (2, 0)
    band0 = np.array([[1.0, 0.2, 0.1], [3.0, 2.0, 0.5], [2.5, 0.1, 0.0]])
    band1 = np.full((3, 3), 10.0)
    band1[2, 2] = 6.0                                # the bottom of band 1 at the last corner
    w = np.stack([band0, band1], axis=2)
    (g,) = bg.gaps(w)
    assert (g.lower, g.upper) == (3.0, 6.0)
    assert g.lower_uncertainty == 2.0                 # |1.0 - 3.0| from (0, 0), larger than 1.0 and 0.5
    assert g.upper_uncertainty == 4.0                 # the corner's neighbours (2, 1) and (1, 2): 10 - 6
    # a single sample has no neighbour: uncertainty 0
    (one,) = bg.gaps([[[1.0, 2.0]]])
    assert one.lower_uncertainty == 0.0 and one.upper_uncertainty == 0.0


def test_edge_at_the_first_wave_vector_of_the_last_direction():
    band0 = np.array([[0.1, 0.2], [0.3, 0.4], [5.0, 0.5]])   # top at (2, 0): neighbours (2, 1) and (1, 0)
    w = np.stack([band0, np.full((3, 2), 9.0)], axis=2)
    (g,) = bg.gaps(w)
    assert g.lower == 5.0 and g.lower_uncertainty == 4.7


def test_compare_by_hand():
    d1, d2 = bg.Gap(0, 4.0, 6.0, 0.0, 0.0), bg.Gap(3, 8.0, 9.0, 0.0, 0.0)
    above = bg.Gap(5, 10.0, 11.0, 0.0, 0.0)                   # starts at the ceiling: not compared
    m_small, m_big = bg.Gap(0, 3.0, 4.5, 0.0, 0.0), bg.Gap(1, 5.0, 7.0, 0.0, 0.0)   # overlaps 0.5 and 1.0
    touching = bg.Gap(2, 6.0, 6.5, 0.0, 0.0)                  # meets d1 at one point: overlap 0, spurious
    r = bg.compare([d1, d2, above], [m_small, m_big, touching, bg.Gap(9, 10.0, 12.0, 0.0, 0.0)], ceiling=10.0)
    assert r["ceiling_rad_s"] == 10.0
    assert r["matched"] == [{"discrete": d1.to_dict(), "model": m_big.to_dict(), "lower_relative_error": 0.25,
                             "upper_relative_error": 1.0 / 6.0, "width_ratio": 1.0}]
    assert r["missed"] == [d2.to_dict()]
    # m_small overlaps d1 (which took m_big): not matched and not spurious; the touching one is spurious
    assert r["spurious"] == [touching.to_dict()]
    # a model gap that only touches a discrete gap does not match it
    assert bg.compare([d1], [touching], 10.0)["missed"] == [d1.to_dict()]
    # a narrower model gap: width ratio h / g, lower error relative to the discrete lower edge
    (m,) = bg.compare([d1], [bg.Gap(0, 4.5, 5.5, 0.0, 0.0)], 10.0)["matched"]
    assert (m["width_ratio"], m["lower_relative_error"], m["upper_relative_error"]) == (0.5, 0.125, -0.5 / 6.0)


def test_compare_takes_the_largest_overlap_in_any_order_and_goes_on_after_a_miss():
    d1, d2 = bg.Gap(0, 4.0, 6.0, 0.0, 0.0), bg.Gap(3, 8.0, 9.0, 0.0, 0.0)
    m_small, m_big = bg.Gap(0, 3.0, 4.5, 0.0, 0.0), bg.Gap(1, 5.0, 7.0, 0.0, 0.0)
    for models in ([m_small, m_big], [m_big, m_small]):
        r = bg.compare([d2, d1], models, ceiling=10.0)       # the missed gap first: the matched one still found
        assert [m["model"] for m in r["matched"]] == [m_big.to_dict()] and r["missed"] == [d2.to_dict()]
        assert r["spurious"] == []


def test_edge_uncertainty_from_the_next_direction():
    # the top of band 0 at (0, 1): its largest change is to the next direction's sample (1, 1)
    band0 = np.array([[0.9, 1.0, 0.95], [0.1, 0.2, 0.3]])
    w = np.stack([band0, np.full((2, 3), 5.0)], axis=2)
    (g,) = bg.gaps(w)
    assert g.lower == 1.0 and g.lower_uncertainty == pytest.approx(0.8, abs=1e-15)
