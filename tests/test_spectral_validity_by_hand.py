"""The pieces of the spectral validity study (runtime/mechanics/spectral_validity.py) on small arrays written out by
hand: the wave vectors along a direction of a rectangular cell to the edge of the search window, the model columns
of a Cauchy medium whose Christoffel matrix is diagonal and of an inertia gradient with hand-set long waves, the
decided rule at its boundaries, the Ioffe-Regel wave number."""

import re

import numpy as np
import pytest

from grainmech.runtime.mechanics import spectral_validity as sv
from grainmech.runtime.mechanics.dispersion import KG_PER_M3

# a rectangular cell of columns a_1 = (4, 0), a_2 = (0, 2) mm: reciprocal basis b_1 = (pi / 2, 0), b_2 = (0, pi)
CELL = np.array([[4.0, 0.0], [0.0, 2.0]])


def test_the_wave_vectors_are_multiples_of_the_shortest_reciprocal_vector_in_either_sense():
    # 1e-13: cos and sin of the angle in radians, a few ulps of numbers up to 3 pi / 2
    tol = dict(rtol=0, atol=1e-13)
    np.testing.assert_allclose(sv.direction_wavevectors(CELL, 0.0, 3),
                               [[np.pi / 2, 0], [np.pi, 0], [3 * np.pi / 2, 0]], **tol)
    np.testing.assert_allclose(sv.direction_wavevectors(CELL, 180.0, 1), [[-np.pi / 2, 0]], **tol)
    np.testing.assert_allclose(sv.direction_wavevectors(CELL, -90.0, 2), [[0, -np.pi], [0, -2 * np.pi]], **tol)
    # at 45 deg: i pi / 2 = j pi, first at (i, j) = (2, 1), not (4, 2)
    np.testing.assert_allclose(sv.direction_wavevectors(CELL, 45.0, 1), [[np.pi, np.pi]], **tol)
    np.testing.assert_allclose(sv.direction_wavevectors(CELL, 225.0, 1), [[-np.pi, -np.pi]], **tol)
    out = sv.direction_wavevectors(CELL, 90.0, np.int64(2))
    assert out.shape == (2, 2) and out.dtype == float


def test_the_search_window_reaches_64_basis_steps_and_no_further():
    # (i, j) = (+-64, 1): g = (+-32 pi, pi), angle atan2(1, +-32); (65, 1) and (-65, 1) lie outside
    for i in (64, -64):
        a = np.degrees(np.arctan2(1.0, i / 2))
        # 1e-12 relative: the angle's round trip through degrees, a few ulps of 32 pi
        np.testing.assert_allclose(sv.direction_wavevectors(CELL, a, 1), [[i * np.pi / 2, np.pi]], rtol=1e-12, atol=0)
    # (i, j) = (1, +-64): g = (pi / 2, +-64 pi) found, (1, +-65) not
    for j in (64, -64):
        a = np.degrees(np.arctan2(j, 0.5))
        np.testing.assert_allclose(sv.direction_wavevectors(CELL, a, 1), [[np.pi / 2, j * np.pi]], rtol=1e-12, atol=0)
    for j in (65, -65):
        with pytest.raises(ValueError, match="no reciprocal vector of the cell lies along"):
            sv.direction_wavevectors(CELL, np.degrees(np.arctan2(j, 0.5)), 1)
    for i in (65, -65):
        a = np.degrees(np.arctan2(1.0, i / 2))
        with pytest.raises(ValueError, match="^" + re.escape(f"no reciprocal vector of the cell lies along {a:g} deg "
                                                             "within 64 basis steps: a plane wave along it is not "
                                                             "periodic on the cell") + "$"):
            sv.direction_wavevectors(CELL, a, 1)


def test_the_alignment_test_is_relative_to_the_vector_length():
    # a cell of 4 um x 2 um: |g| ~ 1e3 / mm, where the round-off of g . n - |g| (~1e-13) exceeds an absolute 1e-12 / |g|
    small = CELL * 1e-3
    for i, j in ((2, 1), (1, 1), (64, 1), (3, 5)):
        g = np.array([i * np.pi / 2, j * np.pi]) * 1e3
        a = np.degrees(np.arctan2(g[1], g[0]))
        # 1e-12 relative: the angle's round trip through degrees
        np.testing.assert_allclose(sv.direction_wavevectors(small, a, 1), [g], rtol=1e-12, atol=0)


def test_p_max_is_accepted_from_1_to_10000_and_the_refusal_names_it():
    assert sv.direction_wavevectors(CELL, 0.0, 1).shape == (1, 2)
    far = sv.direction_wavevectors(CELL, 0.0, 10_000)
    # 1e-9: 10000 pi / 2 to a few ulps
    assert far.shape == (10_000, 2) and abs(far[-1, 0] - 5000 * np.pi) < 1e-9
    for bad, shown in ((0, "0"), (10_001, "10001"), (2.0, "2.0"), (-1, "-1"), ("3", "'3'")):
        with pytest.raises(ValueError, match="^" + re.escape(f"p_max must be an integer in 1..10000, got {shown}") + "$"):
            sv.direction_wavevectors(CELL, 0.0, bad)


# Cauchy medium with a diagonal C^M: along x_1 the Christoffel matrix is diag(C_11, C_33) k^2, along x_2
# diag(C_33, C_22) k^2, so omega = |k| sqrt(1e15 C / rho) (GPa, 1/mm, kg/m^3: 1e9 * 1e6)
RHO = 1000.0


def test_cauchy_columns_put_the_longitudinal_branch_second_when_it_is_the_upper():
    C = np.diag([4.0, 4.0, 1.0])                 # C_11 = C_22 = 4 GPa, shear 1 GPa: L the faster
    kv = np.array([[0.5, 0.0], [1.0, 0.0]])
    w, share = sv.model_columns("cauchy", {"C_M": C}, kv, RHO)
    # sqrt(1e15 * 1 / 1000) = 1e6, sqrt(1e15 * 4 / 1000) = 2e6 rad/s per 1/mm; 1e-9 relative: eigh's round-off
    np.testing.assert_allclose(w, [[0.5e6, 1e6], [1e6, 2e6]], rtol=1e-9, atol=0)
    assert isinstance(share, float) and abs(share - 1.0) < 1e-12    # the upper eigenvector is n itself
    # the opposite direction: the same branches and share (the eigenvector's sign, +-n, does not enter its square)
    w, share = sv.model_columns("cauchy", {"C_M": C}, -kv, RHO)
    np.testing.assert_allclose(w, [[0.5e6, 1e6], [1e6, 2e6]], rtol=1e-9, atol=0)
    assert abs(share - 1.0) < 1e-12


def test_cauchy_columns_are_swapped_when_the_transverse_branch_is_the_upper():
    C = np.diag([1.0, 1.0, 4.0])                 # shear stiffer than the normal: T the faster
    kv = np.array([[0.0, 0.25], [0.0, 0.5]])     # along x_2
    w, share = sv.model_columns("cauchy", {"C_M": C}, kv, RHO)
    # columns (transverse, longitudinal) = (2e6 |k|, 1e6 |k|); 1e-9 relative as above
    np.testing.assert_allclose(w, [[0.5e6, 0.25e6], [1e6, 0.5e6]], rtol=1e-9, atol=0)
    assert abs(share) < 1e-12                    # the upper eigenvector is x_1, normal to n


class _LongWaves:
    """Hand-set long waves: c = (1, 4) GPa, d = (-2, 1) kN along every direction (l^2 = 2 mm^2 and 0)."""

    def coefficients(self, n):
        m = len(n)
        return np.tile([1.0, 4.0], (m, 1)), np.tile([-2.0, 1.0], (m, 1))


def test_inertia_gradient_columns_are_its_long_wave_branches_in_the_cauchy_order():
    C = np.diag([4.0, 4.0, 1.0])
    kv = np.array([[1.0, 0.0], [2.0, 0.0]])
    rho_bar = 2.0
    w, share = sv.model_columns("inertia_gradient_longwave", {"C_M": C, "long_wave": _LongWaves()}, kv, rho_bar)
    # omega^2 = c k^2 / (rho_bar KG_PER_M3 (1 + l^2 k^2)): branch 1 (l^2 = 2), branch 2 (l^2 = 0)
    k = np.array([1.0, 2.0])
    expected = np.column_stack([np.sqrt(1.0 * k ** 2 / (rho_bar * KG_PER_M3 * (1 + 2 * k ** 2))),
                                np.sqrt(4.0 * k ** 2 / (rho_bar * KG_PER_M3))])
    np.testing.assert_allclose(w, expected, rtol=1e-12, atol=0)      # 1e-12: a few ulps of the same arithmetic
    assert abs(share - 1.0) < 1e-12


def test_an_unknown_model_is_refused_by_name():
    with pytest.raises(ValueError, match=r"^unknown model 'gradient'; expected one of cauchy, "
                                         r"inertia_gradient_longwave$"):
        sv.model_columns("gradient", {"C_M": np.eye(3)}, np.array([[1.0, 0.0]]), RHO)
    assert sv.MODELS == ("cauchy", "inertia_gradient_longwave")
    assert sv.COLUMNS == ("transverse", "longitudinal") and sv.RESOLVED_FRACTION == 1.0 / 3.0


def test_an_error_equal_to_the_tolerance_is_not_a_miss_and_a_blur_at_the_miss_undecides():
    # err == tol exactly is within it: the first miss is at index 2
    err = [0.01, 0.01, 0.02]
    assert sv.range_decided(err, 0.01, [2]) is False          # blurred exactly where it first misses
    assert sv.range_decided(err, 0.01, [3]) is True           # blurred only beyond it
    assert sv.range_decided(err, 0.01, [1]) is False          # blurred before it
    assert sv.range_decided([0.01, 0.01], 0.01, []) is True   # never passes it, resolved everywhere
    assert sv.range_decided([0.01, 0.01], 0.01, [0]) is False
    assert sv.range_decided([np.nan], 0.01, [1]) is True      # NaN at 0 is the miss, resolved there
    assert sv.range_decided([0.5, 0.0], 0.01, [1]) is True    # the first miss (0), not the last


def test_ioffe_regel_takes_the_first_hit_as_a_float_from_lists():
    k = [0.5, 1.5, 2.5, 3.5]
    w = [np.pi, np.pi, np.pi, np.pi]
    r = sv.ioffe_regel(k, w, [0.5, 1.0, 2.0, 1.0])          # gamma >= omega / pi = 1 first at index 1
    assert r == 1.5 and type(r) is float
    assert sv.ioffe_regel(k, w, [0.5, 0.9, 0.99, 0.999]) is None
    assert sv.ioffe_regel([2, 3], [3, 3], [3 / np.pi, 0]) == 2.0 and type(sv.ioffe_regel([2], [1], [1])) is float


def _mass_disordered_cell():
    """8 x 8 hexagonal sites 1 mm apart with radii drawn from 0.52, 0.56, 0.6 mm: every nearest pair overlaps (radii
    sum >= 1.04 mm), no second neighbour touches (sqrt 3 mm > 1.2 mm), so the contact network is the lattice's
    while masses and contact points vary from grain to grain and the plane waves' peaks blur."""
    from grainmech.runtime.assembly.builders import hexagonal
    from grainmech.runtime.assembly.core import Assembly

    h = hexagonal(8, 8)
    radii = np.random.default_rng(7).choice([0.52, 0.56, 0.6], size=64)
    return Assembly(centres=h.centres, radii=radii, cell=h.cell, name="mass-disordered 8x8"), radii


def _christoffel_omega(C, kv, rho):
    """Ascending Cauchy branches [m, 2] rad/s by hand: Voigt (11, 22, 12) with engineering shear,
    Gamma_11 = C11 n1^2 + 2 C13 n1 n2 + C33 n2^2, Gamma_22 = C33 n1^2 + 2 C23 n1 n2 + C22 n2^2,
    Gamma_12 = C13 n1^2 + (C12 + C33) n1 n2 + C23 n2^2; omega^2 = 1e15 lambda |k|^2 / rho (GPa, 1/mm, kg/m^3)."""
    out = []
    for k in kv:
        km = np.hypot(*k)
        n1, n2 = k / km
        g11 = C[0, 0] * n1 ** 2 + 2 * C[0, 2] * n1 * n2 + C[2, 2] * n2 ** 2
        g22 = C[2, 2] * n1 ** 2 + 2 * C[1, 2] * n1 * n2 + C[1, 1] * n2 ** 2
        g12 = C[0, 2] * n1 ** 2 + (C[0, 1] + C[2, 2]) * n1 * n2 + C[1, 2] * n2 ** 2
        mean, half = 0.5 * (g11 + g22), np.hypot(0.5 * (g11 - g22), g12)
        out.append(km * np.sqrt(1e15 * np.array([mean - half, mean + half]) / rho))
    return np.array(out)


def test_the_study_of_a_blurred_cell_with_rotational_constants_and_few_steps_is_its_peaks_judged_by_hand():
    """Every entry of the study against the spectral functions, the Cauchy and inertia-gradient branches and the
    validity rules evaluated here: a cell whose peaks carry uncertainties near the tolerances' thirds, with
    k_ns and G, 20 Lanczos steps and a mean diameter of 1.126 mm."""
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.mechanics.identify import periodic_C_M
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.spectral import spectral_functions
    from grainmech.runtime.mechanics.wave_models import validity

    asm, radii = _mass_disordered_cell()
    consts = dict(k_n=17.5, k_s=8.75, k_ns=0.5, G=0.2)
    tols = (0.01, 0.05, 0.2)
    r = sv.study_spectral(asm, **consts, rho=2650.0, min_wavelength_d=2.0, n_steps=20, tolerances=tols)
    d = 2 * radii.mean()
    # 1e-14 relative: a mean of 64 radii and a sum of 64 disk masses over the cell's area, in another order
    assert r["mean_diameter_mm"] == pytest.approx(d, rel=1e-14) and abs(d - 1.12625) < 1e-12
    assert r["rho_bar"] == pytest.approx(2650.0 * np.pi * np.sum(radii ** 2) / (8 * 8 * np.sqrt(3) / 2), rel=1e-14)
    assert r["n_steps"] == 20 and r["tolerances"] == list(tols) and r["n_grains"] == 64
    assert r["assembly"] == "mass-disordered 8x8"
    bs = bloch_system(asm, rho=2650.0, **consts)
    C = periodic_C_M(bs)
    lw = long_wave(None, bloch=bs, **consts)
    rho = r["rho_bar"]
    # p_max = floor(L / (2 d)) with L = 8 mm along x1 and 8 sqrt(3) / 2 mm along x2: 3 each (4 along x1 if d were 1)
    lengths = {0.0: 8.0, 90.0: 8 * np.sqrt(3) / 2}
    assert [e["angle_deg"] for e in r["directions"]] == [0.0, 90.0]
    any_unresolved_pair = any_ioffe_regel = any_undecided = any_decided_miss = False
    for e in r["directions"]:
        a = e["angle_deg"]
        g = 2 * np.pi / lengths[a]
        p = np.arange(1, 4)
        n = np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        kv = (p * g)[:, None] * n[None, :]
        np.testing.assert_allclose(e["k"], p * g, rtol=1e-13)       # 1e-13: cos, sin and a lattice sum, a few ulps
        # the peaks are those of the spectral functions at each wave vector, with the study's steps and constants
        ref = {q: {f: [] for f in ("omega", "omega_error", "gamma", "gamma_error")} for q in sv.COLUMNS}
        for k in kv:
            for s in spectral_functions(None, k, k_n=17.5, k_s=8.75, bloch=bs, n_steps=20, polarisations=sv.COLUMNS):
                for f in ref[s.polarisation]:
                    ref[s.polarisation][f].append(getattr(s, f))
        for q in sv.COLUMNS:
            for f in ref[q]:
                # 1e-9 relative (1e-6 rad/s absolute for zero widths): the same Lanczos sweep at a wave vector built
                # here, which differs from the study's in its last bits; the peak is a root of S_eta' on its grid
                np.testing.assert_allclose(e["peaks"][q][f], ref[q][f], rtol=1e-9, atol=1e-6)
        wd = np.column_stack([ref[q]["omega"] for q in sv.COLUMNS])
        werr = np.column_stack([ref[q]["omega_error"] for q in sv.COLUMNS])
        gam = np.column_stack([ref[q]["gamma"] for q in sv.COLUMNS])
        # the Ioffe-Regel wave number: the first k with gamma >= omega / pi, per polarisation
        for j, q in enumerate(sv.COLUMNS):
            hits = [i for i in range(3) if gam[i, j] >= wd[i, j] / np.pi]
            want = None if not hits else float(p[hits[0]] * g)
            got = e["ioffe_regel_k"][q]
            assert (got is None) if want is None else got == pytest.approx(want, rel=1e-13)
            any_ioffe_regel |= want is not None
        c, dd = lw.coefficients(n[None, :])
        l2 = -dd[0] / c[0]
        k2 = (p * g)[:, None] ** 2
        # rho_bar (1 + l^2 k^2) omega^2 = c k^2 per branch (ascending c); Cauchy by its Christoffel matrix
        models = {"cauchy": _christoffel_omega(C, kv, rho),
                  "inertia_gradient_longwave": np.sqrt(1e15 * c[0] * k2 / (rho * (1 + l2 * k2)))}
        for m, w in models.items():
            me = e["models"][m]
            # both directions are mirror lines of the lattice's contact network: the upper branch longitudinal
            assert me["longitudinal_share"] > 0.9
            # 1e-9 relative: eigenvalues of a 2 x 2 matrix by two formulas, and the long-wave fit's constants
            np.testing.assert_allclose(me["omega"], w, rtol=1e-9)
            err = [max(abs(w[i, j] - wd[i, j]) / wd[i, j] for j in range(2)) for i in range(3)]
            for t, v in zip(tols, me["validity"]):
                unres = [i for i in range(3) if max(werr[i, j] / wd[i, j] for j in range(2)) > t / 3]
                miss = [i for i in range(3) if not err[i] <= t]
                assert v["resolved_to_k"] == (None if not unres else pytest.approx(p[unres[0]] * g, rel=1e-13))
                want = (not unres) if not miss else (not unres or miss[0] < unres[0])
                assert v["decided"] is want
                ref_v = validity(p * g, wd, w, t, d).to_dict()
                for key, want_v in ref_v.items():   # None where no range (to_dict writes NaN as null), words, flags
                    if isinstance(want_v, float):
                        assert v[key] == pytest.approx(want_v, rel=1e-9)
                    else:
                        assert v[key] == want_v
                any_unresolved_pair |= len(unres) >= 2
                any_undecided |= not want
                any_decided_miss |= bool(want and miss and unres)
    # the cell reaches every branch of the rules: unresolved at two wave vectors, an incoherent wave, a range left
    # undecided, and one decided although later peaks blur
    assert any_unresolved_pair and any_ioffe_regel and any_undecided and any_decided_miss
