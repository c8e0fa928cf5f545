"""``runtime/mechanics/relaxed_micromorphic.py`` by hand: the fit's deterministic start and its records, the
cut-offs it imposes or chooses, the k = 0 cut-offs of an assembly, the branch picking, the refusals' words, the
Jacobian's ``d(omega / w) / d lambda`` at and above ``omega = 0``.

A fit stopped after its first evaluation (``max_nfev=1``) returns the best of its ``STARTS``, which the module
docstring defines: ``D = f_D C^M`` (so ``C_micro = (1 + f_D) C^M``, ``C_e = (1 + f_D) C^M / f_D``), ``mu_c = f_c
c_scale``, ``mu_e L_c^2 = f_L c_scale d^2``, ``Q = I``, free cut-offs ``w_scale (1/2 + i)``.  The training data are
made from the first start's model (frequencies 1 % high, ``d`` 2 % high), so that start is the best by far and its
records are known in closed form.  The k = 0 cut-offs are checked against a dense generalized eigenproblem and
projections onto the uniform micro-distortion fields written here.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.assembly import Assembly, paper_assembly
from grainmech.runtime.mechanics import relaxed_micromorphic as rm
from grainmech.runtime.mechanics.dispersion import bloch_system
from grainmech.runtime.mechanics.inertia_gradient import d_directions

#: isotropic C^M: its Christoffel eigenvalues are C11 = 26 and C33 = 8.6 GPa in every direction (c_scale = 26)
C_ISO = np.array([[26.0, 8.8, 0.0], [8.8, 26.0, 0.0], [0.0, 0.0, 8.6]])
RHO, DIAMETER = 2650.0, 0.8
#: cut-offs (rad/s) whose last two are 6e6 (1/2 + 1) and 6e6 (1/2 + 2): the free ones of a fit given the first two
CUT = np.array([4e6, 6e6, 9e6, 1.5e7])


def start_model(cut, f_D=1.0, f_c=0.3, f_L=0.1):
    """The model of a start, with the micro-inertia ``J = (1e15 / rho) K0^1/2 diag(cut^-2) K0^1/2`` (``Q = I``)."""
    C_micro = (1 + f_D) * C_ISO
    C_e = (1 + f_D) / f_D * C_ISO
    mu_c, mu_L = f_c * 26.0, f_L * 26.0 * DIAMETER**2
    K0 = gen.relaxed_micromorphic(C_e, C_micro, mu_c, mu_L, np.zeros(2), 1.0)[2:, 2:] / 1e15
    R = scipy.linalg.sqrtm(K0).real
    J = 1e15 / RHO * R @ np.diag(1.0 / np.asarray(cut) ** 2) @ R
    return rm.RelaxedMicromorphic(C_ISO, C_e, C_micro, mu_c, mu_L, 0.5 * (J + J.T), RHO)


def lines(angles=(0.3, 1.5), kk=(0.2, 0.6, 1.0)):
    return [np.asarray(kk)[:, None] * np.array([np.cos(t), np.sin(t)]) for t in angles]


def training(truth, perm):
    k = np.concatenate(lines())
    w = np.concatenate([truth.omega(line) for line in lines()]) * 1.01
    return k[perm], w[perm]


PERM = np.array([4, 0, 5, 2, 1, 3])     # the fit must group the points into lines and order them by |k| itself


def test_a_fit_stopped_at_its_first_evaluation_returns_the_first_start_with_its_records():
    truth = start_model(CUT)
    k, w = training(truth, PERM)
    d = 1.02 * truth.d(d_directions())
    m = rm.fit_relaxed_micromorphic(C_ISO, RHO, d, CUT, k, w, diameter=DIAMETER, max_nfev=1)
    # the start is built by Cholesky factors and inverses of C^M: round-off of a few ulps of 26 GPa
    np.testing.assert_allclose(m.C_micro, 2 * C_ISO, rtol=0, atol=1e-13 * 52)
    np.testing.assert_allclose(m.C_e, 2 * C_ISO, rtol=0, atol=1e-12 * 52)
    assert m.mu_c == pytest.approx(0.3 * 26.0, rel=1e-14)
    assert m.mu_e_Lc2 == pytest.approx(0.1 * 26.0 * DIAMETER**2, rel=1e-14)
    np.testing.assert_allclose(m.J, truth.J, rtol=0, atol=1e-10 * np.abs(truth.J).max())
    # the cut-offs are imposed exactly (eigenvalues of J^-1 K0, relative round-off of the 1e13 range of omega^2)
    np.testing.assert_allclose(m.cutoffs(), CUT, rtol=1e-9)
    assert m.rho_bar == RHO and m.stable
    f = m.fit
    assert set(f) == {"training_points", "d_directions", "d_weight", "ridge", "starts", "cutoffs_determined_rad_s",
                      "cutoffs_fitted", "max_relative_omega_error_training", "max_relative_d_residual",
                      "max_relative_C_M_residual", "c_scale_GPa", "evaluations", "status", "stopped", "max_nfev",
                      "cost", "optimality", "parameters", "jacobian_evaluations", "tolerances"}
    # stopped at its one evaluation: least_squares' status 0, said in words
    assert (f["evaluations"], f["max_nfev"], f["status"]) == (1, 1, 0) and "max_nfev" in f["stopped"]
    assert (f["training_points"], f["d_directions"], f["starts"], f["cutoffs_fitted"]) == (6, 36, 2, 0)
    assert f["d_weight"] == 10.0 and f["ridge"] == 1e-3 and f["cutoffs_determined_rad_s"] == CUT.tolist()
    # model = truth: the training frequencies are 1.01 times the model's, d 1.02 times
    assert f["max_relative_omega_error_training"] == pytest.approx(1 - 1 / 1.01, rel=1e-8)
    assert f["max_relative_d_residual"] == pytest.approx(0.02 / 1.02, rel=1e-8)
    assert f["max_relative_C_M_residual"] < 1e-14
    assert f["c_scale_GPa"] == pytest.approx(26.0, rel=1e-14)
    assert f["evaluations"] == 1 and f["status"] == 0
    assert m.determined == ("C_M", "rho_bar", "d(n)", "cut-offs")


def test_cutoffs_the_fit_is_not_given_start_at_half_integers_of_the_scale():
    # two given: the other two start at w_scale (1/2 + 1), w_scale (1/2 + 2) with w_scale the largest given (6e6)
    truth = start_model(CUT)
    k, w = training(truth, PERM)
    d = 1.02 * truth.d(d_directions())
    m = rm.fit_relaxed_micromorphic(C_ISO, RHO, d, CUT[:2], k, w, diameter=DIAMETER, max_nfev=1)
    np.testing.assert_allclose(m.cutoffs(), CUT, rtol=1e-9)
    assert m.fit["cutoffs_fitted"] == 2 and m.fit["cutoffs_determined_rad_s"] == [4e6, 6e6]
    np.testing.assert_allclose(m.J, truth.J, rtol=0, atol=1e-10 * np.abs(truth.J).max())
    # none given: w_scale = sqrt(1e15 c_scale / rho) / d, the shear-free wave's omega at k = 1/d
    scale = np.sqrt(1e15 * 26.0 / RHO) / DIAMETER
    cut = scale * np.array([1.5, 2.5, 3.5, 4.5])
    truth = start_model(cut)
    k, w = training(truth, PERM)
    m = rm.fit_relaxed_micromorphic(C_ISO, RHO, 1.02 * truth.d(d_directions()), [], k, w, diameter=DIAMETER,
                                    max_nfev=1)
    np.testing.assert_allclose(m.cutoffs(), cut, rtol=1e-9)
    assert m.fit["cutoffs_fitted"] == 4 and m.fit["cutoffs_determined_rad_s"] == []
    assert m.fit["max_relative_omega_error_training"] == pytest.approx(1 - 1 / 1.01, rel=1e-8)


def test_a_few_steps_of_the_fit_move_towards_the_data():
    # data of a model away from both starts (mu_c, mu_e L_c^2 and the micro-inertia's scale changed): after a few
    # evaluations the training error is below the best start's
    truth = start_model(CUT * 0.8, f_c=0.6, f_L=0.3)
    k, w = training(truth, PERM)
    w = w / 1.01
    d = truth.d(d_directions())
    first = rm.fit_relaxed_micromorphic(C_ISO, RHO, d, CUT * 0.8, k, w, diameter=DIAMETER, max_nfev=1)
    later = rm.fit_relaxed_micromorphic(C_ISO, RHO, d, CUT * 0.8, k, w, diameter=DIAMETER, max_nfev=6)
    e0, e1 = (m.fit["max_relative_omega_error_training"] for m in (first, later))
    r0, r1 = (m.fit["max_relative_d_residual"] for m in (first, later))
    # measured: 0.014 -> 1e-4 (frequencies), 0.011 -> 5e-5 (d); a twentieth leaves room for another path
    assert max(e1, r1) < 0.05 * max(e0, r0), (e0, e1, r0, r1)
    np.testing.assert_allclose(later.cutoffs(), CUT * 0.8, rtol=1e-9)
    np.testing.assert_allclose(rm.macro_stiffness(later.C_e, later.C_micro), C_ISO, rtol=0, atol=1e-12 * 26)
    assert later.stable


@pytest.mark.parametrize("args, words", [
    ({"C_M": np.eye(6)}, "the relaxed micromorphic model is 2-D: C_M must be 3x3 (Voigt 11, 22, 12), got [6, 6]"),
    ({"C_M": np.eye(2)}, "C_M must be 3x3 (Voigt 11, 22, 12), got [2, 2]"),
    ({"C_M": np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])},
     "C_M must be positive definite: the relaxed model's C_e and C_micro are built from it"),
    ({"rho_bar": float("nan")}, "rho_bar must be positive, got nan"),
    ({"rho_bar": 0.0}, "rho_bar must be positive, got 0.0"),
    ({"rho_bar": float("inf")}, "rho_bar must be positive, got inf"),
    ({"cutoffs": [1e6] * 5}, "at most four positive finite k = 0 cut-offs expected, got [1000000.0, 1000000.0, "
                             "1000000.0, 1000000.0, 1000000.0]"),
    ({"cutoffs": [1e6, 0.0]}, "at most four positive finite k = 0 cut-offs expected, got [1000000.0, 0.0]"),
    ({"cutoffs": [float("inf")]}, "cut-offs expected, got [inf]"),
    ({"d_exact": -np.ones((3, 2))}, "d_exact must be [36, 2] at inertia_gradient.d_directions(), got [3, 2]"),
    ({"d_exact": np.zeros((36, 2))},
     "the exact long-wave d vanishes in every direction: nothing to identify the micro-inertia from"),
])
def test_fit_refusals_have_exact_words(args, words):
    kw = {"C_M": C_ISO, "rho_bar": RHO, "d_exact": -np.ones((36, 2)), "cutoffs": [],
          "wavevectors": np.array([[1.0, 0.0]]), "omega": np.array([[1e6, 2e6]])}
    kw.update(args)
    with pytest.raises(ValueError, match=re.escape(words) + "$"):
        rm.fit_relaxed_micromorphic(kw["C_M"], kw["rho_bar"], kw["d_exact"], kw["cutoffs"], kw["wavevectors"],
                                    kw["omega"], diameter=1.0)


def test_fit_checks_accept_small_positive_values():
    # C^M of eigenvalues below 1 GPa, rho_bar 0.5, a cut-off of 0.5 rad/s pass their checks: each call stops at the
    # next check instead (the cut-offs' count, d_exact's shape)
    d, k, w = -np.ones((36, 2)), np.array([[1.0, 0.0]]), np.array([[1e6, 2e6]])
    with pytest.raises(ValueError, match="^at most four positive finite k = 0 cut-offs"):
        rm.fit_relaxed_micromorphic(0.01 * C_ISO, 0.5, d, [1e6] * 5, k, w, diameter=1.0)
    with pytest.raises(ValueError, match=r"^d_exact must be \[36, 2\]"):
        rm.fit_relaxed_micromorphic(C_ISO, RHO, d[:2], [0.5], k, w, diameter=1.0)
    with pytest.raises(ValueError, match="^the relaxed micromorphic fit needs at least one training wave vector$"):
        rm.fit_relaxed_micromorphic(C_ISO, RHO, d, [], np.zeros((0, 2)), np.zeros((0, 2)), diameter=1.0)
    # d_exact of largest magnitude 0.5 kN is not "vanishing": the fit runs
    truth = start_model(CUT)
    kk, ww = training(truth, PERM)
    dd = truth.d(d_directions())
    m = rm.fit_relaxed_micromorphic(C_ISO, RHO, 0.5 * dd / np.abs(dd).max(), CUT, kk, ww, diameter=DIAMETER,
                                    max_nfev=1)
    assert np.isfinite(m.fit["max_relative_d_residual"])


def test_acoustic_pair_by_displacement_share_and_lines_followed_in_any_order():
    w = np.array([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])
    Y = np.zeros((2, 6, 6))
    # displacement rows 0, 1: shares 0.9 (col 4), 0.8 (col 1), 0.5 (col 0) and 0.6 (col 5), 0.7 (col 2) in row 2
    Y[0, :2, 4], Y[0, :2, 1], Y[0, :2, 0] = [0.9**0.5, 0.0], [0.0, 0.8**0.5], [0.5**0.5, 0.0]
    Y[1, :2, 5], Y[1, :2, 2], Y[1, 0, 3] = [0.6**0.5, 0.0], [0.0, 0.7**0.5], 0.1
    Y[0, 2, 3] = Y[1, 2, 0] = 0.99**0.5      # large micro-distortion parts (row 2), which are no displacement share
    np.testing.assert_array_equal(rm.acoustic_by_share(w, Y), [[2.0, 5.0], [3.0, 6.0]])
    m = start_model(CUT)
    three = lines((0.0, 0.3, 0.4), (0.2, 0.6, 1.0, 1.4))       # along x, and two lines 0.1 rad apart
    k = np.concatenate(three)
    perm = np.random.default_rng(3).permutation(len(k))
    want = np.concatenate([m.omega(line) for line in three])
    got = rm.follow_lines(*m.branches(k[perm]), k[perm])
    # the same eigenproblems solved for the same wave vectors: identical up to the eigensolver's round-off
    np.testing.assert_allclose(got, want[perm], rtol=1e-12)
    k = np.concatenate(lines())
    # omega(follow=False) and a line through k = 0 (the two lowest there)
    np.testing.assert_allclose(m.omega(k, follow=False), rm.acoustic_by_share(*m.branches(k)), rtol=0, atol=0)
    line0 = np.concatenate([[[0.0, 0.0]], lines()[0]])
    w0 = m.omega(line0)
    np.testing.assert_allclose(w0[0], m.branches(np.zeros((1, 2)))[0][0, :2], rtol=0, atol=0)
    np.testing.assert_allclose(w0[1:], m.omega(lines()[0]), rtol=1e-12)


def test_stability_and_records_of_a_model():
    m = start_model(CUT)
    assert m.stable
    assert not rm.RelaxedMicromorphic(-C_ISO, m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2, m.J, RHO).stable
    assert rm.constants_stable(m.C_e, m.C_micro, 1e-9, 0.0, m.J)
    assert not rm.constants_stable(m.C_e, m.C_micro, 1.0, -1e-9, m.J)
    assert not rm.constants_stable(-m.C_e, m.C_micro, 1.0, 0.0, m.J)
    assert not rm.constants_stable(m.C_e, -m.C_micro, 1.0, 0.0, m.J)
    d = m.to_dict()
    assert d["model"] == "relaxed_micromorphic" and d["units"] == {
        "C_M": "GPa", "C_e": "GPa", "C_micro": "GPa", "mu_c": "GPa", "mu_e_Lc2": "GPa mm^2", "J": "mm^2",
        "rho_bar": "kg/m^3", "cutoffs": "rad/s"}
    np.testing.assert_allclose(d["cutoffs"], CUT, rtol=1e-9)
    assert d["stable"] is True and d["rho_bar"] == RHO and d["mu_c"] == m.mu_c and d["mu_e_Lc2"] == m.mu_e_Lc2
    assert d["determined"] == ["C_M", "rho_bar", "d(n)", "cut-offs"]
    assert d["fitted"] == ["C_micro (C_e from C_M)", "mu_c", "mu_e_Lc2", "J eigenbasis"]
    for name in ("C_M", "C_e", "C_micro", "J"):
        np.testing.assert_array_equal(d[name], getattr(m, name))
    assert set(d) == {"model", "units", "C_M", "C_e", "C_micro", "mu_c", "mu_e_Lc2", "J", "rho_bar", "cutoffs",
                      "stable", "determined", "fitted", "fit"}
    assert d["fit"] == {} and replace(m, fit={"evaluations": 3}).to_dict()["fit"] == {"evaluations": 3}
    # C_M = C_micro (C_e + C_micro)^-1 C_e: 2C (4C)^-1 2C = C, and a non-symmetric product is symmetrised
    np.testing.assert_allclose(rm.macro_stiffness(2 * C_ISO, 2 * C_ISO), C_ISO, rtol=0, atol=1e-14 * 26)


def _fields(bs):
    """Uniform micro-distortions ``u_g = P (x_g - x_bar)``, ``P = e_i e_j`` for (11, 22, 12, 21), on the
    translations."""
    grain = bs.system.dofs // 3
    x = bs.system.centres[grain]
    t = bs.kind < 2
    xbar = (bs.mass[t][:, None] * x[t]).sum(axis=0) / bs.mass[t].sum()
    F = np.zeros((bs.n_dofs, 4))
    for col, (i, j) in enumerate(((0, 0), (1, 1), (0, 1), (1, 0))):
        F[bs.kind == i, col] = x[bs.kind == i, j] - xbar[j]
    return F


def _assembly(name):
    if name == "one disk":      # a square cell of one disk touching its images: no micro-distortion field
        return Assembly(centres=np.array([[0.5, 0.5]]), radii=np.array([0.5]), cell=np.eye(2), name=name)
    if name == "two disks":     # a large and a small disk (centred square cell): unequal masses and inertias
        return Assembly(centres=np.array([[0.0, 0.0], [0.5, 0.5]]), radii=np.array([0.45, 1 / np.sqrt(2) - 0.45]),
                        cell=np.eye(2), name=name)
    return paper_assembly(name)


@pytest.mark.parametrize("name, span", [("A", 2), ("B", 4), ("one disk", 0), ("two disks", 2)])
def test_k0_cutoffs_are_the_optical_modes_closest_to_uniform_micro_distortions(name, span):
    kw = dict(k_n=17.5, k_s=8.75, G=5.0)
    bs = bloch_system(_assembly(name), **kw)
    K0 = bs.K(np.zeros(2)).toarray().real
    w2, U = scipy.linalg.eigh(K0, np.diag(bs.mass))         # M-orthonormal modes
    omega = np.sqrt(np.clip(w2, 0.0, None))
    Mh = np.sqrt(bs.mass)
    # the squared norm of each mass-weighted mode's projection onto the fields' span (least squares, rank-revealing)
    A = Mh[:, None] * _fields(bs)
    Y = Mh[:, None] * U
    P = A @ np.linalg.lstsq(A, Y, rcond=1e-8)[0]
    weight = np.sum(P**2, axis=0)
    for above in (None, 5.5e6, 1.29e7):
        r = rm.discrete_cutoffs(bs, **kw) if above is None else rm.discrete_cutoffs(bs, above=above, **kw)
        above = 0.0 if above is None else above
        optical = [b for b in range(2, bs.n_dofs) if omega[b] > above]
        top = sorted(sorted(optical, key=lambda b: -weight[b])[:min(span, len(optical))])
        assert r["span"] == min(span, len(optical)) and r["above"] == above
        # dense eigh against the module's path (the same K(0)): round-off of 1e-12 of the spectrum's range
        np.testing.assert_allclose(r["omega"], omega[top], rtol=1e-9)
        np.testing.assert_allclose(r["weights"], weight[top], rtol=0, atol=1e-9)
        np.testing.assert_allclose(r["spectrum"][2:], omega[2:], rtol=1e-9)
        np.testing.assert_allclose(r["spectrum_weights"][2:], weight[2:], rtol=0, atol=1e-9)


def _followed_by_overlap(w, Y, kmag):
    """The acoustic pair along a line written here: the two largest displacement shares at the first |k| > 0, then at
    each next point the branch of largest |overlap| with the previous mode (unit metric), ascending at the start."""
    start = int(np.flatnonzero(kmag > 0)[0])
    share = np.sum(Y[start, :2, :] ** 2, axis=0)
    cur = sorted(np.argsort(-share)[:2])
    out = np.empty((len(kmag), 2))
    prev = Y[start][:, cur]
    for i in range(start, len(kmag)):
        if i > start:
            cur = [int(np.argmax(np.abs(prev[:, b] @ Y[i]))) for b in range(2)]
            prev = Y[i][:, cur]
        out[i] = w[i, cur]
    return out


def test_omega_follows_modes_along_a_line_where_the_displacement_share_would_jump():
    # on these lines the acoustic pair meets optical branches: picking by displacement share at each point jumps
    # between branches, following by overlap does not
    m = start_model(CUT)
    for t, kmax in ((0.0, 1.0), (0.3, 2.0)):
        line = np.linspace(0.05, kmax, 30)[:, None] * np.array([np.cos(t), np.sin(t)])
        w, Y = m.branches(line)
        followed = m.omega(line)
        np.testing.assert_allclose(followed, _followed_by_overlap(w, Y, np.hypot(line[:, 0], line[:, 1])), rtol=0,
                                   atol=0)
        by_share = m.omega(line, follow=False)
        np.testing.assert_array_equal(by_share, rm.acoustic_by_share(w, Y))
        assert np.max(np.abs(followed - by_share) / followed) > 0.1     # the two differ here (measured: > 1.3)
    # only k = 0 (nothing to follow): the two lowest, zero: K(0) is block-diagonal with an exact zero displacement
    # block, whose eigenvalues eigh returns as zeros
    w0 = m.omega(np.zeros((2, 2)))
    assert np.all(w0 < 1e-6)
    np.testing.assert_array_equal(m.branches(np.zeros((1, 2)))[0][0, :2], [0.0, 0.0])


def test_k0_cutoffs_pass_the_method_on():
    bs = bloch_system(paper_assembly("A"), k_n=17.5, k_s=8.75, G=5.0)
    with pytest.raises(ValueError, match="^unknown method 'bogus'"):
        rm.discrete_cutoffs(bs, k_n=17.5, k_s=8.75, G=5.0, method="bogus")


def test_the_best_start_is_chosen_by_the_documented_cost():
    """Frequencies of the second start's model, d halfway between the two starts' (a hair nearer the first's): the
    cost ``1/2 |r|^2`` of the module docstring (soft-l1 relative frequency errors, ``D_WEIGHT (d - d_exact) / max
    |d_exact|``, the ridge on the start's parameters) is lower for the second start by 4e-5 of itself, and a fit
    stopped at its first evaluation returns that start."""
    from grainmech.runtime.mechanics.inertia_gradient import soft_l1

    s1, s2 = start_model(CUT), start_model(CUT, f_D=0.3, f_c=1.0, f_L=0.01)
    nd = d_directions()
    w = np.concatenate([s2.omega(line) for line in lines()])
    d = s2.d(nd) + (0.5 + 5e-7) * (s1.d(nd) - s2.d(nd))

    def cost(s, f_D, f_c, f_L):
        theta0 = np.concatenate([np.sqrt(f_D) * np.eye(3)[np.tril_indices(3)], [np.sqrt(f_c), np.sqrt(f_L)],
                                 np.zeros(6)])
        wm = np.concatenate([s.omega(line) for line in lines()])
        r = np.concatenate([soft_l1((wm / w - 1.0).ravel()), 10.0 * (s.d(nd) - d).ravel() / np.abs(d).max(),
                            1e-3 * theta0])
        return 0.5 * np.sum(r**2)

    c1, c2 = cost(s1, 1.0, 0.3, 0.1), cost(s2, 0.3, 1.0, 0.01)
    # the two costs (234) differ by 0.009: far above their round-off (1e-13 relative)
    assert c1 - c2 > 1e-5 * c1, (c1, c2)
    m = rm.fit_relaxed_micromorphic(C_ISO, RHO, d, CUT, np.concatenate(lines()), w, diameter=DIAMETER, max_nfev=1)
    np.testing.assert_allclose(m.C_micro, 1.3 * C_ISO, rtol=0, atol=1e-12 * 26)
    assert m.mu_c == pytest.approx(26.0, rel=1e-14) and m.mu_e_Lc2 == pytest.approx(0.01 * 26.0 * DIAMETER**2, rel=1e-14)


def unit_columns(disp, slots):
    """Six modes [6, 6] with the displacement parts ``disp`` (rows 0, 1) and the rest of each unit norm in its micro
    row ``slots[j]`` (2..5)."""
    Y = np.zeros((6, 6))
    for j, ((y1, y2), s) in enumerate(zip(disp, slots)):
        Y[:2, j] = y1, y2
        Y[s, j] = np.sqrt(1.0 - y1 * y1 - y2 * y2)
    return Y


def test_followed_indices_pick_by_the_displacement_share_at_the_shortest_wave_and_follow_from_there():
    """Three lines.  Angle 0.3, one point: shares ``|y1|^2 + |y2|^2`` 0.81 (column 4), 0.72 (column 2), 0.5 (column 1):
    the pair is columns 2, 4 (the sums ``|y1| + |y2|`` would pick 1 and 2).  Angle 1.2, one point: 0.98 (column 5), 0.9025
    (column 3), 0.82 (column 0): columns 3, 5 (the cubes would pick 0 and 3).  Angle 2.0, two points given longest
    first: at ``|k| = 0.2`` the displacements are columns 1 and 4; at ``|k| = 0.5`` the same six modes in the order
    ``perm``, so the followed pair there is where columns 1 and 4 went: 3 and 5."""
    line1 = unit_columns([(0.1, 0.0), (0.5, 0.5), (0.6, 0.6), (0.0, 0.2), (0.9, 0.0), (0.0, 0.0)], [2, 3, 4, 5, 2, 3])
    line2 = unit_columns([(0.9, 0.1), (0.0, 0.1), (0.2, 0.0), (0.95, 0.0), (0.0, 0.0), (0.7, 0.7)], [2, 3, 4, 5, 2, 3])
    Q0 = np.zeros((6, 6))
    Q0[0, 1] = Q0[1, 4] = 1.0
    Q0[2, 0] = Q0[3, 2] = Q0[4, 3] = Q0[5, 5] = 1.0
    perm = np.array([3, 0, 5, 1, 2, 4])
    Y = np.stack([line1, line2, Q0[:, perm], Q0])
    k = np.array([[np.cos(0.3), np.sin(0.3)], [np.cos(1.2), np.sin(1.2)],
                  [0.5 * np.cos(2.0), 0.5 * np.sin(2.0)], [0.2 * np.cos(2.0), 0.2 * np.sin(2.0)]])
    got = rm.followed_indices(Y, k)
    np.testing.assert_array_equal(got, [[2, 4], [3, 5], [3, 5], [1, 4]])
    w = np.tile(np.arange(10.0, 16.0), (4, 1))
    np.testing.assert_array_equal(rm.follow_lines(w, Y, k), [[12.0, 14.0], [13.0, 15.0], [13.0, 15.0], [11.0, 14.0]])


def test_omega_slope_at_zero_above_zero_and_on_a_vector_of_both_without_a_warning():
    """``d(omega / w) / d lambda`` of ``omega = sqrt(max(lambda, 0))`` by hand: ``1 / (2 omega w)`` for ``omega > 0``
    (``omega = 2, w = 5``: 1 / 20; ``omega = 1/2, w = 5``: 1 / 5; ``omega = 1/2, w = 1/2``: 2; ``omega = 2, w = 8``:
    1 / 32), 0 at ``omega = 0`` (the left-hand derivative: the clipped branch is constant for ``lambda <= 0``), and
    no warning there (the ``1 / 0`` the ``where`` discards is silenced).  Each nonzero entry is one IEEE division
    of 1 by an exact product of halves and small integers, correctly rounded as the decimal literal is: exact."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert rm.omega_slope(0.0, 5.0) == 0.0
        assert rm.omega_slope(2.0, 5.0) == 0.05
        assert rm.omega_slope(0.5, 5.0) == 0.2
        np.testing.assert_array_equal(rm.omega_slope([0.0, 0.5, 2.0, 0.0, 0.5], [3.0, 5.0, 8.0, 0.5, 0.5]),
                                      [0.0, 0.2, 0.03125, 0.0, 2.0])
        # the Jacobian's shapes: omega [m, 2] against w [m, 2], and one w for all
        np.testing.assert_array_equal(rm.omega_slope(np.array([[0.0, 2.0], [0.5, 0.0]]), np.array([[1.0, 8.0],
                                                                                                   [5.0, 2.0]])),
                                      [[0.0, 0.03125], [0.2, 0.0]])
        np.testing.assert_array_equal(rm.omega_slope([[0.0, 2.0]], 0.5), [[0.0, 0.5]])


@pytest.mark.parametrize("omega, w, words", [
    ([0.0, -1.0], 1.0, "omega must be finite and >= 0 (a branch clipped at zero), got [0.0, -1.0]"),
    ([np.nan], 1.0, "omega must be finite and >= 0 (a branch clipped at zero), got [nan]"),
    ([np.inf, 1.0], 1.0, "omega must be finite and >= 0 (a branch clipped at zero), got [inf, 1.0]"),
    (1.0, [2.0, 0.0], "the reference frequencies w must be finite and positive, got [2.0, 0.0]"),
    (1.0, -2.0, "the reference frequencies w must be finite and positive, got -2.0"),
    (1.0, [np.inf], "the reference frequencies w must be finite and positive, got [inf]"),
])
def test_omega_slope_refuses_what_no_clipped_branch_gives(omega, w, words):
    with pytest.raises(ValueError) as err:
        rm.omega_slope(omega, w)
    assert str(err.value) == words      # the whole text: nothing before or after it


def test_residuals_and_jacobian_below_one_rad_per_second():
    """Cut-offs 1e-4 of ``CUT`` (the long-wave range ends near ``k_c = 1e-4 / mm``) and a training point at ``|k| =
    2.5e-7 / mm`` (omega 0.45 and 0.78 rad/s: below 1, still the branch).  The residuals of the first start are those
    of its model's followed branches; the rows of the short wave are checked against the long-wave limit
    ``d(omega_b / w_b) / d theta = (omega_b / w_b) k^2 (d d_b / d theta) / (2 c_b)`` times the soft-l1 slope,
    ``c_b`` the Christoffel eigenvalues of C^M (8.6 and 26 GPa in every direction), ``d_b`` by central differences
    of ``model_d`` of the unpacked constants."""
    from scipy import optimize

    from grainmech.runtime.mechanics.plane_wave_fit import soft_l1, soft_l1_slope

    cut = CUT * 1e-4
    truth = start_model(cut)
    n1 = np.array([np.cos(1.5), np.sin(1.5)])
    line0 = np.array([[2e-5, 0.0], [6e-5, 0.0]])
    line1 = np.array([2.5e-7, 3e-5, 8e-5])[:, None] * n1
    k = np.concatenate([line0, line1])
    wm = np.concatenate([truth.omega(line0), truth.omega(line1)])
    w = 1.01 * wm
    d = 1.02 * truth.d(d_directions())
    seen = {}

    def capture(fun, x0, jac=None, **kw):
        seen.update(fun=fun, jac=jac, x0=x0)
        raise StopIteration

    mp = pytest.MonkeyPatch()
    mp.setattr(optimize, "least_squares", capture)
    try:
        with pytest.raises(StopIteration):
            rm.fit_relaxed_micromorphic(C_ISO, RHO, d, cut, k, w, diameter=DIAMETER)
    finally:
        mp.undo()
    theta = seen["x0"]
    r = seen["fun"](theta)
    assert np.all(wm[2] < 1.0) and np.all(wm[2] > 0.4)
    # the same 6x6 eigenproblems: omega^2 to eps times the largest (cut-off 1.5e3 rad/s)^2, 1e-9 of 0.2 (rad/s)^2
    np.testing.assert_allclose(r[:10], soft_l1((wm / w - 1.0).ravel()), rtol=0, atol=1e-7)
    jac = seen["jac"](theta)
    assert np.all(np.isfinite(jac))
    unpack = seen["fun"].__self__.unpack
    h = 1e-5

    def d_n1(t):
        return rm.model_d(*unpack(t), n1[None])[0]

    dd = np.stack([(d_n1(theta + h * e) - d_n1(theta - h * e)) / (2 * h) for e in np.eye(theta.size)], axis=1)
    ratio = wm[2] / w[2]
    want = (soft_l1_slope(ratio - 1.0) * ratio * (2.5e-7) ** 2 / (2 * np.array([8.6, 26.0])))[:, None] * dd
    # next terms of the long-wave series: (k / k_c)^2 = 4e-6 relative; the Jacobian's own central differences of
    # the constants (FD_STEP^2 = 4e-11 relative, not exactly C^M-preserving) against Hellmann-Feynman terms that
    # cancel to (k / k_c)^2: 1e-5 relative (1.2e-5 measured); 1e-3 of the largest entry bounds both
    assert np.max(np.abs(jac[4:6] - want)) <= 1e-3 * np.max(np.abs(want))


def test_the_fit_calls_least_squares_with_its_settings_and_records_floats(monkeypatch):
    """Each start is solved by trust region reflective with the variables scaled alike (``x_scale = 1``; None is scipy's
    default for it) and the stopping tolerances ``TOLERANCES``; integer constants and cut-offs are recorded as
    floats."""
    from scipy import optimize

    truth = start_model(CUT)
    k, w = training(truth, PERM)
    d = 1.02 * truth.d(d_directions())
    seen = []
    solve = optimize.least_squares

    def spy(fun, x0, **kw):
        seen.append(kw)
        return solve(fun, x0, **kw)

    monkeypatch.setattr(optimize, "least_squares", spy)
    C_int = np.array([[130, 44, 0], [44, 130, 0], [0, 0, 43]])           # 5 C_ISO, in integers
    m = rm.fit_relaxed_micromorphic(C_int, RHO, d, [4000000, 6000000], k, w, diameter=DIAMETER, max_nfev=1)
    monkeypatch.undo()
    assert len(seen) == len(rm.STARTS) == 2
    for kw in seen:
        assert kw.get("method", "trf") == "trf"
        assert kw.get("x_scale") is None or np.all(np.asarray(kw["x_scale"]) == 1.0)
        assert {t: kw.get(t, 1e-8) for t in ("ftol", "xtol", "gtol")} == rm.TOLERANCES
        assert kw["max_nfev"] == 1 and callable(kw["jac"])
    assert rm.TOLERANCES == {"ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
    assert m.C_M.dtype == float and np.array_equal(m.C_M, 5 * C_ISO)
    assert m.fit["cutoffs_determined_rad_s"] == [4e6, 6e6]
    assert all(isinstance(x, float) for x in m.fit["cutoffs_determined_rad_s"])
