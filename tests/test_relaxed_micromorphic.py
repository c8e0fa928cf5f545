"""The relaxed micromorphic continuum: its generated plane-wave matrices against the energy written with full
indices, its Cauchy limit, the fit on a known model, the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grainmech.generated import dispersion_2d as gen
from grainmech.runtime.mechanics import relaxed_micromorphic as rm
from grainmech.runtime.mechanics.inertia_gradient import d_directions

EPS = np.finfo(float).eps
#: the micro-distortion order (11, 22, 12, 21), written out here
PAIRS = ((0, 0), (1, 1), (0, 1), (1, 0))
#: Voigt (11, 22, 12) to tensor index pairs
VOIGT = {(0, 0): 0, (1, 1): 1, (0, 1): 2, (1, 0): 2}
C_ISO = np.array([[26.0, 8.8, 0.0], [8.8, 26.0, 0.0], [0.0, 0.0, 8.6]])


def _full(C):
    """``C_ijkl`` [2, 2, 2, 2] of a Voigt matrix on ``(e11, e22, 2 e12)``."""
    F = np.zeros((2, 2, 2, 2))
    for i in range(2):
        for j in range(2):
            for k in range(2):
                for l in range(2):
                    F[i, j, k, l] = C[VOIGT[(i, j)], VOIGT[(k, l)]]
    return F


def _energy(z, k, C_e, C_micro, mu_c, mu_e_Lc2):
    """The time-averaged energy of the complex plane wave ``u = a e^{ik.x}``, ``P = p e^{ik.x}`` by full indices:
    ``1/2 [sym(g).C_e.sym(g)^* + 2 mu_c skew(g).skew(g)^* + sym(p).C_micro.sym(p)^* + mu_e L_c^2 |Curl P|^2]``
    with ``g = i a k - p`` and ``(Curl P)_i = i (k1 p_i2 - k2 p_i1)``."""
    a = z[:2]
    p = np.zeros((2, 2), dtype=complex)
    for n, (i, j) in enumerate(PAIRS):
        p[i, j] = z[2 + n]
    g = 1j * np.outer(a, k) - p
    sg, wg, sp_ = 0.5 * (g + g.T), 0.5 * (g - g.T), 0.5 * (p + p.T)
    Ce, Cm = _full(C_e), _full(C_micro)
    W = 0.5 * np.einsum("ij,ijkl,kl->", sg, Ce, sg.conj())
    W += mu_c * np.einsum("ij,ij->", wg, wg.conj())
    W += 0.5 * np.einsum("ij,ijkl,kl->", sp_, Cm, sp_.conj())
    curl = np.array([1j * (k[0] * p[i, 1] - k[1] * p[i, 0]) for i in range(2)])
    W += 0.5 * mu_e_Lc2 * np.sum(np.abs(curl) ** 2)
    return float(W.real)


def _random_model(rng):
    R = rng.normal(size=(3, 3))
    C_micro = C_ISO + 4.0 * R @ R.T
    C_e = np.linalg.inv(np.linalg.inv(C_ISO) - np.linalg.inv(C_micro))
    Jr = rng.normal(size=(4, 4))
    J = 0.02 * Jr @ Jr.T + 0.01 * np.eye(4)
    return rm.RelaxedMicromorphic(C_ISO, 0.5 * (C_e + C_e.T), C_micro, 3.0, 0.4, J, 2650.0)


def test_generated_stiffness_is_the_plane_wave_energy_by_full_indices():
    """``K(k)/rho`` with the micro-distortion ``P = i P'``: ``1/2 z.K.z = W(a, i P')`` for real ``z``, and
    the Hermitian form of the complex energy is ``K`` (each entry by polarisation of ``W``)."""
    rng = np.random.default_rng(11)
    m = _random_model(rng)
    rho = 2650.0
    for k in rng.normal(size=(4, 2)):
        K = gen.relaxed_micromorphic(m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2, k, rho) * rho / 1e15
        phase = np.array([1, 1, 1j, 1j, 1j, 1j])
        H = np.zeros((6, 6))
        E = np.eye(6)
        for p in range(6):
            for q in range(6):
                # polarisation: H_pq = W(e_p + e_q) - W(e_p) - W(e_q) for the real form in (a, P')
                H[p, q] = (_energy(phase * (E[p] + E[q]), k, m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2)
                           - _energy(phase * E[p], k, m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2)
                           - _energy(phase * E[q], k, m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2))
        assert np.max(np.abs(K - H)) <= 1e3 * EPS * np.max(np.abs(H))


def test_generated_inertia_is_block_diagonal():
    J = np.arange(16.0).reshape(4, 4)
    J = J + J.T
    M = gen.relaxed_inertia(J)
    assert np.array_equal(M[:2, :2], np.eye(2))
    assert np.array_equal(M[2:, 2:], J)
    assert not M[:2, 2:].any()


def test_long_waves_give_the_series_stiffness_by_hand():
    """``C_M = C_micro (C_e + C_micro)^-1 C_e``: isotropic ``C_e = 2 C``, ``C_micro = 2 C`` give ``C_M = C`` (springs
    in series); the acoustic speeds at small ``k`` are Cauchy's with ``C``."""
    lam, mu = 7.0, 5.0
    C = np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    assert np.allclose(rm.macro_stiffness(2 * C, 2 * C), C, rtol=10 * EPS, atol=0)
    m = rm.RelaxedMicromorphic(C, 2 * C, 2 * C, 4.0, 0.3, 0.05 * np.eye(4), 2650.0)
    n = np.array([np.cos(0.4), np.sin(0.4)])
    k = 1e-2
    w = m.omega(np.array([k * n]), follow=False)[0]
    want = np.sqrt(1e15 * np.array([mu, lam + 2 * mu]) / 2650.0) * k
    # the k^4 term, relative k^2 d / (2 c) with |d| below 1 kN and c of order 10 GPa: below 1e-5 (smaller k
    # drowns omega^2 in the round-off of the optical eigenvalues, 1e9 times larger)
    assert np.max(np.abs(w / want - 1.0)) <= 1e-5
    assert m.stable


def test_the_long_wave_d_of_the_model_is_its_branches_k4_coefficient():
    rng = np.random.default_rng(12)
    m = _random_model(rng)
    n = np.array([[np.cos(0.3), np.sin(0.3)]])
    c = np.linalg.eigvalsh(gen.cauchy(m.C_M, n, 1.0)[0] / 1e15)
    k1, k2 = 2e-2, 4e-2
    y = [m.rho_bar * m.omega(kk * n, follow=False)[0] ** 2 / 1e15 for kk in (k1, k2)]
    q = [(yy - c * kk ** 2) / kk ** 4 for yy, kk in zip(y, (k1, k2))]
    # Richardson: q(k) = d + e k^2
    d = (q[0] * k2 ** 2 - q[1] * k1 ** 2) / (k2 ** 2 - k1 ** 2)
    # the Richardson remainder O(k^4) and the round-off of omega^2 - c k^2: 1e-3 of the largest |d|
    want = m.d(n)[0]
    assert np.max(np.abs(d - want)) <= 1e-3 * np.max(np.abs(want))


def test_cutoffs_are_imposed_exactly_for_any_rotation():
    rng = np.random.default_rng(13)
    m = _random_model(rng)
    K0 = gen.relaxed_micromorphic(m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2, np.zeros(2), 1.0)[2:, 2:] / 1e15
    cut = np.array([2e6, 3e6, 5e6, 8e6])
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    J = rm.micro_inertia_from_cutoffs(K0, cut, Q, 2650.0)
    other = rm.RelaxedMicromorphic(m.C_M, m.C_e, m.C_micro, m.mu_c, m.mu_e_Lc2, J, 2650.0)
    assert np.allclose(other.cutoffs(), cut, rtol=1e-10)
    assert other.stable


def test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw():
    rng = np.random.default_rng(14)
    truth = _random_model(rng)
    train = np.deg2rad(np.arange(7.5, 180.0, 30.0))
    kk = np.linspace(0.1, 1.2, 8)
    lines = [kk[:, None] * np.array([np.cos(t), np.sin(t)]) for t in train]
    k = np.concatenate(lines)
    w = np.concatenate([truth.omega(l) for l in lines])
    model = rm.fit_relaxed_micromorphic(truth.C_M, truth.rho_bar, truth.d(d_directions()), truth.cutoffs(), k, w,
                                        diameter=1.0)
    assert model.stable
    assert 1 <= model.fit["status"] <= 4 and model.fit["evaluations"] < model.fit["max_nfev"]
    assert np.max(np.abs(rm.macro_stiffness(model.C_e, model.C_micro) - truth.C_M)) <= 1e-10 * np.max(truth.C_M)
    assert np.allclose(model.cutoffs(), truth.cutoffs(), rtol=1e-8)
    held = np.deg2rad(np.arange(0.0, 180.0, 30.0))
    err = max(np.max(np.abs(model.omega(l) / truth.omega(l) - 1.0))
              for l in (np.linspace(0.05, 1.2, 7)[:, None] * np.array([np.cos(t), np.sin(t)]) for t in held))
    # The fit converges (status 2 after 578-582 evaluations), to an optimum that is not the known model (its cost
    # 1.28e-4 bounds the training residuals by sqrt(2 cost) = 1.6e-2, not by the ridge's 1e-3): the held-out error
    # measured 0.00781 with OpenBLAS's Haswell, SkylakeX and Sandybridge kernels, the same to 6e-8 (the
    # unconverged fit this replaces moved between 0.0087 and 0.0142). 1e-2 leaves 28 % above that optimum and is
    # an eighth of the 0.078 of the Cauchy branches of the same model on these lines.
    assert err <= 1e-2
    json.dumps(model.to_dict(), allow_nan=False)


def test_the_jacobian_is_the_finite_difference_one(monkeypatch):
    """The fit's Jacobian (Hellmann-Feynman for the followed pair) against central differences of its residuals at
    a generic point; the bound as in tests/test_inertia_gradient.py: ``|D(h) - D(h/2)|`` (three times the
    truncation estimate of ``D(h/2)``) plus the round-off ``8 eps max|r| / (h/2)`` plus the Jacobian's own
    central differences of the constants (step ``FD_STEP`` = 6e-6: truncation ``FD_STEP^2`` times third
    derivatives of order one, round-off ``eps / FD_STEP``; 1e-8 relative to the largest entry covers both)."""
    from scipy import optimize

    rng = np.random.default_rng(15)
    truth = _random_model(rng)
    lines = [np.linspace(0.1, 1.2, 5)[:, None] * np.array([np.cos(t), np.sin(t)]) for t in np.deg2rad((7.5, 67.5))]
    k = np.concatenate(lines)
    w = np.concatenate([truth.omega(line) for line in lines])
    seen = {}

    def capture(fun, x0, jac=None, **kw):
        seen.update(fun=fun, jac=jac, x0=x0)
        raise StopIteration

    # the fit's own residual and Jacobian functions, taken from its call of least_squares
    monkeypatch.setattr(optimize, "least_squares", capture)
    with pytest.raises(StopIteration):
        rm.fit_relaxed_micromorphic(truth.C_M, truth.rho_bar, truth.d(d_directions()), truth.cutoffs(), k, w,
                                    diameter=1.0)
    monkeypatch.undo()
    f = seen["fun"]
    theta = seen["x0"] + 0.1 * rng.normal(size=seen["x0"].size)
    jac = seen["jac"](theta)

    def central(h):
        return np.stack([(f(theta + h * e) - f(theta - h * e)) / (2 * h) for e in np.eye(theta.size)], axis=1)

    h = 1e-4
    D1, D2 = central(h), central(h / 2)
    bound = (np.abs(D1 - D2) + 8 * EPS * max(np.max(np.abs(f(theta))), 1.0) / (h / 2)
             + 1e-8 * np.max(np.abs(jac)))
    assert np.all(np.abs(jac - D2) <= bound)
    assert np.max(np.abs(jac)) >= 1e3 * np.max(bound)


def test_fit_refuses_missing_constants_and_three_dimensions():
    d = -np.ones((36, 2))
    k, w = np.array([[1.0, 0.0]]), np.array([[1e6, 2e6]])
    with pytest.raises(ValueError, match="2-D"):
        rm.fit_relaxed_micromorphic(np.eye(6), 2650.0, d, [], k, w, diameter=1.0)
    with pytest.raises(ValueError, match="positive definite"):
        rm.fit_relaxed_micromorphic(-C_ISO, 2650.0, d, [], k, w, diameter=1.0)
    with pytest.raises(ValueError, match="vanishes"):
        rm.fit_relaxed_micromorphic(C_ISO, 2650.0, 0 * d, [], k, w, diameter=1.0)
    with pytest.raises(ValueError, match="d_exact"):
        rm.fit_relaxed_micromorphic(C_ISO, 2650.0, d[:3], [], k, w, diameter=1.0)
    with pytest.raises(ValueError, match="at least one"):
        rm.fit_relaxed_micromorphic(C_ISO, 2650.0, d, [], np.zeros((0, 2)), np.zeros((0, 2)), diameter=1.0)
    with pytest.raises(ValueError, match="cut-offs"):
        rm.fit_relaxed_micromorphic(C_ISO, 2650.0, d, [1e6] * 5, k, w, diameter=1.0)
    with pytest.raises(ValueError, match="rho_bar"):
        rm.fit_relaxed_micromorphic(C_ISO, float("nan"), d, [], k, w, diameter=1.0)


def test_stability_refuses_an_indefinite_micro_inertia():
    assert not rm.constants_stable(2 * C_ISO, 2 * C_ISO, 1.0, 0.1, -np.eye(4))
    assert not rm.constants_stable(2 * C_ISO, 2 * C_ISO, 0.0, 0.1, np.eye(4))
    assert rm.constants_stable(2 * C_ISO, 2 * C_ISO, 1.0, 0.0, np.eye(4))


def test_study_refuses_a_sphere_assembly_for_the_relaxed_model():
    from grainmech.runtime.assembly.spec import from_spec
    from grainmech.runtime.mechanics.wave_models import study

    with pytest.raises(ValueError, match="3-D"):
        study(from_spec("fcc:1:1:1"), k_n=17.5, k_s=8.75, models=("relaxed_micromorphic",))


def test_the_pages_relaxed_table_is_the_record():
    """docs/dispersion.md's relaxed micromorphic table quotes docs/bench/wave_validity.json."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    doc = json.loads((root / "docs" / "bench" / "wave_validity.json").read_text())
    page = (root / "docs" / "dispersion.md").read_text()
    table = page.split("### Relaxed micromorphic")[1].split("| assembly |")[1].split("\n\n")[0]
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines() if line.startswith("| ")}

    def span(values):
        lo, hi = f"{min(values):.3g}", f"{max(values):.3g}"
        return f"{lo} d" if lo == hi else f"{lo}-{hi} d"

    cases = [c for c in doc["cases"] if "relaxed_micromorphic" in c["models"]]
    assert cases and len(rows) == len(cases)
    for case in cases:
        line = rows[case["assembly"]]
        models = case["models"]
        for m in ("cauchy", "inertia_gradient", "relaxed_micromorphic"):
            values = [[r["validity"][i]["wavelength_in_diameters"] for r in models[m]["directions"]] for i in (0, 1)]
            assert f"{span(values[0])} / {span(values[1])}" in line, (case["assembly"], m)
        ratio = [c["validity"][0]["wavelength_in_diameters"] / g["validity"][0]["wavelength_in_diameters"]
                 for c, g in zip(models["cauchy"]["directions"], models["relaxed_micromorphic"]["directions"])]
        assert f"{min(ratio):.2f}-{max(ratio):.2f}" in line
        assert all(r["stable"] for r in models["relaxed_micromorphic"]["directions"])
