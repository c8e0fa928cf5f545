"""``runtime/mechanics/inertia_gradient.py`` by hand: the parametrisation and the start, the 2x2 branches, the long-wave
``d`` of tensors with a few entries, the records, the refusals' words, the fit's residuals against the model's own
branches and a fit stopped at its first evaluation.

An isotropic ``C^M`` (``lambda = 7``, ``mu = 5`` GPa) has the Christoffel matrix ``diag(lambda + 2 mu, mu)`` along
``e1`` and ``diag(mu, lambda + 2 mu)`` along ``e2``: the slow branch is polarised across the direction, the fast one
along it, so ``d_b = a_b.(Lambda(n) - c_b L(n)).a_b`` picks single entries of ``A`` and ``L``.  The embedding ``W``
is written here from the order 111..222 (``W^T E = I``, the ``12`` column split evenly over ``112`` and ``121``).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from grainmech.runtime.mechanics import inertia_gradient as ig

EPS = np.finfo(float).eps
LAM, MU, RHO = 7.0, 5.0, 2650.0
C_ISO = np.array([[LAM + 2 * MU, LAM, 0.0], [LAM, LAM + 2 * MU, 0.0], [0.0, 0.0, MU]])
TRIPLES = tuple((i, j, k) for i in range(2) for j in range(2) for k in range(2))


def embedding():
    W = np.zeros((8, 6))
    for r, (i, j, k) in enumerate(TRIPLES):
        W[r, 3 * i + j + k] = 0.5 if j != k else 1.0
    return W


def test_the_start_is_the_documented_tensors():
    """``L = d^2/12 I`` (``s_L = d^2``), ``A = 0.1 s_A W W^T``, ``J = 0.01 s_J W W^T``: the factors ``sqrt(f) I``."""
    scales = {"A": 3.0, "L": 0.64, "J": 0.4096}
    theta = ig.start(scales)
    assert theta.size == 21 + 10 + 21
    R = np.zeros((6, 6))
    R[np.tril_indices(6)] = theta[:21]
    assert np.allclose(R, np.sqrt(0.1) * np.eye(6), rtol=0, atol=EPS)
    R = np.zeros((4, 4))
    R[np.tril_indices(4)] = theta[21:31]
    assert np.allclose(R, np.sqrt(1 / 12) * np.eye(4), rtol=0, atol=EPS)
    R = np.zeros((6, 6))
    R[np.tril_indices(6)] = theta[31:]
    assert np.allclose(R, 0.1 * np.eye(6), rtol=0, atol=EPS)
    T = ig.unpack(theta, scales)
    W = embedding()
    # squares of square roots: a few eps of the entries
    assert np.allclose(T["A"], 0.3 * W @ W.T, rtol=4 * EPS, atol=EPS)
    assert np.allclose(T["L"], 0.64 / 12 * np.eye(4), rtol=4 * EPS, atol=EPS)
    assert np.allclose(T["J"], 0.004096 * W @ W.T, rtol=4 * EPS, atol=EPS)


def test_unpack_places_each_parameter_in_its_tensor():
    """One entry per factor: ``R_A[1, 0] = x`` (theta 1) gives ``A6 = s_A x^2 e1 e1^T``, spread over 112 and 121 as
    ``s_A x^2 / 4``; ``R_L[3, 2] = y`` (theta 21 + 8) gives ``L[3, 3] = s_L y^2``; ``R_J[0, 0] = w`` (theta 31)
    gives ``J[0, 0] = s_J w^2``."""
    theta = np.zeros(52)
    theta[1], theta[29], theta[31] = 2.0, 3.0, 5.0
    T = ig.unpack(theta, {"A": 0.5, "L": 2.0, "J": 0.1})
    A = np.zeros((8, 8))
    A[1:3, 1:3] = 0.5 * 4.0 / 4
    L = np.zeros((4, 4))
    L[3, 3] = 18.0
    J = np.zeros((8, 8))
    J[0, 0] = 2.5
    assert np.array_equal(T["A"], A)
    assert np.array_equal(T["L"], L)
    assert np.allclose(T["J"], J, rtol=2 * EPS, atol=0)
    assert set(T) == {"A", "L", "J"}


def test_two_by_two_branches_by_hand():
    """``det(K - lambda M) = 0``: ``K = [[1, 1], [1, 1]]``, ``M = I``: 0 and 2; ``K = 0``: 0 and 0; ``K = diag(2, 3)``,
    ``M = diag(4, 1)``: 1/2 and 3; ``K = diag(2, 3)``, ``M = [[2, 1], [1, 2]]``: ``3 lambda^2 - 10 lambda + 6 = 0``."""
    K = np.array([[[1.0, 1.0], [1.0, 1.0]], np.zeros((2, 2)), np.diag([2.0, 3.0]), np.diag([2.0, 3.0])])
    M = np.array([np.eye(2), np.eye(2), np.diag([4.0, 1.0]), [[2.0, 1.0], [1.0, 2.0]]])
    got = ig.branch_omega2(K, M)
    r = np.sqrt(100.0 - 72.0)
    want = np.array([[0.0, 2.0], [0.0, 0.0], [0.5, 3.0], [(10 - r) / 6, (10 + r) / 6]])
    assert np.allclose(got, want, rtol=8 * EPS, atol=8 * EPS)
    # K = 0 makes the smaller root 0 / 0, which is answered 0 without a warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.array_equal(ig.branch_omega2(np.zeros((1, 2, 2)), np.eye(2)[None]), [[0.0, 0.0]])
    # any leading batch shape [..., 2, 2] -> [..., 2]
    batch = ig.branch_omega2(np.broadcast_to(K, (3, 4, 2, 2)), np.broadcast_to(M, (3, 4, 2, 2)))
    assert batch.shape == (3, 4, 2)
    assert np.allclose(batch, np.broadcast_to(want, (3, 4, 2)), rtol=8 * EPS, atol=8 * EPS)


def test_long_wave_d_picks_single_entries_along_the_axes():
    """Along ``e1``: ``c = (mu, lambda + 2 mu)``, ``a = (e2, e1)``, ``Lambda = [[A_111,111, .], [., A_211,211]]``,
    ``L(e1) = [[L_11,11, .], [., L_21,21]]``: ``d = (A[4, 4] - mu L[3, 3], A[0, 0] - (lambda + 2 mu) L[0, 0])``.
    Along ``e2``: ``d = (A[3, 3] - mu L[2, 2], A[7, 7] - (lambda + 2 mu) L[1, 1])``."""
    A = np.diag([0.3, 0.0, 0.0, 0.7, 0.2, 0.0, 0.0, 0.9])
    L = np.diag([0.01, 0.02, 0.03, 0.05])
    d = ig.model_d(C_ISO, A, L, np.array([[1.0, 0.0], [0.0, 1.0]]))
    want = np.array([[0.2 - MU * 0.05, 0.3 - 17.0 * 0.01], [0.7 - MU * 0.03, 0.9 - 17.0 * 0.02]])
    # a few operations on numbers of order one
    assert np.allclose(d, want, rtol=0, atol=64 * EPS)
    m = ig.InertiaGradient(C_ISO, A, L, np.zeros((8, 8)), RHO)
    assert np.allclose(m.d([[1, 0]]), want[:1], rtol=0, atol=64 * EPS)


def test_branches_of_a_strain_gradient_model_along_an_axis():
    """``L = J = 0``: ``rho omega^2 = c k^2 + d k^4`` exactly (no higher order), in units where 1 GPa/mm^2 and
    1 kN/mm^4 are 1e15 N/m^4."""
    A = np.diag([0.3, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    m = ig.InertiaGradient(C_ISO, A, np.zeros((4, 4)), np.zeros((8, 8)), RHO)
    kk = np.array([0.0, 0.5, 1.0, 2.0])
    w = m.omega(kk[:, None] * np.array([1, 0]))
    assert np.array_equal(w[0], [0.0, 0.0])                 # k = 0: both branches at rest
    w, kk = w[1:], kk[1:]
    want = np.sqrt(1e15 * np.stack([MU * kk**2 + 0.2 * kk**4, 17.0 * kk**2 + 0.3 * kk**4], axis=1) / RHO)
    assert np.max(np.abs(w / want - 1.0)) <= 100 * EPS


def test_stability_and_the_record():
    A = np.diag([0.3, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    L, J = 0.01 * np.eye(4), np.zeros((8, 8))
    m = ig.InertiaGradient(C_ISO, A, L, J, RHO, fit={"x": 1})
    assert m.stable
    for bad in (dict(C_M=np.diag([1.0, 1.0, -1.0])), dict(L=-L), dict(J=-np.eye(8)), dict(A=-A)):
        args = dict(C_M=C_ISO, A=A, L=L, J=J)
        args.update(bad)
        assert not ig.tensors_stable(args["C_M"], args["A"], args["L"], args["J"])
    d = m.to_dict()
    assert d == {"model": "inertia_gradient",
                 "units": {"C_M": "GPa", "A": "kN", "L": "mm^2", "J": "mm^4", "rho_bar": "kg/m^3"},
                 "C_M": C_ISO.tolist(), "A": A.tolist(), "L": L.tolist(), "J": J.tolist(), "rho_bar": RHO,
                 "stable": True, "determined": ["C_M", "rho_bar", "d(n)"], "fitted": ["A", "L", "J"], "fit": {"x": 1}}
    json.dumps(d, allow_nan=False)


def test_d_directions_are_five_degree_steps_over_half_a_turn():
    n = ig.d_directions()
    th = np.deg2rad(5.0 * np.arange(36))
    assert n.shape == (36, 2)
    assert np.allclose(n, np.stack([np.cos(th), np.sin(th)], axis=1), rtol=0, atol=4 * EPS)


@pytest.mark.parametrize("k, w, words", [
    (np.zeros((2, 3)), np.ones((2, 2)), "training wavevectors [m, 2] and omega [m, 2] expected, got [2, 3], [2, 2]"),
    (np.zeros(2), np.ones((1, 2)), "training wavevectors [m, 2] and omega [m, 2] expected, got [2], [1, 2]"),
    (np.ones((2, 2)), np.ones((3, 2)), "training wavevectors [m, 2] and omega [m, 2] expected, got [2, 2], [3, 2]"),
    (np.zeros((0, 2)), np.zeros((0, 2)), "the model-x fit needs at least one training wave vector"),
    (np.ones((1, 2)), np.array([[1.0, np.nan]]), "training frequencies must be finite and positive"),
    (np.ones((1, 2)), np.array([[1.0, np.inf]]), "training frequencies must be finite and positive"),
    (np.ones((1, 2)), np.array([[1.0, 0.0]]), "training frequencies must be finite and positive (wave vectors with"),
    (np.array([[1.0, 0.0], [0.0, 0.0]]), np.ones((2, 2)), "training wave vectors must be finite with |k| > 0"),
    (np.array([[np.nan, 1.0]]), np.ones((1, 2)), "training wave vectors must be finite with |k| > 0"),
    (np.array([[np.inf, 0.0]]), np.ones((1, 2)), "training wave vectors must be finite with |k| > 0"),
])
def test_training_points_refusals_have_exact_words(k, w, words):
    with pytest.raises(ValueError) as e:
        ig.training_points(k, w, "model-x")
    assert str(e.value).startswith(words)
    if "frequencies" in words:
        assert str(e.value) == "training frequencies must be finite and positive (wave vectors with |k| > 0)"
    if "wave vectors must" in words:
        assert str(e.value) == words


def test_training_points_are_floats_of_the_input():
    k, w = ig.training_points([[1, 2]], [[3, 4]], "x")
    assert k.dtype == float and w.dtype == float
    assert np.array_equal(k, [[1.0, 2.0]]) and np.array_equal(w, [[3.0, 4.0]])
    # any positive frequency, below 1 rad/s too
    k, w = ig.training_points([[1e-9, 0.0]], [[0.5, 0.25]], "x")
    assert np.array_equal(w, [[0.5, 0.25]])


def truth_and_data():
    A = np.diag([0.3, 0.1, 0.1, 0.7, 0.2, 0.1, 0.1, 0.9])
    truth = ig.InertiaGradient(C_ISO, A, np.diag([0.01, 0.02, 0.03, 0.05]), 1e-3 * np.eye(8), RHO)
    k = np.array([[0.5, 0.0], [0.3, 0.4], [0.0, 1.2]])
    return truth, k, 1.01 * truth.omega(k), 1.02 * truth.d(ig.d_directions())


def residuals_by_hand(theta, scales, k, w, d_exact):
    """soft-l1 of the relative errors of the model's branches (``InertiaGradient.omega``, the generated matrices),
    ``D_WEIGHT`` times the relative ``d`` residuals, ``RIDGE theta``."""
    T = ig.unpack(theta, scales)
    m = ig.InertiaGradient(C_ISO, T["A"], T["L"], T["J"], RHO)
    e = (m.omega(k) / w - 1.0).ravel()
    s = np.sqrt(1 + (e / 0.01) ** 2)
    d_scale = np.max(np.abs(d_exact))
    r_d = 10.0 * (m.d(ig.d_directions()) - d_exact).ravel() / d_scale
    return np.concatenate([e * np.sqrt(2 / (s + 1)), r_d, 1e-3 * theta])


def test_fit_residuals_are_the_models_branches_and_d():
    truth, k, w, d_exact = truth_and_data()
    # and a wave vector so short (|k| = 1e-9 / mm) that omega^2 is below 1 (rad/s)^2: clipped at 0 only
    tiny = np.array([[1e-9, 0.0]])
    k, w = np.concatenate([k, tiny]), np.concatenate([w, 1.01 * truth.omega(tiny)])
    scales = {"A": float(np.max(np.abs(d_exact))), "L": 0.64, "J": 0.4096}
    problem = ig.FitProblem(C_ISO, RHO, d_exact, scales["A"], k, w, scales)
    rng = np.random.default_rng(11)
    theta = ig.start(scales) + 0.3 * rng.normal(size=52)
    got = problem.residuals(theta)
    want = residuals_by_hand(theta, scales, k, w, d_exact)
    assert got.shape == (8 + 72 + 52,)
    # two routes to the same 2x2 branches (plane-wave maps against the generated matrices): relative errors of
    # order one built from frequencies of 1e6 rad/s, a few hundred eps of the residuals' size
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    # the cached branches are those of the point asked for: another point, then the first again
    other = theta + 0.1
    assert np.max(np.abs(problem.residuals(other) - residuals_by_hand(other, scales, k, w, d_exact))) <= \
        1e-12 * np.max(np.abs(want))
    assert np.array_equal(problem.residuals(theta), got)


def test_a_fit_stopped_at_its_first_evaluation_returns_the_start_with_its_records():
    truth, k, w, d_exact = truth_and_data()
    diameter = 0.8
    model = ig.fit_inertia_gradient(C_ISO, RHO, d_exact, k, w, diameter=diameter, max_nfev=1)
    d_scale = float(np.max(np.abs(d_exact)))
    scales = {"A": d_scale, "L": diameter**2, "J": diameter**4}
    W = embedding()
    assert np.allclose(model.A, 0.1 * d_scale * W @ W.T, rtol=4 * EPS, atol=0)
    assert np.allclose(model.L, diameter**2 / 12 * np.eye(4), rtol=4 * EPS, atol=0)
    assert np.allclose(model.J, 0.01 * diameter**4 * W @ W.T, rtol=4 * EPS, atol=0)
    assert model.rho_bar == RHO and np.array_equal(model.C_M, C_ISO)
    theta = ig.start(scales)
    r = residuals_by_hand(theta, scales, k, w, d_exact)
    start = ig.InertiaGradient(C_ISO, model.A, model.L, model.J, RHO)
    fit = model.fit
    assert set(fit) == {"training_points", "d_directions", "d_weight", "ridge", "parameters",
                        "max_relative_omega_error_training", "max_relative_d_residual", "c_scale_GPa", "evaluations",
                        "jacobian_evaluations", "status", "stopped", "cost", "optimality", "tolerances", "max_nfev"}
    assert (fit["training_points"], fit["d_directions"], fit["d_weight"], fit["ridge"], fit["parameters"]) == \
        (3, 36, 10.0, 1e-3, 52)
    assert (fit["evaluations"], fit["jacobian_evaluations"], fit["status"], fit["max_nfev"]) == (1, 1, 0, 1)
    assert fit["stopped"] == "the evaluation bound max_nfev (not converged)"
    assert fit["tolerances"] == {"ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
    # the Christoffel matrix of an isotropic C^M has the largest eigenvalue lambda + 2 mu in every direction
    assert fit["c_scale_GPa"] == pytest.approx(17.0, rel=8 * EPS)
    assert fit["max_relative_omega_error_training"] == pytest.approx(np.max(np.abs(start.omega(k) / w - 1)), rel=1e-12)
    assert fit["max_relative_d_residual"] == pytest.approx(
        np.max(np.abs(start.d(ig.d_directions()) - d_exact)) / d_scale, rel=1e-12)
    assert fit["cost"] == pytest.approx(0.5 * r @ r, rel=1e-12)
    # optimality: the largest gradient component of the cost, by central differences of the cost written here
    # (step 1e-5 on parameters of order one: truncation 1e-10 relative, round-off eps cost / h)
    h = 1e-5
    g = [(0.5 * np.sum(residuals_by_hand(theta + h * e, scales, k, w, d_exact) ** 2)
          - 0.5 * np.sum(residuals_by_hand(theta - h * e, scales, k, w, d_exact) ** 2)) / (2 * h) for e in np.eye(52)]
    assert fit["optimality"] == pytest.approx(np.max(np.abs(g)), rel=1e-6)
    json.dumps(model.to_dict(), allow_nan=False)


def test_a_few_steps_of_the_fit_lower_the_cost():
    truth, k, w, d_exact = truth_and_data()
    one = ig.fit_inertia_gradient(C_ISO, RHO, d_exact, k, w, diameter=0.8, max_nfev=1)
    few = ig.fit_inertia_gradient(C_ISO, RHO, d_exact, k, w, diameter=0.8, max_nfev=5)
    assert few.fit["evaluations"] <= 5 and few.fit["cost"] < 0.5 * one.fit["cost"]
    assert few.stable


def test_fit_refuses_bad_data_before_any_work():
    truth, k, w, d_exact = truth_and_data()
    with pytest.raises(ValueError) as e:
        ig.fit_inertia_gradient(C_ISO, RHO, 0 * d_exact, k, w, diameter=0.8)
    assert str(e.value) == "the exact long-wave d vanishes in every direction: nothing to identify L from"
    with pytest.raises(ValueError, match="the inertia-gradient fit needs at least one training wave vector"):
        ig.fit_inertia_gradient(C_ISO, RHO, d_exact, np.zeros((0, 2)), np.zeros((0, 2)), diameter=0.8)
    with pytest.raises(ValueError, match="vanishes"):
        ig.fit_inertia_gradient(C_ISO, RHO, np.full_like(d_exact, np.nan), k, w, diameter=0.8)


def check_jacobian(problem, theta):
    """The analytic Jacobian against central differences of the residuals (the bound of
    test_inertia_gradient.py's Jacobian test: ``|D(h) - D(h/2)|`` plus the round-off ``8 eps max|r| / (h/2)``)."""
    jac = problem.jacobian(theta)
    assert np.all(np.isfinite(jac))

    def central(h):
        return np.stack([(problem.residuals(theta + h * e) - problem.residuals(theta - h * e)) / (2 * h)
                         for e in np.eye(theta.size)], axis=1)

    h = 1e-4
    D1, D2 = central(h), central(h / 2)
    bound = np.abs(D1 - D2) + 8 * EPS * max(np.max(np.abs(problem.residuals(theta))), 1.0) / (h / 2)
    assert jac.shape == D2.shape
    assert np.all(np.abs(jac - D2) <= bound)
    return jac


def test_jacobian_at_a_very_short_wave_and_at_a_branch_clipped_at_zero():
    """``|k| = 1e-9 / mm`` (``omega < 1`` rad/s: the derivative ``1 / (2 omega w)`` still applies) and a
    ``C^M`` of negative shear, whose slow branch along ``e1`` has ``omega^2 < 0``, clipped to 0: its residual does
    not move, so its rows are zero, with no warning from the guarded ``1 / 0``."""
    truth, k, w, d_exact = truth_and_data()
    tiny = np.array([[1e-9, 0.0]])
    k, w = np.concatenate([k, tiny]), np.concatenate([w, 1.01 * truth.omega(tiny)])
    scales = {"A": float(np.max(np.abs(d_exact))), "L": 0.64, "J": 0.4096}
    theta = ig.start(scales) + 0.2 * np.random.default_rng(12).normal(size=52)
    jac = check_jacobian(ig.FitProblem(C_ISO, RHO, d_exact, scales["A"], k, w, scales), theta)
    # The rows of the tiny wave vector are 1e-19, below what central differences of the residuals resolve, so they
    # are checked against the long-wave limit: omega_b^2 = (c_b k^2 + d_b k^4) / rho (1 + O(k^2)), so
    # d(omega_b / w_b) / d theta = (omega_b / w_b) k^2 (d d_b / d theta) / (2 c_b), times the soft-l1 slope; d_b by
    # central differences of model_d (an order-one function of theta: step 1e-5, truncation 1e-10 relative).
    h = 1e-5

    def d_along_e1(t):
        T = ig.unpack(t, scales)
        return ig.model_d(C_ISO, T["A"], T["L"], np.array([[1.0, 0.0]]))[0]

    dd = np.stack([(d_along_e1(theta + h * e) - d_along_e1(theta - h * e)) / (2 * h) for e in np.eye(52)], axis=1)
    T = ig.unpack(theta, scales)
    ratio = ig.InertiaGradient(C_ISO, T["A"], T["L"], T["J"], RHO).omega(tiny)[0] / w[-1]
    e = ratio - 1.0
    s = np.sqrt(1 + (e / 0.01) ** 2)
    slope = np.sqrt(2 / (s + 1)) * (s + 1) / (2 * s)
    want = (slope * ratio * 1e-18 / (2 * np.array([MU, LAM + 2 * MU])))[:, None] * dd
    assert np.max(np.abs(jac[6:8] - want)) <= 1e-6 * np.max(np.abs(want))
    C_neg = np.diag([10.0, 10.0, -1.0])
    k1 = np.array([[0.1, 0.0], [0.3, 0.4]])
    problem = ig.FitProblem(C_neg, RHO, d_exact, scales["A"], k1, np.full((2, 2), 1e6), scales)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        jac = check_jacobian(problem, ig.start(scales))
    assert np.array_equal(jac[0], np.zeros(52))          # the slow branch along e1: omega clipped at 0
    assert np.max(np.abs(jac[1])) > 0


def test_the_fit_calls_least_squares_with_the_analytic_jacobian_and_its_settings(monkeypatch):
    """The documented settings of the solver: trust region reflective, variables scaled alike (``x_scale = 1``:
    None is scipy's default for it), the stopping tolerances ``TOLERANCES``, the deterministic start, and the
    analytic Jacobian (against central differences of the residuals it is given)."""
    from scipy import optimize

    truth, k, w, d_exact = truth_and_data()
    seen = {}

    def capture(fun, x0, **kw):
        seen.update(fun=fun, x0=x0, **kw)
        raise StopIteration

    monkeypatch.setattr(optimize, "least_squares", capture)
    with pytest.raises(StopIteration):
        ig.fit_inertia_gradient(C_ISO, RHO, d_exact, k, w, diameter=0.8)
    monkeypatch.undo()
    assert seen.get("method", "trf") == "trf"
    assert seen.get("x_scale") is None or np.all(np.asarray(seen["x_scale"]) == 1.0)
    assert {t: seen.get(t, 1e-8) for t in ("ftol", "xtol", "gtol")} == {"ftol": 1e-10, "xtol": 1e-10, "gtol": 1e-10}
    assert seen["max_nfev"] == 20000
    scales = {"A": float(np.max(np.abs(d_exact))), "L": 0.64, "J": 0.4096}
    assert np.array_equal(seen["x0"], ig.start(scales))
    assert callable(seen.get("jac"))

    class Captured:
        residuals, jacobian = seen["fun"], seen["jac"]

    check_jacobian(Captured(), seen["x0"] + 0.1)


def test_a_fit_of_an_integer_c_m_records_floats():
    truth, k, w, d_exact = truth_and_data()
    C_int = np.array([[17, 7, 0], [7, 17, 0], [0, 0, 5]])
    model = ig.fit_inertia_gradient(C_int, 2650, d_exact, k, w, diameter=0.8, max_nfev=1)
    assert model.C_M.dtype == float and np.array_equal(model.C_M, C_ISO)
    assert isinstance(model.rho_bar, float)
    assert all(isinstance(x, float) for row in model.to_dict()["C_M"] for x in row)
