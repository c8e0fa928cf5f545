"""The inertia-gradient continuum and the branches followed by their modes, against hand-built references."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.mechanics import branches
from grainmech.runtime.mechanics import inertia_gradient as ig

EPS = np.finfo(float).eps
# the velocity-gradient order (11, 22, 12, 21) and the second-gradient order 111..222, written out here
PAIRS = ((0, 0), (1, 1), (0, 1), (1, 0))
TRIPLES = tuple((i, j, k) for i in range(2) for j in range(2) for k in range(2))


def _psd(rng, n, scale):
    R = rng.normal(size=(n, n))
    return scale * (R @ R.T) / n


def _mass_by_hand(L, J, k):
    """``delta_il + L_(ij)(lm) k_j k_m + J_(ijk)(lmn) k_j k_k k_m k_n``: the plane-wave kinetic form by index sums."""
    M = np.eye(2)
    for p, (i, j) in enumerate(PAIRS):
        for q, (l, m) in enumerate(PAIRS):
            M[i, l] += L[p, q] * k[j] * k[m]
    for p, (i, j, kk) in enumerate(TRIPLES):
        for q, (l, m, n) in enumerate(TRIPLES):
            M[i, l] += J[p, q] * k[j] * k[kk] * k[m] * k[n]
    return M


def test_generated_kinetic_matrix_is_the_plane_wave_substitution_by_index_sums():
    rng = np.random.default_rng(5)
    L, J = _psd(rng, 4, 0.1), _psd(rng, 8, 0.01)
    k = rng.normal(size=(6, 2))
    got = gen.gradient_inertia(L, J, k)
    want = np.stack([_mass_by_hand(L, J, kk) for kk in k])
    # entries are sums of at most 80 products of numbers of order 1: 80 eps of the largest entry bounds them
    assert np.max(np.abs(got - want)) <= 80 * EPS * np.max(np.abs(want))


def test_kinetic_energy_of_a_sampled_plane_wave_is_the_quadratic_form():
    """The kinetic energy density of ``v = Re(a exp(i k.x))`` averaged over a period, by finite differences of
    the sampled field, is ``1/4 a.M(k).a`` (per unit mass)."""
    rng = np.random.default_rng(6)
    L = _psd(rng, 4, 0.05)
    J = np.zeros((8, 8))
    k = np.array([0.7, -0.4])
    a = np.array([0.3, 1.1])
    # one period along k, sampled; the gradient of v by central differences of the exact field
    s = np.linspace(0.0, 2 * np.pi / np.hypot(*k), 2001)[:-1]
    x = s[:, None] * k / np.hypot(*k)
    h = 1e-5
    v = lambda y: np.real(a[None, :] * np.exp(1j * (y @ k))[:, None])
    grad = np.stack([(v(x + h * e) - v(x - h * e)) / (2 * h) for e in np.eye(2)], axis=-1)  # [n, i, j]
    Lf = np.zeros((2, 2, 2, 2))
    for p, (i, j) in enumerate(PAIRS):
        for q, (l, m) in enumerate(PAIRS):
            Lf[i, j, l, m] = L[p, q]
    energy = 0.5 * np.mean(np.sum(v(x) ** 2, axis=1) + np.einsum("nij,ijlm,nlm->n", grad, Lf, grad))
    form = 0.25 * a @ gen.gradient_inertia(L, J, k) @ a
    # central differences err by h^2 |k|^3 / 6 relative; the periodic mean of the sampled cosines is exact
    assert energy == pytest.approx(form, rel=1e-8)


def test_generalised_eigenvalues_of_two_by_two_against_numpy():
    rng = np.random.default_rng(7)
    K = np.stack([_psd(rng, 2, 3.0) for _ in range(50)])
    M = np.stack([np.eye(2) + _psd(rng, 2, 0.5) for _ in range(50)])
    want = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real, axis=-1)
    got = ig.branch_omega2(K, M)
    # condition number of M <= a few: the roots to a few hundred eps of the largest
    assert np.max(np.abs(got - want) / want[:, 1:]) <= 500 * EPS


def test_one_dimensional_inertia_gradient_by_hand():
    """Isotropic ``L = l^2 I`` (over the velocity gradient), ``A = J = 0``: ``omega^2 = c k^2 / (rho (1 + l^2 k^2))``
    for each branch, with ``c = lambda + 2 mu`` and ``mu``, and ``d = -c l^2``."""
    lam, mu, rho, l2 = 7.0, 5.0, 2650.0, 0.04
    C = np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    m = ig.InertiaGradient(C, np.zeros((8, 8)), l2 * np.eye(4), np.zeros((8, 8)), rho)
    kk = np.array([0.5, 1.0, 3.0])
    for ang in (0.0, 0.6):
        n = np.array([np.cos(ang), np.sin(ang)])
        w = m.omega(kk[:, None] * n)
        want = np.sqrt(1e15 * np.array([mu, lam + 2 * mu])[None, :] * kk[:, None] ** 2 / (rho * (1 + l2 * kk[:, None] ** 2)))
        assert np.max(np.abs(w - want) / want) <= 100 * EPS
        assert np.allclose(m.d(n[None, :])[0], [-mu * l2, -(lam + 2 * mu) * l2], rtol=100 * EPS, atol=0)
    assert m.stable


def test_stability_refuses_an_indefinite_tensor():
    C = np.diag([10.0, 10.0, 4.0])
    A = np.zeros((8, 8))
    A[0, 0] = -1e-3
    assert not ig.tensors_stable(C, A, np.eye(4), np.zeros((8, 8)))
    assert ig.tensors_stable(C, np.zeros((8, 8)), np.eye(4), np.zeros((8, 8)))


def _known_model_data():
    rng = np.random.default_rng(8)
    C = np.array([[26.0, 8.8, 0.0], [8.8, 26.0, 0.0], [0.0, 0.0, 8.6]])
    truth = ig.InertiaGradient(C, _psd(rng, 8, 0.3), _psd(rng, 4, 0.1), _psd(rng, 8, 0.004), 2650.0)
    train = np.deg2rad(np.arange(7.5, 180.0, 15.0))
    kk = np.linspace(0.1, 2.5, 12)
    k = np.concatenate([kk[:, None] * np.array([np.cos(t), np.sin(t)]) for t in train])
    return truth, k


def test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw():
    """Data made by a known stable model (A, L, J positive semi-definite): the fit ends on a convergence test, the
    fitted model's branches on held-out directions equal the known model's, and every fitted tensor is positive
    semi-definite."""
    truth, k = _known_model_data()
    model = ig.fit_inertia_gradient(truth.C_M, truth.rho_bar, truth.d(ig.d_directions()), k, truth.omega(k),
                                    diameter=1.0)
    assert model.stable
    assert 1 <= model.fit["status"] <= 4 and model.fit["evaluations"] < model.fit["max_nfev"]
    held = np.deg2rad(np.arange(0.0, 180.0, 15.0))
    kt = np.concatenate([np.linspace(0.05, 2.5, 9)[:, None] * np.array([np.cos(t), np.sin(t)]) for t in held])
    err = np.max(np.abs(model.omega(kt) / truth.omega(kt) - 1.0))
    # The fit converges (status 2), so what is left is the bias of the ridge: at the optimum the ridge's cost
    # RIDGE^2 |theta|^2 / 2 (theta of order one, 52 parameters: about 1e-6 / 2 per unit |theta|^2) is traded
    # against the frequency residuals, and the cost at the optimum, 5.0e-7, bounds the largest training
    # residual by sqrt(2 cost) = 1e-3; the held-out error measured 4.88e-5 with OpenBLAS's Haswell, SkylakeX and
    # Sandybridge kernels alike (to 3e-16 absolute: a converged end point does not follow the round-off). 1e-4, twice the
    # bias, is the bound; the unconverged fit this replaces needed 1e-3.
    assert err <= 1e-4
    # the d residual of the optimum measured 1.35e-7 on all three kernels; 1e-6 leaves the same factor
    assert model.fit["max_relative_d_residual"] <= 1e-6
    json.dumps(model.to_dict(), allow_nan=False)


def test_the_analytic_jacobian_is_the_finite_difference_one():
    """The Hellmann-Feynman Jacobian of the fit's residuals against central differences at a generic point.

    Central differences with step h err by ``c h^2 + O(h^4)`` (truncation) plus ``eps |r| / h`` (round-off), so
    ``D(h) - D(h/2) = (3/4) c h^2``: the error of ``D(h/2)`` is a third of that difference; the bound allows the
    whole difference (three times the truncation estimate, for the ``h^4`` terms) plus 8 eps max|r| / h."""
    truth, k = _known_model_data()
    d = truth.d(ig.d_directions())
    d_scale = float(np.max(np.abs(d)))
    scales = {"A": d_scale, "L": 1.0, "J": 1.0}
    problem = ig.FitProblem(truth.C_M, truth.rho_bar, d, d_scale, k, truth.omega(k), scales)
    rng = np.random.default_rng(9)
    theta = ig.start(scales) + 0.2 * rng.normal(size=ig.start(scales).size)
    jac = problem.jacobian(theta)

    def central(h):
        return np.stack([(problem.residuals(theta + h * e) - problem.residuals(theta - h * e)) / (2 * h)
                         for e in np.eye(theta.size)], axis=1)

    h = 1e-4
    D1, D2 = central(h), central(h / 2)
    r_max = np.max(np.abs(problem.residuals(theta)))
    bound = np.abs(D1 - D2) + 8 * EPS * max(r_max, 1.0) / (h / 2)
    assert jac.shape == D2.shape
    assert np.all(np.abs(jac - D2) <= bound)
    # and the check has teeth: the columns are not all negligible next to the bound
    assert np.max(np.abs(jac)) >= 1e3 * np.max(bound)


def test_soft_l1_residuals_square_to_the_soft_l1_cost():
    from grainmech.runtime.mechanics import plane_wave_fit as pwf

    r = np.array([-0.3, -0.02, -1e-9, 0.0, 1e-9, 0.004, 0.5])
    f = pwf.F_SCALE
    cost = 2 * f * f * (np.sqrt(1 + (r / f) ** 2) - 1)      # the textbook form (cancels at small r: compared
    got = pwf.soft_l1(r)                                    # only where it keeps its digits, |r| >= 1e-3)
    big = np.abs(r) >= 1e-3
    assert np.allclose(got[big] ** 2, cost[big], rtol=1e-12, atol=0)
    assert np.array_equal(np.sign(got), np.sign(r))
    # small r: soft_l1(r) = r (1 - r^2 / (8 f^2) + ...), the series of r sqrt(2 / (s + 1))
    small = ~big
    assert np.allclose(got[small], r[small] * (1 - r[small] ** 2 / (8 * f * f)), rtol=1e-15, atol=0)
    # slope against central differences (step 1e-7 f: truncation (1e-7)^2 relative, round-off 1e-9)
    h = 1e-7 * f
    fd = (pwf.soft_l1(r + h) - pwf.soft_l1(r - h)) / (2 * h)
    assert np.allclose(pwf.soft_l1_slope(r), fd, rtol=1e-7, atol=0)


def test_fit_refuses_bad_training_data():
    C = np.diag([10.0, 10.0, 4.0])
    d = -np.ones((ig.N_D_DIRECTIONS, 2))
    with pytest.raises(ValueError, match="positive"):
        ig.fit_inertia_gradient(C, 2650.0, d, np.array([[0.0, 0.0]]), np.array([[0.0, 0.0]]), diameter=1.0)
    with pytest.raises(ValueError, match="at least one"):
        ig.fit_inertia_gradient(C, 2650.0, d, np.zeros((0, 2)), np.zeros((0, 2)), diameter=1.0)
    with pytest.raises(ValueError, match="vanishes"):
        ig.fit_inertia_gradient(C, 2650.0, 0 * d, np.array([[1.0, 0.0]]), np.array([[1e6, 2e6]]), diameter=1.0)


def test_following_recovers_two_branches_through_their_crossing():
    """Two fixed polarisations, one branch rising through a flat one: sorted order swaps them at the crossing,
    following by mode overlap does not."""
    k = np.linspace(0.0, 2.0, 21)
    rising, flat = k, np.full_like(k, 1.05)
    omega = np.sort(np.stack([rising, flat], axis=1), axis=1)
    modes = np.empty((k.size, 2, 2))
    for i in range(k.size):
        first_is_rising = rising[i] <= flat[i]
        e_r, e_f = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        modes[i] = np.stack([e_r, e_f] if first_is_rising else [e_f, e_r], axis=1)
    t = branches.follow(modes, np.ones(2), start=1)
    got = t.take(omega)
    assert np.array_equal(got[:, 0], rising)
    assert np.array_equal(got[:, 1], flat)
    assert np.all(t.min_overlap == 1.0)


def test_plane_wave_weight_of_rigid_and_out_of_phase_modes():
    mass = np.array([2.0, 2.0, 3.0, 3.0])
    kind = np.array([0, 1, 0, 1])
    rigid = np.array([1.0, 0.0, 1.0, 0.0]) / np.sqrt(5.0)        # U^H M U = 1
    opposite = np.array([3.0, 0.0, -2.0, 0.0]) / np.sqrt(30.0)   # zero mass-weighted mean translation
    w = branches.plane_wave_weight(np.stack([rigid, opposite], axis=1), mass, kind)
    assert w[0] == pytest.approx(1.0, rel=4 * EPS)
    assert abs(w[1]) <= 4 * EPS


def test_study_never_judges_the_fitted_model_on_its_training_directions():
    from grainmech.runtime.assembly.builders import hexagonal
    from grainmech.runtime.mechanics import wave_models as wm

    assert not set(wm.TRAINING_DEG) & set(wm.DIRECTIONS_DEG)
    r = wm.study(hexagonal(1, 2), k_n=17.5, k_s=0.0, directions_deg=(0.0, wm.TRAINING_DEG[3]), n_k=12,
                 models=("cauchy", "inertia_gradient"))
    judged, training = r["directions"]
    assert judged["models"]["inertia_gradient"]["validity"] is not None
    assert training["models"]["inertia_gradient"]["validity"] is None
    assert training["models"]["inertia_gradient"]["null"] == wm.TRAINING_REASON
    assert judged["models"]["inertia_gradient"]["stable"] is True
    assert set(judged["models"]["inertia_gradient"]["fitted"]) == {"A", "L", "J"}
    json.dumps(r, allow_nan=False)


def test_the_pages_validity_table_is_the_record():
    """docs/dispersion.md's table of the inertia-gradient section quotes docs/bench/wave_validity.json."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    doc = json.loads((root / "docs" / "bench" / "wave_validity.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    table = page.split("## Inertia gradients")[1].split("\n\n* ")[0]
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines() if line.startswith("| ")}

    def span(values):
        lo, hi = f"{min(values):.3g}", f"{max(values):.3g}"
        return f"{lo} d" if lo == hi else f"{lo}-{hi} d"

    for case in doc["cases"]:
        name = case["assembly"].replace(", K_s = 0, through", ", through")
        line = rows[name]
        models = case["models"]
        for m in ("cauchy", "inertia_gradient_longwave", "inertia_gradient"):
            for i in (0, 1):
                values = [r["validity"][i]["wavelength_in_diameters"] for r in models[m]["directions"]]
                assert span(values) in line, (name, m, i)
        ratio = [c["validity"][0]["wavelength_in_diameters"] / g["validity"][0]["wavelength_in_diameters"]
                 for c, g in zip(models["cauchy"]["directions"], models["inertia_gradient"]["directions"])]
        assert f"{min(ratio):.2f}-{max(ratio):.2f}" in line
        assert all(r["stable"] for r in models["inertia_gradient"]["directions"])


def test_a_sphere_assembly_is_refused_by_name_before_any_work():
    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.mechanics.wave_models import study

    asm = from_spec("fcc:1:1:1")
    with pytest.raises(ValueError, match="disk assemblies .*3-D"):
        study(asm, k_n=17.5, k_s=8.75, models=("inertia_gradient",))
