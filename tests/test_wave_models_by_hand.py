"""The continua's branches (wave_models.model_omega) against hand-solved plane waves, and validity's inputs.

Units (docs/dispersion.md): C in GPa, A in kN, k in 1/mm, rho in kg/m^3, so ``rho omega^2 = C k^2 1e15
+ A k^4 1e15`` (GPa (1/mm)^2 = 1e9 Pa 1e6 m^-2, kN (1/mm)^4 = 1e3 N 1e12 m^-4).

* Cauchy, isotropic ``C^M = [[c11, c12, 0], [c12, c11, 0], [0, 0, c33]]``: along any direction a
  P wave ``rho omega^2 = c11 k^2`` and an S wave ``c33 k^2`` (1e15 omitted).
* Strain gradient with ``A`` of a single plane-wave sum ``Lambda_11[n1^4] = lam`` (effective_A puts
  it on ``A_111111``): ``Lambda(n) = lam n1^4 e1 e1``, so along x the P wave gets ``+ lam k^4``.
* Micromorphic with ``C^m = 0``: ``gamma = grad u - psi`` carries no energy, so ``u`` and ``psi``
  decouple: the ``u`` pair is the Cauchy one exactly, and ``A = a`` on the four ``psi_ij,1`` (rows
  and columns 111, 121, 211, 221) gives the ``psi`` modes ``rho ell2 omega^2 = a k1^2``, zero along
  y.  With ``a`` chosen so that ``a / ell2`` lies between ``c33`` and ``c11``, the ``psi`` modes sit
  between the acoustic pair along x and below it along y: the acoustic pair is not the two lowest,
  and ``acoustic_only`` must find it by its displacement share.

Tolerance: the branches are square roots of eigenvalues of 2x2 / 6x6 matrices of entries ~1e13
computed to a few ulps, so ``rel=1e-12`` (relative error of omega about half that of omega^2).
"""

import math
import warnings

import numpy as np
import pytest

from grainmech.runtime.mechanics.wave_models import effective_A, model_omega, validity

RHO = 2650.0
C11, C12, C33 = 30.0, 10.0, 10.0                  # GPa; isotropic: c11 - c12 = 2 c33
CM = np.array([[C11, C12, 0.0], [C12, C11, 0.0], [0.0, 0.0, C33]])
ELL2 = 0.01                                       # mm^2
REL = 1e-12


def hand(c, k):
    """omega (rad/s) of rho omega^2 = c k^2 1e15."""
    return np.sqrt(c * 1e15 / RHO) * k


def directions(angles_deg, k):
    t = np.deg2rad(angles_deg)
    return k * np.stack([np.cos(t), np.sin(t)], axis=1)


def test_cauchy_branches_are_the_p_and_s_waves():
    angles = np.arange(0.0, 360.0, 30.0)
    w = model_omega("cauchy", {"C_M": CM}, directions(angles, 2.0), RHO)
    assert w.shape == (angles.size, 2)
    np.testing.assert_allclose(w[:, 0], hand(C33, 2.0), rtol=REL)
    np.testing.assert_allclose(w[:, 1], hand(C11, 2.0), rtol=REL)
    # acoustic_only does nothing to a model with two branches
    np.testing.assert_array_equal(model_omega("cauchy", {"C_M": CM}, directions(angles, 2.0), RHO, acoustic_only=True), w)


def test_zero_and_tiny_wavevectors_are_waves_not_gaps():
    # k = 0: omega^2 = 0 exactly, a (standing) wave of zero frequency, not NaN; k = 1e-9 / mm: omega^2 ~ 1e-5,
    # far below 1 rad^2/s^2 and still a wave
    k = np.array([[0.0, 0.0], [1e-9, 0.0]])
    w = model_omega("cauchy", {"C_M": CM}, k, RHO)
    assert np.array_equal(w[0], [0.0, 0.0])
    np.testing.assert_allclose(w[1], [hand(C33, 1e-9), hand(C11, 1e-9)], rtol=REL)
    assert w[1, 0] ** 2 < 1.0


def test_gradient_branches_with_one_plane_wave_sum():
    for lam in (2e-3, -2e-3):                      # kN: stiffening, then softening
        values = np.zeros(15)
        values[0] = lam                            # Lambda_11[n1^4]
        A = effective_A(values)
        assert A[0, 0] == lam and np.count_nonzero(A) == 1
        k = np.array([0.5, 1.0, 2.0])
        w = model_omega("gradient", {"C_M": CM, "A": A}, np.stack([k, 0 * k], axis=1), RHO)
        np.testing.assert_allclose(w[:, 0], hand(C33, k), rtol=REL)                 # S: no n1^4 term
        np.testing.assert_allclose(w[:, 1], np.sqrt((C11 * k**2 + lam * k**4) * 1e15 / RHO), rtol=REL)
        # along y, Lambda(n) = lam n1^4 = 0: Cauchy
        w = model_omega("gradient", {"C_M": CM, "A": A}, np.stack([0 * k, k], axis=1), RHO)
        np.testing.assert_allclose(w, np.stack([hand(C33, k), hand(C11, k)], axis=1), rtol=REL)
    # omega^2 < 0 (softening past k^2 = c11 / |lam| = 1.5e4): no propagating wave, NaN; the eigenvalues are
    # ascending, so the P branch (omega^2 = (30 4e4 - 2e-3 1.6e9) 1e15 / rho < 0) comes first
    k = np.array([[200.0, 0.0]])
    w = model_omega("gradient", {"C_M": CM, "A": effective_A(np.r_[-2e-3, np.zeros(14)])}, k, RHO)
    assert np.isnan(w[0, 0]) and w[0, 1] == pytest.approx(hand(C33, 200.0), rel=REL)


def _micro():
    a = 0.5 * (C33 + C11) * ELL2                   # a / ell2 = 20 GPa: between c33 = 10 and c11 = 30
    A = np.zeros((8, 8))
    for r in (0, 2, 4, 6):                         # 111, 121, 211, 221: psi_ij,1
        A[r, r] = a
    return {"C_M": CM, "C_m": np.zeros((4, 4)), "A": A, "ell2": ELL2}, a


def test_micromorphic_branches_and_its_acoustic_pair():
    consts, a = _micro()
    # y first (psi modes at zero, below the pair), then x (between), then oblique directions
    angles = np.array([90.0, 0.0, 180.0, 270.0] + list(np.arange(15.0, 360.0, 30.0)))
    k = 1.5
    kv = directions(angles, k)
    full = model_omega("micromorphic", consts, kv, RHO)
    assert full.shape == (angles.size, 6)            # the default keeps all six branches
    psi = np.sqrt(a * 1e15 / (RHO * ELL2)) * np.abs(kv[:, 0])   # rho ell2 omega^2 = a k1^2
    for row, p in zip(full, psi):
        want = np.sort(np.r_[hand(C33, k), hand(C11, k), [p] * 4])
        np.testing.assert_allclose(row, want, rtol=REL, atol=1e-6 * hand(C33, k))
    acoustic = model_omega("micromorphic", consts, kv, RHO, acoustic_only=True)
    assert acoustic.shape == (angles.size, 2)
    np.testing.assert_allclose(acoustic, np.tile([hand(C33, k), hand(C11, k)], (angles.size, 1)), rtol=REL)
    # along x the pair is the lowest and the highest branch, along y the two highest: not the two lowest
    assert full[1, 0] == pytest.approx(hand(C33, k), rel=REL) and full[1, 5] == pytest.approx(hand(C11, k), rel=REL)
    assert np.all(full[0, :4] < 1e-6 * hand(C33, k))


def test_unknown_model_and_missing_constants_say_which():
    k = np.zeros((1, 2))
    with pytest.raises(ValueError) as err:
        model_omega("cosserat", {"C_M": CM}, k, RHO)
    assert err.value.args[0] == "unknown model 'cosserat'; expected one of cauchy, gradient, micromorphic"
    with pytest.raises(ValueError) as err:
        model_omega("gradient", {"C_M": CM}, k, RHO)
    assert err.value.args[0] == "model 'gradient' needs A, which was not identified for it"
    with pytest.raises(ValueError) as err:
        model_omega("micromorphic", {"C_M": CM, "A": None}, k, RHO)
    assert err.value.args[0] == "model 'micromorphic' needs C_m, A, ell2, which were not identified for it"


def test_validity_reads_branches_as_a_study_writes_them_and_warns_of_nothing():
    # study() writes a model's omega with None where there is no wave (JSON); validity takes those lists back
    # (None is a miss, as NaN).  k = 0 gives 0/0 and, with a model off zero there, x/0: neither is a warning.
    k = [0.0, 1.0, 2.0, 3.0]
    wd = [[0.0, 0.0], [100.0, 200.0], [200.0, 400.0], [300.0, 600.0]]
    wm = [[0.0, 1e-9], [100.0, 200.0], [200.0, None], [300.0, 600.0]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v = validity(k, wd, wm, 0.01, 0.04)
    assert (v.k, v.omega, v.whole_range) == (1.0, 200.0, False)
    assert v.wavelength_d == pytest.approx(2 * math.pi / 0.04, rel=1e-15)


# ---- study(): what it reports and where its constants come from (assembly B: 7 disks of d = 1 mm) --------------

STUDY_KEYS = {"assembly", "units", "rho", "rho_bar", "mean_diameter_mm", "ell2", "k_max", "k_max_rule", "constants",
              "long_wave", "directions", "warnings", "training_directions_deg"}
UNITS = {"k": "1/mm", "omega": "rad/s", "c": "GPa", "d": "kN", "rho_bar": "kg/m^3", "ell2": "mm^2"}


CONSTS = dict(k_n=17.5, k_s=8.75, k_ns=2.0, G=0.3)
D = 0.5                                    # mm: assembly B scaled to d = 0.5, so pi/d and d^2/16 are not 1


def study_B(diameter=D, **kw):
    # not a fixture: mutation testing runs, for a mutant of study(), the tests that call study() themselves
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.wave_models import study

    asm = paper_assembly("B", diameter=diameter)
    return asm, study(asm, **kw)


def test_study_reports_its_fields_units_and_sampling():
    asm, out = study_B(**CONSTS, n_k=24, n_branches=5, directions_deg=(0.0, 60.0), A_from="periodic",
                       micro_from="periodic", tolerances=(0.01, 0.05, 0.2))
    _, default = study_B(k_n=17.5, k_s=8.75)
    for r in (out, default):
        assert set(r) == STUDY_KEYS and r["units"] == UNITS and r["assembly"] == asm.name
        assert r["mean_diameter_mm"] == D                            # 7 disks of radius D/2, none a rattler
        # no k_max given: each direction samples the first Brillouin zone of the cell, a rectangle 2d x 2 sqrt(3) d
        # (B's cell), so up to pi / (2 d) along x and pi / (2 sqrt(3) d) along y
        assert r["k_max"] is None and r["k_max_rule"] == "the first Brillouin zone of the cell along each direction"
        assert r["ell2"] == pytest.approx(D**2 / 16, rel=1e-12)      # d^2 / 16 for monodisperse disks
        # the continuum's density: the grains' mass over the cell volume, rho times the packing fraction
        assert r["rho_bar"] == pytest.approx(2650.0 * asm.packing_fraction, rel=1e-12) and r["rho"] == 2650.0
        assert r["long_wave"]["angles_deg"] == pytest.approx([2.5 * i for i in range(72)], abs=1e-12)
        assert set(r["long_wave"]) == {"angles_deg", "c", "d", "plane_wave_fit", "diagnostics"}
        assert np.shape(r["long_wave"]["c"]) == np.shape(r["long_wave"]["d"]) == (72, 2)
    assert out["constants"] == {"C_M": "periodic", "A (gradient)": "periodic", "C_m, A (micromorphic)": "periodic"}
    assert default["constants"] == {"C_M": "periodic", "A (gradient)": "longwave", "C_m, A (micromorphic)": "paper"}
    # defaults: directions 0 and 90 deg, 32 wave vectors from 0 to pi/d, 6 branches, the 1 % and 5 % cut-offs
    assert [e["angle_deg"] for e in default["directions"]] == [0.0, 90.0]
    for e, zone in zip(default["directions"], (math.pi / (2 * D), math.pi / (2 * math.sqrt(3) * D))):
        assert set(e) >= {"angle_deg", "method", "k", "omega", "labels", "shares", "models"}
        assert e["k"] == pytest.approx(np.linspace(0.0, zone, 32), rel=1e-12, abs=1e-12)
        assert np.shape(e["omega"]) == (32, 6) and len(e["labels"]) == 6 and np.shape(e["shares"])[0] == 32
        assert set(e["models"]) == {"cauchy", "gradient", "micromorphic"}
        for m in e["models"].values():
            assert set(m) == {"omega", "validity", "stable"} and [v["tol"] for v in m["validity"]] == [0.01, 0.05]
    for e in out["directions"]:
        assert np.shape(e["omega"]) == (24, 5) and [v["tol"] for v in e["models"]["cauchy"]["validity"]] == [0.01, 0.05, 0.2]


def christoffel_omega(C_M, kv, rho_bar):
    """The two Cauchy branches of C^M [3, 3] at wave vectors kv [m, 2], the 2x2 eigenvalues written out."""
    c11, c12, c13, c22, c23, c33 = C_M[0, 0], C_M[0, 1], C_M[0, 2], C_M[1, 1], C_M[1, 2], C_M[2, 2]
    k1, k2 = kv[:, 0], kv[:, 1]
    g11 = c11 * k1**2 + 2 * c13 * k1 * k2 + c33 * k2**2
    g22 = c33 * k1**2 + 2 * c23 * k1 * k2 + c22 * k2**2
    g12 = c13 * k1**2 + (c12 + c33) * k1 * k2 + c23 * k2**2
    tr, det = g11 + g22, g11 * g22 - g12**2
    root = np.sqrt(np.maximum(tr**2 / 4 - det, 0.0))
    return np.sqrt(np.stack([tr / 2 - root, tr / 2 + root], axis=1) * 1e15 / rho_bar)


def wavevectors(e):
    t = math.radians(e["angle_deg"])
    return np.asarray(e["k"])[:, None] * [math.cos(t), math.sin(t)]


@pytest.mark.parametrize("consts", [CONSTS, dict(k_n=17.5, k_s=8.75)], ids=["K_ns and G", "defaults"])
def test_study_cauchy_is_the_periodic_C_M_and_the_discrete_limit(consts):
    from grainmech.runtime.mechanics.identify import identify

    asm, out = study_B(**consts, n_k=96, directions_deg=(0.0, 60.0), models=("cauchy",))
    C_M = identify(asm, bc="periodic", tensors=("C_M",), **consts).C_M      # K_ns = G = 0 unless given
    for e in out["directions"]:
        wd = np.asarray(e["omega"])
        wc = np.asarray(e["models"]["cauchy"]["omega"], dtype=float)
        w_hand = christoffel_omega(C_M, wavevectors(e), out["rho_bar"])
        np.testing.assert_allclose(wc, w_hand, rtol=1e-9, atol=1e-9 * w_hand.max())   # cancellation in tr^2/4 - det
        # the discrete branches tend to them (the exact k -> 0 limit: error O(k^2), a quarter per halving),
        # which holds only if the discrete model carries the same K_ns and G
        rel = np.abs(wc[1:3] - wd[1:3, :2]) / wd[1:3, :2]
        assert rel.max() < 1e-2
        np.testing.assert_allclose(rel[1] / rel[0], 4.0, rtol=0.1)


@pytest.mark.parametrize("A_from,micro_from,models", [
    ("periodic", "periodic", ("cauchy", "gradient", "micromorphic")),
    ("periodic", "paper", ("gradient",)),
    ("paper", "paper", ("gradient",)),
    ("longwave", "periodic", ("micromorphic",)),
])
def test_study_passes_the_identified_tensors_it_names(A_from, micro_from, models):
    # the gradient model gets identify's A of the A_from mode, the micromorphic one C^m and A of micro_from
    # (identify's tensors are checked against the independent references; model_omega by hand above)
    from grainmech.runtime.mechanics.identify import identify

    # d = 1 mm, 24 wave vectors: there the micromorphic model's two lowest branches at 60 deg are valid to
    # 0.14 / 0.41 / 0.68 per mm at 1 / 5 / 20 %, its acoustic pair to none / 0.55 / 0.82 (measured)
    asm, out = study_B(1.0, **CONSTS, n_k=24, directions_deg=(60.0,), A_from=A_from, micro_from=micro_from,
                       models=models, tolerances=(0.01, 0.05, 0.2))
    C_M = identify(asm, bc="periodic", tensors=("C_M",), **CONSTS).C_M
    e = out["directions"][0]
    kv, wd, kmag = wavevectors(e), np.asarray(e["omega"]), np.asarray(e["k"])
    assert set(e["models"]) == set(models)
    if "gradient" in models:
        A = identify(asm, bc=A_from, tensors=("A",), **CONSTS).A
        np.testing.assert_array_equal(np.asarray(e["models"]["gradient"]["omega"], dtype=float),
                                      model_omega("gradient", {"C_M": C_M, "A": A}, kv, out["rho_bar"]))
    if "micromorphic" in models:
        per = identify(asm, bc=micro_from, tensors=("C_m", "A"), **CONSTS)
        micro = {"C_M": C_M, "C_m": per.C_m, "A": per.A, "ell2": out["ell2"]}
        np.testing.assert_array_equal(np.asarray(e["models"]["micromorphic"]["omega"], dtype=float),
                                      model_omega("micromorphic", micro, kv, out["rho_bar"]))
        # validity is judged on the acoustic pair, not on the two lowest branches (which differ here)
        pair = model_omega("micromorphic", micro, kv, out["rho_bar"], acoustic_only=True)
        np.testing.assert_equal(e["models"]["micromorphic"]["validity"],       # NaN (no valid range) equal to NaN
                                [validity(kmag, wd, pair, t, 1.0).to_dict() for t in (0.01, 0.05, 0.2)])
        lowest = np.asarray(e["models"]["micromorphic"]["omega"], dtype=float)[:, :2]
        if micro_from == "periodic":
            assert validity(kmag, wd, lowest, 0.05, 1.0).k != validity(kmag, wd, pair, 0.05, 1.0).k


def test_study_refusals_name_the_choices():
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.wave_models import study

    asm = paper_assembly("B")
    for kw, text in ((dict(models=("cauchy", "relaxed")),
                      "unknown model 'relaxed'; expected some of cauchy, gradient, micromorphic, "
                      "inertia_gradient_longwave, inertia_gradient, relaxed_micromorphic, cosserat, "
                      "inertia_gradient_optical"),
                     (dict(A_from="affine"), "unknown A source 'affine'; expected one of longwave, paper, periodic"),
                     (dict(micro_from="affine"), "the micromorphic model needs C^m, which the long waves do not "
                                                 "identify; micro_from must be one of paper, periodic, got 'affine'")):
        with pytest.raises(ValueError) as err:
            study(asm, k_n=17.5, k_s=8.75, **kw)
        assert err.value.args[0] == text


def test_acoustic_pair_of_a_single_wavevector():
    # one wave vector [2] (no batch axis): the same pair as in a batch of one
    consts, _ = _micro()
    one = model_omega("micromorphic", consts, np.array([1.5, 0.0]), RHO, acoustic_only=True)
    assert one.shape == (2,)
    np.testing.assert_allclose(one, [hand(C33, 1.5), hand(C11, 1.5)], rtol=REL)


def test_longwave_inertia_gradient_on_the_central_spring_lattice_has_the_hand_expanded_lengths():
    # hexagonal(1, 2) with K_s = 0: bonds of length a = 1 mm at 0, 60, 120 deg, each adding (1 - cos k.a_b) n_b n_b
    # to the dynamical matrix, so rho omega^2 ~ sum_b [(k.a_b)^2 - (k.a_b)^4 / 12] n_b n_b (times a common K / m).
    # Along x1: sum (n.a_b)^2 n_b n_b = diag(9/8, 3/8), sum (n.a_b)^4 n_b n_b / 12 = diag(33/32, 3/32) / 12, so
    # l^2 = -d/c = 11/144 mm^2 (longitudinal) and 1/48 mm^2 (transverse); along x2 diag(3/8, 9/8) and
    # diag(9/32, 27/32) / 12: 1/16 for both (the two bonds that see the wave have (n.a_b)^2 = 3/4, so l^2 = 3/4 / 12);
    # c_L / c_T = 3 both ways.
    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.mechanics.wave_models import study

    r = study(from_spec("hexagonal:1:2"), k_n=17.5, k_s=0.0, directions_deg=(0.0, 90.0),
              models=("inertia_gradient_longwave",), n_k=8)
    hand = {0.0: (1 / 48, 11 / 144), 90.0: (1 / 16, 1 / 16)}
    for e in r["directions"]:
        m = e["models"]["inertia_gradient_longwave"]
        assert m["stable"] is True and m["fitted"] == [] and "d(n)" in m["determined"]
        k = np.array(e["k"])[1:3]
        w = np.array(m["omega"], dtype=float)[1:3]
        # rho (1 + l^2 k^2) omega^2 = c k^2: z = k^2 / omega^2 is linear in k^2 with slope / intercept = l^2
        z, x = k[:, None] ** 2 / w ** 2, k[:, None] ** 2
        l2 = (z[1] - z[0]) / (z[0] * x[1] - z[1] * x[0])
        # c, d are the exact expansion's (solves with the periodic factor, relative round-off ~1e-13 of c and d);
        # l^2 from two points divides differences of order l^2 k^2 ~ 0.02-0.06: 1e-9 bounds it with room
        np.testing.assert_allclose(l2, hand[e["angle_deg"]], rtol=1e-9)
        np.testing.assert_allclose(z[0, 0] / z[0, 1] * (1 + l2[1] * x[0, 0]) / (1 + l2[0] * x[0, 0]), 3.0, rtol=1e-9)
        assert e["optical"]["models"]["inertia_gradient_longwave"]["validity"] is None
    assert r["identified"]["inertia_gradient_longwave"]["fitted"] == []


def test_longwave_inertia_gradient_is_the_same_for_a_cell_and_its_supercell():
    # size objectivity: c(n), d(n) are those of the infinite periodic medium, so the branches at any wave vector
    # agree for B and B tiled 2 x 3 to the round-off of two exact expansions (relative 1e-12 with room)
    from grainmech.runtime.assembly import paper_assembly, tile
    from grainmech.runtime.mechanics.dispersion import KG_PER_M3, bloch_system
    from grainmech.runtime.mechanics.longwave import long_wave
    from grainmech.runtime.mechanics.wave_models import LongWaveInertiaGradient

    kv = np.array([[0.0, 0.0], [0.3, 0.0], [0.2, -0.7], [-1.1, 0.4]])
    out = []
    for asm in (paper_assembly("B"), tile(paper_assembly("B"), 2, 3)):
        bs = bloch_system(asm, k_n=17.5, k_s=8.75)
        out.append(LongWaveInertiaGradient(long_wave(None, bloch=bs, k_n=17.5, k_s=8.75),
                                           bs.mean_density / KG_PER_M3).omega(kv))
    assert np.all(out[0][0] == 0) and np.all(out[0][1:] > 0)
    np.testing.assert_allclose(out[1], out[0], rtol=1e-12)
