"""The optical entries (runtime/mechanics/optical.py): refusals word for word, the JSON entries' keys and values, the
followed branch of each model with optical branches against its hand-derived ``k = 0`` cut-off, and the lines the
discrete branch is not followed on."""

import re

import numpy as np
import pytest

from grainmech.runtime.mechanics import optical
from grainmech.runtime.mechanics.wave_models import MISSED_REASON, TRAINING_REASON

# The generated continua take GPa, kg/m^3, mm^2 and give rad/s: a stiffness c GPa over an inertia rho * l2
# (kg/m^3 * mm^2) is omega^2 = 1e9 c / (rho * 1e-6 l2) = 1e15 c / (rho l2) rad^2/s^2.
UNIT = 1e15
RHO = 2000.0          # kg/m^3
L2 = 0.05             # mm^2: the micro-inertia ell2 (micromorphic), j (Cosserat), J = L2 I (relaxed)
C_M = np.array([[10.0, 3.0, 0.0], [3.0, 10.0, 0.0], [0.0, 0.0, 3.5]])   # GPa, positive definite
C_m = np.diag([1.0, 2.0, 3.0, 4.0])                                     # GPa over (11, 22, 12, 21)
MICRO = {"C_M": C_M, "C_m": C_m, "A": np.eye(8), "ell2": L2}


def _full(message):
    """A ``match`` pattern for the whole refusal text, word for word."""
    return "^" + re.escape(message) + "$"


# ---------------------------------------------------------------------------------------------- lowest_optical

def test_lowest_optical_refusals_word_for_word():
    for bad in (np.array([]), np.array([0.0, np.nan, 2.0]), np.array([1.0, np.inf])):
        with pytest.raises(ValueError, match=_full("the k = 0 frequencies must be finite and not empty")):
            optical.lowest_optical(bad)
    # an empty candidate list is no optical branch (not an indexing error of a float array)
    with pytest.raises(ValueError, match=_full("no nonzero frequency at k = 0 among the computed branches: "
                                               "there is no optical branch")):
        optical.lowest_optical(np.array([0.0, 2.0]), candidates=[])


def test_lowest_optical_of_one_frequency_and_of_one_nonzero_one():
    assert optical.lowest_optical(np.array([2.0])) == (0,)          # a one-branch spectrum: its branch
    assert optical.lowest_optical(np.array([0.0, 2.0])) == (1,)     # a single nonzero mode: the pool of one


def test_the_zero_floor_is_the_root_of_zero_tol_times_the_largest_omega_squared():
    # floor = sqrt(1e-9 * 5^2) = 1.581e-4 by hand: 1.5e-4 is a zero mode, 1.7e-4 the lowest optical one
    assert optical.lowest_optical(np.array([0.0, 1.5e-4, 1.7e-4, 5.0])) == (2,)
    # integer frequencies are taken as floats: 2^32 squared wraps to 0 in int64, which would put the floor at
    # sqrt(1e-9 * 1000^2) = 0.03 instead of sqrt(1e-9) 2^32 = 1.36e5 (by hand), above the mode at 1000
    assert optical.lowest_optical(np.array([0, 1000, 2**32])) == (2,)


# ---------------------------------------------------------------------------------------------- follow_optical

def test_follow_optical_refusals_word_for_word():
    k = np.linspace(0.0, 0.3, 4)
    with pytest.raises(ValueError, match=_full("omega must be [m, nb] and k_mag [m], got [4] and [4]")):
        optical.follow_optical(1.0 + k, np.ones((4, 1, 1)), np.ones(1), k)
    with pytest.raises(ValueError, match=_full("omega must be [m, nb] and k_mag [m], got [4, 2] and [3]")):
        optical.follow_optical(np.ones((4, 2)), np.ones((4, 2, 2)), np.ones(2), k[:3])
    with pytest.raises(ValueError, match=_full("the line must start at k = 0 (the optical branch is followed from "
                                               "its k = 0 mode), got |k| = 0.1 first")):
        optical.follow_optical(np.ones((4, 2)), np.ones((4, 2, 2)), np.ones(2), k + 0.1)


def _fixed_modes(k, branches):
    """``(omega [m, nb] sorted, modes [m, nb, nb])`` of branches ``w_b(k)`` whose modes are the fixed unit vectors
    ``e_b`` (unit mass), sorted per wave vector as an eigensolver returns them."""
    w = np.stack([f(k) for f in branches], axis=1)
    order = np.argsort(w, axis=1, kind="stable")
    omega = np.take_along_axis(w, order, axis=1)
    modes = np.stack([np.eye(len(branches))[:, o] for o in order])
    return omega, modes


def test_a_crossing_right_after_k0_is_followed_from_the_k0_order():
    # acoustic w = k, optical A w = 1 + 10 k (the lowest at k = 0), optical B w = 1.5: at k = 0.1 A (2.0) is
    # already above B (1.5), so the sorted order there is not the k = 0 one; followed from k = 0, A is 1 + 10 k
    k = np.linspace(0.0, 0.3, 4)
    omega, modes = _fixed_modes(k, [lambda k: k, lambda k: 1.0 + 10.0 * k, lambda k: 1.5 + 0.0 * k])
    br = optical.follow_optical(omega, modes, np.ones(3), k)
    assert br.members == (1,) and br.cutoff == 1.0
    np.testing.assert_allclose(br.omega, 1.0 + 10.0 * k, rtol=1e-15)     # one product and one sum a point


def test_follow_optical_keeps_to_its_candidates_and_gives_float_frequencies():
    # integer frequencies: acoustic 0, optical 1 and 2 (fixed modes); with candidates [2] only the 2 is the branch
    k = np.arange(4.0)
    omega, modes = _fixed_modes(k, [lambda k: 0 * k.astype(int), lambda k: 1 + 0 * k.astype(int),
                                    lambda k: 2 + 0 * k.astype(int)])
    assert omega.dtype.kind == "i"
    br = optical.follow_optical(omega, modes, np.ones(3), k, candidates=np.array([2]))
    assert br.members == (2,) and br.cutoff == 2.0
    assert br.omega.dtype == np.float64 and br.omega.tolist() == [2.0, 2.0, 2.0, 2.0]


# -------------------------------------------------------------------------------------------- discrete_optical

def _dispersion(omega, modes, k):
    from grainmech.runtime.mechanics.dispersion import Dispersion

    m, nb = omega.shape
    return Dispersion(wavevectors=np.stack([k, 0.0 * k], axis=1), omega=omega, shares=np.zeros((m, nb, 3)),
                      labels=("acoustic",) + ("optical",) * (nb - 1), modes=modes, dofs=np.arange(nb))


def test_discrete_optical_is_none_without_modes_or_k0_and_follows_otherwise():
    k = np.linspace(0.0, 0.3, 4)
    omega, modes = _fixed_modes(k, [lambda k: k, lambda k: 1.0 + 10.0 * k, lambda k: 1.5 + 0.0 * k])
    assert optical.discrete_optical(_dispersion(omega, None, k), np.ones(3), k) is None      # modes not kept
    assert optical.discrete_optical(_dispersion(omega, modes, k), np.ones(3), k + 0.1) is None   # not from k = 0
    assert optical.discrete_optical(_dispersion(omega[:0], modes[:0], k[:0]), np.ones(3), k[:0]) is None  # empty
    br = optical.discrete_optical(_dispersion(omega, modes, k), np.ones(3), k)
    np.testing.assert_allclose(br.omega, 1.0 + 10.0 * k, rtol=1e-15)     # A by hand, as above


def test_discrete_entry_keys_and_values():
    assert optical.discrete_entry(None) == {"omega": None, "null": optical.NOT_FOLLOWED_REASON}
    br = optical.OpticalBranch(omega=np.array([1.0, 1.5]), cutoff=1.0, members=(3, 4), min_overlap=0.75)
    assert optical.discrete_entry(br) == {
        "omega": [1.0, 1.5], "cutoff_rad_s": 1.0, "multiplicity": 2, "members_at_k0": [3, 4], "min_overlap": 0.75,
        "degenerate_rule": "a g-fold k = 0 cut-off: all g members followed, the lowest of them at each k"}


# --------------------------------------------------------------------------------------------- branch_validity

def test_branch_validity_refusals_word_for_word():
    k = np.linspace(0.0, 0.3, 4)
    w = 1.0 + k

    def shapes(*s):
        return _full("branch_validity needs k_mag [m] from k = 0 and two branches [m], got " + ", ".join(map(str, s)))

    with pytest.raises(ValueError, match=shapes([4, 1], [4, 1], [4, 1])):      # k_mag not one line
        optical.branch_validity(k[:, None], w[:, None], w[:, None], (0.01,), 1.0)
    with pytest.raises(ValueError, match=shapes([4], [3], [4])):               # the discrete branch short
        optical.branch_validity(k, w[:3], w, (0.01,), 1.0)
    with pytest.raises(ValueError, match=shapes([4], [4], [3])):               # the model branch short
        optical.branch_validity(k, w, w[:3], (0.01,), 1.0)
    wd = np.array([0.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=_full("the discrete optical cut-off must be positive, got 0.0")):
        optical.branch_validity(k, wd, w, (0.01,), 1.0)


def test_branch_validity_at_the_cutoff_boundaries():
    k = np.linspace(0.0, 0.3, 4)
    wd = np.array([0.5, 1.0, 1.0, 1.0])            # a cut-off below 1 rad/s is still a positive one
    # the k = 0 error exactly at the tolerance (0.625 - 0.5) / 0.5 = 0.25, exact in binary: within it
    wm = np.array([0.625, 1.0, 1.0, 1.0])
    v = optical.branch_validity(k, wd, wm, (0.25,), 2.0)[0]
    assert v == {"tol": 0.25, "k_per_mm": 0.3, "omega_rad_s": 1.0,
                 "wavelength_in_diameters": 2 * np.pi / (0.3 * 2.0), "whole_range": True}
    # beyond it: the null entry, every key
    v = optical.branch_validity(k, wd, wm, (0.2,), 2.0)[0]
    assert v == {"tol": 0.2, "k_per_mm": None, "omega_rad_s": None, "wavelength_in_diameters": None,
                 "whole_range": False, "null": optical.CUTOFF_REASON}
    # a model cut-off that does not propagate (NaN) misses every tolerance
    assert optical.branch_validity(k, wd, np.array([np.nan, 1.0, 1.0, 1.0]), (0.2,), 2.0)[0]["null"] == \
        optical.CUTOFF_REASON
    # a model branch that does not propagate at the first |k| > 0 only: the cut-off is met, validity's own null
    wm = np.array([0.5, np.nan, 1.0, 1.0])
    assert optical.branch_validity(k, wd, wm, (0.2,), 2.0)[0]["null"] == MISSED_REASON


# ------------------------------------------------------------------------------------ the models' own branches

def _line(n=11, k_max=0.3):
    """A line along x from k = 0: wave vectors [n, 2] 1/mm and their lengths."""
    k = np.linspace(0.0, k_max, n)
    return np.stack([k, 0.0 * k], axis=1), k


def _relaxed(mu_c=5.0):
    from grainmech.runtime.mechanics.relaxed_micromorphic import RelaxedMicromorphic, macro_stiffness

    C_e, C_micro = np.diag([1.0, 2.0, 3.0]), np.diag([10.0, 20.0, 30.0])
    return RelaxedMicromorphic(C_M=macro_stiffness(C_e, C_micro), C_e=C_e, C_micro=C_micro, mu_c=mu_c, mu_e_Lc2=1.0,
                               J=L2 * np.eye(4), rho_bar=RHO)


def _cosserat(kappa=2.0):
    from grainmech.runtime.mechanics.cosserat import CosseratConstants

    return CosseratConstants(C_M=C_M, F=np.zeros(3), kappa=kappa, B=0.5 * np.eye(2), rho=RHO, j=L2,
                             determined=("kappa", "B", "rho", "j"), fitted=("C_M", "F"), residual=0.0,
                             residuals={"0": 0.0, "1": 0.0, "2": 0.0}, stable=True)


def test_micromorphic_cutoff_is_the_lowest_micro_stiffness_over_its_inertia():
    """At ``k = 0`` the micromorphic matrix is ``C^m / (rho ell2)`` on the micro fields (the displacement rows
    vanish): with a diagonal ``C^m`` the optical cut-offs are ``sqrt(1e15 C^m_ii / (rho ell2))``, the lowest
    ``sqrt(1e15 * 1 / (2000 * 0.05)) = sqrt(1e13)`` rad/s, on ``psi'11`` (row 2)."""
    kv, k = _line()
    br = optical.model_optical("micromorphic", MICRO, None, kv, k, RHO)
    # 6x6 dense eigh at k = 0: a few ulps of the largest eigenvalue 4e13; 1e-14 relative on the root
    assert br.cutoff == pytest.approx(np.sqrt(UNIT * 1.0 / (RHO * L2)), rel=1e-14)
    assert br.members == (2,) and br.multiplicity == 1


def test_the_optical_candidates_are_judged_at_k0_not_where_a_coarse_line_has_hybridised():
    # a line of two wave vectors, the second at |k| = 2 /mm with A = 0.01 I: there the lowest optical mode has
    # hybridised with the upper acoustic one, so the second sorted mode holds a displacement share of 0.1 only (a
    # dense eigh of the same matrix in the test); only the k = 0 shares (0 or 1: the displacement decouples) say
    # which modes are optical, and the cut-off is the k = 0 one by hand, sqrt(1e13)
    kv, k = _line(2, 2.0)
    consts = dict(MICRO, A=0.01 * np.eye(8))
    from grainmech.generated import dispersion_2d as gen

    V = np.linalg.eigh(gen.micromorphic(C_M, C_m, consts["A"], kv, RHO, L2))[1]
    share = np.sum(V[1, :2, :] ** 2, axis=0)
    assert share[1] < 0.5                                          # hybridised at |k| = 2 /mm
    br = optical.model_optical("micromorphic", consts, None, kv, k, RHO)
    assert br.cutoff == pytest.approx(np.sqrt(UNIT / (RHO * L2)), rel=1e-14)    # as above
    assert br.members == (2,)


def test_relaxed_micromorphic_cutoff_is_its_micro_rotation_by_hand():
    """At ``k = 0`` (``grad u = 0``) the relaxed energy is ``1/2 (C_e + C_micro)_11 P11^2 + 1/2 (C_e + C_micro)_22
    P22^2 + 1/2 (C_e + C_micro)_33 (P12 + P21)^2 + 1/2 mu_c (P12 - P21)^2`` (Voigt ``2 e12 = P12 + P21``, ``mu_c
    |skew P|^2``), the inertia ``rho J P_t . P_t`` with ``J = j I``: the micro-rotation ``P12 = -P21`` has
    ``omega^2 = 2 mu_c / (rho j)``, the lowest of ``11, 22, 66, 10`` GPa: ``sqrt(1e15 * 10 / (2000 * 0.05)) = 1e7``
    rad/s."""
    kv, k = _line()
    br = optical.model_optical("relaxed_micromorphic", None, _relaxed(), kv, k, RHO)
    assert br.cutoff == pytest.approx(1e7, rel=1e-14)              # 6x6 dense eigh, as above
    assert br.multiplicity == 1
    # along the line the branch is the followed micro-rotation: its frequency rises from the cut-off
    assert br.omega[0] == br.cutoff and np.all(np.diff(br.omega) > 0)


def test_cosserat_cutoff_is_kappa_over_its_rotary_inertia_by_hand():
    """At ``k = 0`` the Cosserat energy is ``1/2 kappa phi^2`` (``r = omega - phi``, ``omega = 0``) against the
    kinetic ``1/2 rho j phi_t^2``: ``omega^2 = 1e15 kappa / (rho j) = 1e15 * 2 / (2000 * 0.05) = 2e13``."""
    kv, k = _line()
    br = optical.model_optical("cosserat", None, _cosserat(), kv, k, RHO)
    assert br.cutoff == pytest.approx(np.sqrt(2e13), rel=1e-14)   # 3x3 dense eigh, as above
    assert br.members == (2,) and br.multiplicity == 1


def test_model_modes_refusals_word_for_word():
    kv, _ = _line()
    with pytest.raises(ValueError, match=_full("model 'micromorphic' needs C_m, ell2")):
        optical.model_modes("micromorphic", {"C_M": C_M, "A": np.eye(8)}, None, kv, RHO)
    with pytest.raises(ValueError, match=_full("model 'cauchy' has no optical branch; the models with one are "
                                               "micromorphic, relaxed_micromorphic, cosserat, "
                                               "inertia_gradient_optical")):
        optical.model_modes("cauchy", MICRO, None, kv, RHO)


def test_an_indefinite_micro_stiffness_has_no_cutoff():
    # C^m_11 < 0: omega^2 = 1e15 * (-0.01) / (rho ell2) < 0 at k = 0; on a line of two wave vectors the second,
    # |k| = 0.3 /mm, is stable (the A k^2 terms: a dense eigh in the test), so the k = 0 row is what is judged
    kv, k = _line(2, 0.3)
    consts = dict(MICRO, C_m=np.diag([-0.01, 2.0, 3.0, 4.0]))
    from grainmech.generated import dispersion_2d as gen

    assert np.all(np.linalg.eigvalsh(gen.micromorphic(C_M, consts["C_m"], consts["A"], kv[1:], RHO, L2)) >= 0)
    with pytest.raises(optical.IndefiniteCutoff, match=_full("model 'micromorphic' has omega^2 < 0 at k = 0: "
                                                             + optical.INDEFINITE_REASON)):
        optical.model_optical("micromorphic", consts, None, kv, k, RHO)
    disc = optical.OpticalBranch(omega=np.full(k.size, 1e6), cutoff=1e6, members=(2,), min_overlap=1.0)
    assert optical.optical_entry("micromorphic", consts, None, kv, k, RHO, disc, (0.01,), 1.0) == {
        "validity": None, "null": optical.INDEFINITE_REASON, "discrete_cutoff_rad_s": 1e6}


# --------------------------------------------------------------------------------------- optical_entry, line_entry

def _micro_reference(kv):
    """The micromorphic branch on ``psi'11`` by a dense reference: at each wave vector the eigenvector of the
    generated matrix with the largest weight on row 2 (on this short line the branch stays mostly ``psi'11``),
    its frequency and the smallest overlap ``|v_i . v_i+1|^2`` of consecutive ones."""
    from grainmech.generated import dispersion_2d as gen

    w2, V = np.linalg.eigh(gen.micromorphic(C_M, C_m, np.eye(8), kv, RHO, L2))
    pick = np.argmax(V[:, 2, :] ** 2, axis=1)
    v = V[np.arange(len(kv)), :, pick]
    return np.sqrt(w2[np.arange(len(kv)), pick]), float(np.min(np.sum(v[:-1] * v[1:], axis=1) ** 2))


def test_optical_entry_keys_and_values_against_a_dense_reference():
    kv, k = _line()
    ref, ref_overlap = _micro_reference(kv)
    # the discrete branch: the model's, 0.2 % above up to |k| = 0.15, 3 % above beyond (relative errors
    # 0.002 / 1.002 and 0.03 / 1.03 of the model against it)
    wd = ref * np.where(k <= 0.15 + 1e-12, 1.002, 1.03)
    disc = optical.OpticalBranch(omega=wd, cutoff=float(wd[0]), members=(5,), min_overlap=0.9)
    e = optical.optical_entry("micromorphic", MICRO, None, kv, k, RHO, disc, (0.01, 0.05), 2.0)
    assert set(e) == {"cutoff_rad_s", "discrete_cutoff_rad_s", "cutoff_relative_error", "cutoff_origin",
                      "multiplicity", "min_overlap", "omega", "validity"}
    # the cut-off by hand, sqrt(1e13) (6x6 dense eigh at k = 0, as above)
    assert e["cutoff_rad_s"] == pytest.approx(np.sqrt(UNIT / (RHO * L2)), rel=1e-14)
    assert e["discrete_cutoff_rad_s"] == wd[0]
    # 0.002 / 1.002 from two roots each within 1e-14: 1e-14 / 0.002 relative, 1e-10 covers it
    assert e["cutoff_relative_error"] == pytest.approx(0.002 / 1.002, rel=1e-10)
    assert e["cutoff_origin"] == optical.CUTOFF_ORIGIN["micromorphic"] and e["multiplicity"] == 1
    # overlaps of unit eigenvectors: round-off of a few 1e-16 on a sum of six products
    assert e["min_overlap"] == pytest.approx(ref_overlap, abs=1e-12)
    assert all(isinstance(x, float) for x in e["omega"])
    # eigh in the module against eigh here of the same 6x6 matrices: a few ulps of the largest eigenvalue (4e13)
    # on omega^2 >= 1e13, so 1e-12 relative on a root covers it
    np.testing.assert_allclose(e["omega"], ref, rtol=1e-12)
    v1, v5 = e["validity"]
    # by hand: within 1 % up to the last |k| <= 0.15 (0.15 /mm, wavelength 2 pi / (0.15 * 2) diameters), within
    # 5 % over the whole line (up to 0.3 /mm); k are linspace points, taken not computed
    assert v1["k_per_mm"] == k[5] and v1["whole_range"] is False
    assert v1["wavelength_in_diameters"] == pytest.approx(2 * np.pi / (0.15 * 2.0), rel=1e-14)
    assert v1["omega_rad_s"] == wd[5]
    assert v5["k_per_mm"] == k[-1] and v5["whole_range"] is True
    # the discrete branch not followed: no model branch is computed
    assert optical.optical_entry("micromorphic", MICRO, None, kv, k, RHO, None, (0.01,), 2.0) == {
        "validity": None, "null": optical.NOT_FOLLOWED_REASON}
    assert optical.optical_entry("cauchy", MICRO, None, kv, k, RHO, disc, (0.01,), 2.0) is None


@pytest.mark.parametrize("model, fitted, cutoff", [
    ("relaxed_micromorphic", _relaxed(), 1e7),              # 2 mu_c / (rho j), by hand above
    ("cosserat", _cosserat(), np.sqrt(2e13)),              # kappa / (rho j), by hand above
])
def test_line_entry_of_a_fitted_model_reaches_its_own_branch(model, fitted, cutoff):
    kv, k = _line()
    disc = optical.OpticalBranch(omega=np.full(k.size, 0.5 * cutoff), cutoff=0.5 * cutoff, members=(3,),
                                 min_overlap=1.0)
    e = optical.line_entry(model, None, fitted, None, kv, k, RHO, disc, (0.01,), 1.0, training=False)
    assert e["cutoff_rad_s"] == pytest.approx(cutoff, rel=1e-14)   # dense eigh, as above
    assert e["cutoff_relative_error"] == pytest.approx(1.0, rel=1e-13)   # |c - c/2| / (c/2), one root's round-off
    assert e["cutoff_origin"] == optical.CUTOFF_ORIGIN[model]
    assert e["validity"][0]["null"] == optical.CUTOFF_REASON


def test_line_entry_nulls_word_for_word_and_its_validity_in_diameters():
    kv, k = _line()
    ref, _ = _micro_reference(kv)
    disc = optical.OpticalBranch(omega=ref.copy(), cutoff=float(ref[0]), members=(5,), min_overlap=1.0)
    args = (MICRO, None)
    assert optical.line_entry("gradient", *args, None, kv, k, RHO, disc, (0.01,), 1.0, False) == {
        "validity": None, "null": optical.NO_OPTICAL_REASON}
    assert optical.line_entry("gradient", *args, "anything", kv, k, RHO, disc, (0.01,), 1.0, True) == {
        "validity": None, "null": optical.NO_OPTICAL_REASON}      # no optical branch comes first
    assert optical.line_entry("micromorphic", *args, "C^m is indefinite", kv, k, RHO, disc, (0.01,), 1.0, True) == {
        "validity": None, "null": "the model was refused: C^m is indefinite"}   # a refusal before training
    assert optical.line_entry("cosserat", None, _cosserat(), None, kv, k, RHO, disc, (0.01,), 1.0, True) == {
        "validity": None, "null": TRAINING_REASON}
    # the model against its own branch (eigh against eigh, 1e-12 apart): whole range, wavelength 2 pi / (0.3 d)
    v = optical.line_entry("micromorphic", *args, None, kv, k, RHO, disc, (0.01,), 4.0, False)["validity"][0]
    assert v["whole_range"] is True
    assert v["wavelength_in_diameters"] == pytest.approx(2 * np.pi / (0.3 * 4.0), rel=1e-14)   # one division
