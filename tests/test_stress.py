"""Numerical stability stress tests (docs/stress.md): extreme stiffness ratios, peaked densities,
awkward assemblies, renumbering, rotated cells, noisy inversion.

Every test compares with an independent value: eq. (35) by hand, trapezoid quadrature of eqs.
(29)-(31) (exact for trigonometric polynomials of degree < N), mpmath Bessel ratios, the
delta-density limit written out by hand, exact scaling laws (linearity in the stiffnesses,
dimensional analysis for the geometry), permutation/rotation covariance, the least-squares
perturbation bound.  Generic properties checked on every tensor (`check_tensor`): finite,
symmetric to 1e-12 relative, eigenvalues >= -1e-12 * max |eigenvalue| (non-negative energy).
Heavy variants are marked slow (`python -m pytest -q -m slow`).
"""

import importlib.util

import numpy as np
import pytest

from grainmech.derive import notation
from grainmech.derive.density import parse_density, von_mises_harmonics
from grainmech.generated import closed_forms_2d as iso
from grainmech.generated import fourier_2d as four
from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.assembly import SQRT3, Assembly, hexagonal, paper_assembly
from grainmech.runtime.continuum.averaging import from_full, rotate, to_full
from grainmech.runtime.mechanics.contacts import find_contacts
from grainmech.runtime.mechanics.factor import FloppyModeError
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.continuum.invert import NAMES, design_matrix, invert, model_matrix
from grainmech.runtime.packing import tridisperse
from grainmech.runtime.mechanics.stiffness import contact_stiffness

import reference_experiments as reference

TENSORS = ("C_M", "C_m", "A")
BCS = ("paper", "periodic", "affine")
RATIOS = (0.0, 1e-6, 1e-3, 1.0, 1e2, 1e4)   # K_s / K_n that every assembly here accepts 


# ------------------------------------------------------------------------------------------- helpers

def check_tensor(M, what, shape=None):
    """Finite, symmetric to 1e-12 relative, eigenvalues >= -1e-12 * max |eigenvalue|."""
    M = np.asarray(M, dtype=float)
    if shape is not None:
        assert M.shape == shape, f"{what}: shape {M.shape}"
    assert np.all(np.isfinite(M)), f"{what}: non-finite entries"
    scale = float(np.max(np.abs(M)))
    assert np.max(np.abs(M - M.T)) <= 1e-12 * scale, f"{what}: asymmetric"
    w = np.linalg.eigvalsh(0.5 * (M + M.T))
    top = float(np.max(np.abs(w))) if w.size else 0.0
    assert w.min() >= -1e-12 * top, f"{what}: negative energy, eigenvalue {w.min():.3e} of max {top:.3e}"


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def lattice(nx, ny, vacancies=(), d=1.0):
    """Hexagonal nx x ny cell without the sites ``vacancies`` (grain index j*nx + i of site (i, j))."""
    h = hexagonal(nx, ny, d)
    keep = np.ones(h.n_grains, dtype=bool)
    keep[list(vacancies)] = False
    return Assembly(centres=h.centres[keep], radii=h.radii[keep], cell=h.cell, name=f"hex {nx}x{ny} - {len(vacancies)}")


def add_grains(a, x, r):
    x = np.atleast_2d(np.asarray(x, dtype=float))
    r = np.broadcast_to(np.asarray(r, dtype=float), (x.shape[0],))
    return Assembly(centres=np.vstack([a.centres, x]), radii=np.append(a.radii, r), cell=a.cell)


def rotation(phi):
    return np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])


def rotated(a, phi):
    """Rotate every centre and the cell columns (and the paper anchors) by ``phi``: same fractional coordinates."""
    Q = rotation(phi)
    anchor = None if a.anchor_branch is None else a.anchor_branch @ Q.T
    return Assembly(centres=a.centres @ Q.T, radii=a.radii, cell=Q @ a.cell, boundary=a.boundary,
                    anchor_branch=anchor, name=f"{a.name} rotated {phi}")


def scaled(a, s):
    anchor = None if a.anchor_branch is None else a.anchor_branch * s
    return Assembly(centres=a.centres * s, radii=a.radii * s, cell=a.cell * s, boundary=a.boundary,
                    anchor_branch=anchor)


def rotate_matrix(M, kind, phi):
    return from_full(rotate(to_full(M, kind), phi), kind)


@pytest.fixture(scope="module")
def tri64():
    return tridisperse(64, 1)      # jammed tridisperse packing with 5 rattlers (0.3 s)


VAC = (3, 14, 27)                  # three vacancies in a hexagonal 6 x 6 cell: a small disordered assembly


def assemblies(tri64):
    return {"B": paper_assembly("B"), "C": paper_assembly("C"), "tri64": tri64, "vac6x6": lattice(6, 6, VAC)}


# ---------------------------------------------------------------------- closed forms: stiffness ratios

def n_(t):
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def s_(t):
    return np.stack([-np.sin(t), np.cos(t)], axis=-1)


def K_(t, kn, ks, kns):
    n, s = n_(t), s_(t)
    return (kn * np.einsum("...i,...j->...ij", n, n) + ks * np.einsum("...i,...j->...ij", s, s)
            + kns * (np.einsum("...i,...j->...ij", n, s) + np.einsum("...i,...j->...ij", s, n)))


E2 = np.array([[0.0, 1.0], [-1.0, 0.0]])   # e_ij3 (2-D Levi-Civita)


def pointwise(t, kn, ks, kns, G, l, Np):
    """Integrands of eqs. (29), (31a), (31b) at the directions ``t`` (before the density weight)."""
    K, n = K_(t, kn, ks, kns), n_(t)
    C = l**2 * Np * np.einsum("...ik,...j,...l->...ijkl", K, n, n)
    Ag = l**4 * Np / 4 * np.einsum("...il,...j,...k,...m,...n->...ijklmn", K, n, n, n, n)
    Au = l**2 * Np * G * np.einsum("lm,ij,...k,...n->...ijklmn", E2, E2, n, n)
    return C, Ag, Au


def quadrature(xi, kn, ks, kns, G, l=1.3, Np=0.7, N=64):
    """Trapezoid rule on N points: exact for the degree <= 6 integrands times a degree <= 6 xi (N > 12)."""
    t = 2 * np.pi * np.arange(N) / N
    w = xi(t) * 2 * np.pi / N
    C, Ag, Au = pointwise(t, kn, ks, kns, G, l, Np)
    return (np.einsum("n,n...->...", w, C), np.einsum("n,n...->...", w, Ag), np.einsum("n,n...->...", w, Au))


def as_matrices(C, Ag, Au):
    return {"C_M": notation.C_M_matrix(C), "C_m": notation.C_m_matrix(C),
            "A_g": notation.A_matrix(Ag), "A_u": notation.A_matrix(Au)}


def generated(module, kn, ks, kns, G, l=1.3, Np=0.7, **h):
    return {"C_M": module.C_M(kn, ks, kns, l, Np, **h), "C_m": module.C_m(kn, ks, kns, l, Np, **h),
            "A_g": module.A_g(kn, ks, kns, l, Np, **h), "A_u": module.A_u(G, l, Np, **h)}


@pytest.mark.parametrize("ratio", [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 1.0, 1e2, 1e4])
def test_closed_forms_over_stiffness_ratios(ratio):
    kn = 17.5
    ks = ratio * kn
    kns = 0.3 * np.sqrt(kn * ks)       # K_n K_s >= K_ns^2: a positive semi-definite contact
    G, l, Np = 0.4, 1.3, 0.7
    # eq. (35) by hand: C11 = l^2 N_p (3 k_n + k_s)/8, C12 = l^2 N_p (k_n - k_s)/8, C33 = l^2 N_p (k_n + k_s)/8
    hand = l**2 * Np / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])
    got = generated(iso, kn, ks, kns, G)
    assert rel(got["C_M"], hand) <= 1e-14
    ref = as_matrices(*quadrature(lambda t: np.full_like(t, 1 / (2 * np.pi)), kn, ks, kns, G))
    # a von Mises density (kappa = 3) for the Fourier forms; its harmonics above 6 do not contribute
    a, b = von_mises_harmonics(3.0, 0.4)
    h = {f"{ab}{m}": float(v[m]) for m in (2, 4, 6) for ab, v in (("a", a), ("b", b))}
    xi6 = lambda t: (1 + sum(h[f"a{m}"] * np.cos(m * t) + h[f"b{m}"] * np.sin(m * t)  # noqa: E731
                             for m in (2, 4, 6))) / (2 * np.pi)
    ref4 = as_matrices(*quadrature(xi6, kn, ks, kns, G))
    got4 = generated(four, kn, ks, kns, G, **h)
    for k in ("C_M", "C_m", "A_g", "A_u"):
        for which, g, r in (("isotropic", got[k], ref[k]), ("fourier", got4[k], ref4[k])):
            assert np.all(np.isfinite(g))
            assert np.max(np.abs(g - r)) <= 1e-13 * np.max(np.abs(r)), (which, k)
            check_tensor(g, f"{which} {k} at K_s/K_n = {ratio}")
    for lam in (1e-9, 1e12):        # linear in the stiffnesses: exact scaling
        for module, hh in ((iso, {}), (four, h)):
            big = generated(module, lam * kn, lam * ks, lam * kns, lam * G, **hh)
            small = generated(module, kn, ks, kns, G, **hh)
            for k in big:
                assert rel(big[k], lam * small[k]) <= 1e-12, (module.__name__, k, lam)


# ---------------------------------------------------------------------- identify(): stiffness ratios

@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", ["B", "C", "tri64", "vac6x6"])
def test_identify_over_stiffness_ratios(tri64, name, bc):
    asm = assemblies(tri64)[name]
    kn = 17.5
    for ratio in RATIOS:
        ident = identify(asm, k_n=kn, k_s=ratio * kn, bc=bc)
        for t in TENSORS:
            check_tensor(ident.tensor(t), f"{name} {bc} {t} K_s/K_n={ratio}")
        ks = ratio * kn
        eq35 = 2 * SQRT3 / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])
        if name in ("B", "C") and bc in ("paper", "affine"):
            # every grain of B and C is prescribed in the paper's C^M experiment: the affine C^M, which is
            # 3/4 (B) and 2/3 (C) of assembly A's eq. (35) with l^2 N_p = 2 sqrt 3 (conventions)
            frac = {"B": 0.75, "C": 2 / 3}[name]
            assert rel(ident.C_M, frac * eq35) <= 1e-12
        if name == "B" and bc == "paper":
            # docs/experiments.md / tests/test_identify.py hand result: C^m_ijkl = S_ik l0_j l0_l / V,
            # S = diag(k_n + 3 k_s, 3 k_n + k_s), V = 4 sqrt 3, l0 = (1/2, sqrt3/2)
            S = np.diag([kn + 3 * ks, 3 * kn + ks])
            l0 = np.array([0.5, SQRT3 / 2])
            ref = notation.C_m_matrix(np.einsum("ik,j,l->ijkl", S, l0, l0) / (4 * SQRT3))
            assert np.max(np.abs(ident.C_m - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_assembly_A_is_eq35_at_every_ratio():
    kn = 17.5
    for ratio in (0.0, 1e-12, 1e-11, 1e-9, 1e-6, 1.0, 1e4):
        ks = ratio * kn
        hand = 2 * SQRT3 / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])
        for bc in BCS:
            ident = identify(paper_assembly("A"), k_n=kn, k_s=ks, bc=bc, tensors=("C_M",))
            assert rel(ident.C_M, hand) <= 1e-12, (ratio, bc)


# fixed: Factor now applies its pivot test to the Jacobi-scaled K_ff (it was unit dependent)
@pytest.mark.parametrize("bc", ["periodic", "paper"])
def test_small_shear_stiffness_is_not_a_floppy_mode(tri64, bc):
    kw = dict(k_n=1.0, k_s=1e-9, tensors=("C_M",), bc=bc)
    big = identify(scaled(tri64, 1e3), **kw)          # accepted: the same physics in micrometres
    small = identify(tri64, **kw)                      # raised FloppyModeError before the fix
    assert rel(small.C_M, big.C_M) <= 1e-8             # C^M is invariant under a change of length unit


def test_assembly_A_periodic_at_ratio_1e_12():
    kn, ks = 17.5, 17.5e-12
    hand = 2 * SQRT3 / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])
    got = identify(paper_assembly("A"), k_n=kn, k_s=ks, bc="periodic", tensors=("C_M",))
    assert rel(got.C_M, hand) <= 1e-12


def test_small_shear_stiffness_pivots_are_only_a_unit_artefact(tri64):
    # K_ff of the periodic C^M experiment (K_s/K_n = 1e-9) has an eigenvalue ratio below 1e-12 only because
    # rotation and translation DOFs have different units; its Jacobi-scaled form D^-1/2 K D^-1/2 (unit
    # free, what Factor's pivot test now looks at) is well conditioned, so the system is not floppy.
    c = find_contacts(tri64.centres, tri64.radii, tri64.cell)
    system = ex.build_system(tri64.centres, tri64.radii, tri64.area, c,
                             contact_stiffness(c.n_contacts, 1.0, 1e-9, 0.0, 0.0))
    exp = ex.make_experiment(system, "C_M", "periodic")
    free = system.dofs[~exp.prescribed]
    K = system.S[free][:, free].toarray()
    w = np.linalg.eigvalsh(K)
    d = np.sqrt(np.diag(K))
    ws = np.linalg.eigvalsh(K / d[:, None] / d[None, :])
    assert w.min() > 0 and w.min() / w.max() < 1e-12      # what the relative pivot test sees
    assert ws.min() / ws.max() > 1e-6                      # unit free: far from singular
    got = identify(tri64, k_n=1.0, k_s=1e-9, tensors=("C_M",), bc="periodic")
    check_tensor(got.C_M, "tri64 periodic K_s/K_n = 1e-9")


@pytest.mark.parametrize("method", ["condensation", "energy"])
@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", ["B", "C", "tri64", "vac6x6"])
def test_stiffness_scaling_is_exact(tri64, name, bc, method):
    asm = assemblies(tri64)[name]
    k = dict(k_n=17.5, k_s=8.75, k_ns=2.0, G=0.3)
    ref = identify(asm, bc=bc, method=method, **k)
    for lam in (1e-9, 1e12):
        got = identify(asm, bc=bc, method=method, **{key: lam * v for key, v in k.items()})
        for t in TENSORS:
            check_tensor(got.tensor(t), f"{name} {bc} {method} {t} x{lam}")
            assert rel(got.tensor(t), lam * ref.tensor(t)) <= 1e-12, (t, lam)


@pytest.mark.parametrize("bc", BCS)
def test_geometry_scaling_law(tri64, bc):
    # dimensional analysis: C = sum k l l / V is invariant when every length is scaled by s; A ~ l^4 / V ~ s^2
    k = dict(k_n=17.5, k_s=8.75, G=0.3)
    ref = identify(tri64, bc=bc, **k)
    for s in (1e-3, 1e3):
        got = identify(scaled(tri64, s), bc=bc, **{**k, "G": k["G"] * s**2})   # G l^2 / V: G ~ s^2 keeps A^u ~ s^2
        assert rel(got.C_M, ref.C_M) <= 1e-10
        assert rel(got.C_m, ref.C_m) <= 1e-10
        assert rel(got.A, s**2 * ref.A) <= 1e-10


# ------------------------------------------------------------------------------------------ densities

KAPPAS = (0.0, 1e-8, 1e-3, 1.0, 10.0, 1e2, 1e3, 1e4)


def test_von_mises_harmonics_do_not_overflow_and_tend_to_two():
    import mpmath

    rng = np.random.default_rng(5)
    t0 = rng.uniform(-np.pi, np.pi, size=len(KAPPAS))
    a, b = von_mises_harmonics(np.array(KAPPAS), t0)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    assert np.all(np.abs(a) <= 2) and np.all(np.abs(b) <= 2)
    assert np.all(a[:, 0] == 1.0) and np.all(b[:, 0] == 0.0)            # A0 = 1: normalised
    a0, _ = von_mises_harmonics(np.array(KAPPAS), 0.0)
    assert np.all(np.diff(a0[:, [2, 4, 6]], axis=0) >= 0)                # increasing in kappa
    # large kappa: a_j = 2 I_{j/2}/I_0 = 2 - j^2/(4 kappa) + O(1/kappa^2) (Hankel expansion)
    for j in (2, 4, 6):
        assert abs(2 - a0[-1, j] - j**2 / (4 * 1e4)) < 2 * j**4 / 1e8
    # mpmath at 40 digits, independent of scipy's ive
    mpmath.mp.dps = 40
    for kappa in (1.0, 1e2, 1e4):
        a, b = von_mises_harmonics(kappa, 0.3)
        for j in (2, 4, 6):
            r = mpmath.besseli(j // 2, kappa) / mpmath.besseli(0, kappa)
            assert abs(a[j] - float(2 * r * mpmath.cos(j * 0.3))) <= 1e-13
            assert abs(b[j] - float(2 * r * mpmath.sin(j * 0.3))) <= 1e-13


# fixed: grainmech.derive.density.ive switches to the large-argument expansion where scipy's ive is NaN
def test_von_mises_harmonics_for_huge_kappa():
    a, b = von_mises_harmonics(1e10, 0.3)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    # limit: 2 cos(j t0) (1 - j^2/(8 kappa)) for j = 2, 4, 6
    np.testing.assert_allclose(a[[2, 4, 6]], 2 * np.cos(np.array([2, 4, 6]) * 0.3), rtol=1e-8)


def test_peaked_density_text_stays_normalised():
    d = parse_density("exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))")
    f = d.numpy_function()
    t = 2 * np.pi * np.arange(2**16) / 2**16
    for kappa in (1.0, 1e2, 1e3, 1e4):
        with np.errstate(over="raise", invalid="raise"):
            v = f(t, kappa=kappa, t0=0.3)
        assert np.all(np.isfinite(v)) and v.min() >= 0
        # periodic analytic integrand: the trapezoid rule converges geometrically (peak width 1/(2 sqrt kappa))
        assert abs(v.mean() * 2 * np.pi - 1) < 1e-10
        a, b, err = d.harmonics_numeric({"kappa": kappa, "t0": 0.3})
        assert a[0] == pytest.approx(1.0, abs=1e-12)


def delta_limit(t0, kn, ks, kns, G, l, Np):
    """Hand closed forms for xi = (delta(t - t0) + delta(t - t0 - pi))/2: both deltas give the same
    (even-degree integrands), so <f> = f(t0)."""
    return as_matrices(*pointwise(np.asarray(t0), kn, ks, kns, G, l, Np))


def test_sharp_von_mises_approaches_the_single_direction_closed_form():
    kn, ks, kns, G, l, Np, t0 = 17.5, 8.75, 3.0, 0.4, 1.3, 0.7, 0.3
    lim = delta_limit(t0, kn, ks, kns, G, l, Np)
    h = 1e-3   # second derivative in t0 by central differences (error ~h^2 f''''/12, negligible here)
    lp, lm = delta_limit(t0 + h, kn, ks, kns, G, l, Np), delta_limit(t0 - h, kn, ks, kns, G, l, Np)
    for kappa in (1e2, 1e3, 1e4):
        a, b = von_mises_harmonics(kappa, t0)
        hh = {f"{ab}{m}": float(v[m]) for m in (2, 4, 6) for ab, v in (("a", a), ("b", b))}
        got = generated(four, kn, ks, kns, G, l, Np, **hh)
        for k in got:
            check_tensor(got[k], f"fourier {k} kappa={kappa}")
            scale = np.max(np.abs(lim[k]))
            err = np.max(np.abs(got[k] - lim[k])) / scale
            # xi ~ exp(-2 kappa u^2): variance 1/(4 kappa), so <f> = f(t0) + f''(t0)/(8 kappa) + O(kappa^-2);
            # |f''| <= 36 max|f| for a trigonometric polynomial of degree <= 6 (Bernstein)
            assert err <= 36 / (8 * kappa), (k, kappa, err)
            second = (lp[k] - 2 * lim[k] + lm[k]) / h**2
            first_order = lim[k] + second / (8 * kappa)
            assert np.max(np.abs(got[k] - first_order)) / scale <= 100 / kappa**2, (k, kappa)


# ------------------------------------------------------------------------------------------- rattlers

@pytest.mark.parametrize("bc", BCS)
def test_rattlers_are_removed_and_change_nothing(bc):
    base = lattice(6, 6, VAC)
    site = hexagonal(6, 6).centres[14]          # a vacancy of VAC
    n = base.n_grains
    cases = {
        "no contact": add_grains(base, site, 0.3),
        # radius 0.3 shifted by 0.2 towards the +x neighbour at distance 1: touches it (0.2 + 0.5 + 0.3 = 1)
        "one contact": add_grains(base, site + [0.2, 0.0], 0.3),
        # two small disks touching each other only (one contact each)
        "dimer": add_grains(base, [site - [0.1, 0.0], site + [0.1, 0.0]], [0.1, 0.1]),
    }
    expected = {"no contact": [n], "one contact": [n], "dimer": [n, n + 1]}
    k = dict(k_n=17.5, k_s=8.75, G=0.3)
    ref = identify(base, bc=bc, **k)
    for label, asm in cases.items():
        got = identify(asm, bc=bc, **k)
        assert got.diagnostics["rattlers"] == expected[label], label
        for t in TENSORS:
            assert np.max(np.abs(got.tensor(t) - ref.tensor(t))) <= 1e-12 * np.max(np.abs(ref.tensor(t))), (label, t)
    nc = {lab: find_contacts(a.centres, a.radii, a.cell).n_contacts for lab, a in cases.items()}
    assert nc == {"no contact": 90, "one contact": 91, "dimer": 91}      # 6x6x3 - 3x6 = 90 lattice contacts


# ------------------------------------------------------------------------------ gaps at the tolerance

def test_contact_tolerance_changes_count_by_one_and_tensors_continuously():
    # a hexagonal 6x6 cell compressed by 1e-4 (every contact overlaps); grain g (site (2, 2)) is moved
    # along -x so that its contact with the +x neighbour has |l| = (R_a + R_b)(1 + f rel_tol); its other
    # contacts change by at most |dx|/2 and stay overlapping.
    nx = ny = 6
    ov, tol = 1e-4, 1e-9
    h = hexagonal(nx, ny)
    R = 0.5 * (1 + ov)
    g, nb = 2 * nx + 2, 2 * nx + 3
    res = {}
    for f in (0.3, 0.7, 1.3, 1.7):
        x = h.centres.copy()
        x[g, 0] = h.centres[nb, 0] - 2 * R * (1 + f * tol)
        asm = Assembly(centres=x, radii=np.full(h.n_grains, R), cell=h.cell)
        c = find_contacts(asm.centres, asm.radii, asm.cell)
        res[f] = (c.n_contacts, identify(asm, k_n=17.5, k_s=8.75, bc="periodic"))
    full = 3 * nx * ny
    assert [res[f][0] for f in (0.3, 0.7, 1.3, 1.7)] == [full, full, full - 1, full - 1]
    for f1, f2 in ((0.3, 0.7), (1.3, 1.7)):     # on either side: continuous (geometry differs by 4e-10)
        for t in TENSORS:
            assert rel(res[f1][1].tensor(t), res[f2][1].tensor(t)) <= 1e-8
    # same geometry (f = 1.3), the tolerance moved over the gap: exactly one contact more
    x = h.centres.copy()
    x[g, 0] = h.centres[nb, 0] - 2 * R * (1 + 1.3 * tol)
    asm = Assembly(centres=x, radii=np.full(h.n_grains, R), cell=h.cell)
    c_out = find_contacts(asm.centres, asm.radii, asm.cell, rel_tol=tol)
    c_in = find_contacts(asm.centres, asm.radii, asm.cell, rel_tol=1.5 * tol)
    assert c_in.n_contacts == c_out.n_contacts + 1
    kn, ks = 17.5, 8.75
    for bc in BCS:
        out = identify(asm, k_n=kn, k_s=ks, bc=bc, contacts=c_out)
        inn = identify(asm, k_n=kn, k_s=ks, bc=bc, contacts=c_in)
        for t in TENSORS:
            jump = inn.tensor(t) - out.tensor(t)
            # one more spring never lowers the relaxed energy (min over u of a larger quadratic form)
            w = np.linalg.eigvalsh(jump)
            assert w.min() >= -1e-12 * np.max(np.abs(inn.tensor(t))), (bc, t)
        if bc == "affine":
            # the added contact along x, |l| = L: C11 += k_n L^2/V, C33 += k_s L^2/(4 V) (eq. 14 by hand)
            L = 2 * R * (1 + 1.3 * tol)
            ref = np.zeros((3, 3))
            ref[0, 0] = kn * L**2 / asm.area
            ref[2, 2] = ks * L**2 / (4 * asm.area)
            assert np.max(np.abs(inn.C_M - out.C_M - ref)) <= 1e-12 * np.max(np.abs(inn.C_M))


# ----------------------------------------------------------------------------------- radius ratio 100

def cusp_grains(h, pairs, r):
    """Tiny disks of radius r in the cusp above the contact of touching equal disks (R) along x:
    centre = midpoint + (0, sqrt((R + r)^2 - R^2)), touching both (hand geometry)."""
    R = h.radii[0]
    y = np.sqrt((R + r) ** 2 - R**2)
    return np.array([(h.centres[a] + h.centres[b]) / 2 + [0.0, y] for a, b in pairs])


@pytest.mark.parametrize("ratio", [1e-3, 0.5])
def test_radius_ratio_100(ratio):
    h = hexagonal(6, 6)
    r = 0.005                                   # R / r = 100
    pairs = [(0, 1), (2 * 6 + 3, 2 * 6 + 4), (4 * 6 + 1, 4 * 6 + 2)]
    asm = add_grains(h, cusp_grains(h, pairs, r), r)
    c = find_contacts(asm.centres, asm.radii, asm.cell)
    assert c.n_contacts == 108 + 2 * len(pairs)
    for bc in BCS:
        cond = identify(asm, k_n=17.5, k_s=ratio * 17.5, G=0.1, bc=bc)
        en = identify(asm, k_n=17.5, k_s=ratio * 17.5, G=0.1, bc=bc, method="energy")
        assert cond.diagnostics["rattlers"] == []
        for t in TENSORS:
            check_tensor(cond.tensor(t), f"radius ratio 100 {bc} {t}")
            assert rel(en.tensor(t), cond.tensor(t)) <= 1e-9


# ---------------------------------------------------------------------------------------- floppy modes

def test_floppy_chain_names_its_grains():
    chain = Assembly(centres=[[0.5, 0.5], [1.5, 0.5], [2.5, 0.5]], radii=[0.5] * 3, cell=np.diag([3.0, 5.0]))
    for ks in (0.0, 8.75):
        with pytest.raises(FloppyModeError, match=r"grain\(s\) (0, )?1, 2") as info:
            identify(chain, k_n=17.5, k_s=ks, bc="periodic")
        assert isinstance(info.value, ValueError) and "floppy mode" in str(info.value)


def test_collinear_grain_without_shear_stiffness_is_named():
    # site (2, 2) of a hexagonal 6x6 cell keeps only its two neighbours along x (the four diagonal ones
    # removed): with K_s = 0 its transverse motion costs nothing.  With K_s > 0 it is held.
    nx = 6
    site = lambda i, j: j * nx + i   # noqa: E731
    h = hexagonal(nx, 6)
    asm = lattice(nx, 6, [site(1, 1), site(2, 1), site(1, 3), site(2, 3)])
    g = int(np.flatnonzero(np.all(np.abs(asm.centres - h.centres[site(2, 2)]) < 1e-12, axis=1))[0])
    for bc in ("periodic", "paper"):
        with pytest.raises(FloppyModeError, match=rf"grain\(s\) {g}\b"):
            identify(asm, k_n=17.5, k_s=0.0, bc=bc)
        for t, M in zip(TENSORS, (lambda i: (i.C_M, i.C_m, i.A))(identify(asm, k_n=17.5, k_s=8.75, bc=bc))):
            check_tensor(M, f"collinear grain held by K_s, {bc} {t}")


# ------------------------------------------------------------------------------------------ renumbering

def permuted(a, perm):
    return Assembly(centres=a.centres[perm], radii=a.radii[perm], cell=a.cell,
                    boundary=None if a.boundary is None else a.boundary[perm],
                    anchor_branch=None if a.anchor_branch is None else a.anchor_branch[perm])


@pytest.mark.parametrize("name", ["B", "C", "tri64", "vac6x6"])
def test_renumbered_grains_give_identical_tensors(tri64, name):
    asm = assemblies(tri64)[name]
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    for seed in (1, 2):
        perm = np.random.default_rng(seed).permutation(asm.n_grains)
        for bc in BCS:
            ref = identify(asm, bc=bc, **k)
            got = identify(permuted(asm, perm), bc=bc, **k)
            for t in TENSORS:
                assert rel(got.tensor(t), ref.tensor(t)) <= 1e-12, (bc, t)
            # the rattlers are the same grains under the new numbering
            assert sorted(perm[got.diagnostics["rattlers"]].tolist()) == ref.diagnostics["rattlers"]


# ---------------------------------------------------------------------------------------- rotated cells

def oblique_lattice(n=6, vacancies=()):
    """Hexagonal lattice on the oblique (rhombic) cell a1 = (n, 0), a2 = n (1/2, sqrt3/2), d = 1."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel(), j.ravel()
    keep = np.ones(i.size, dtype=bool)
    keep[list(vacancies)] = False
    x = i[keep, None] * np.array([1.0, 0.0]) + j[keep, None] * np.array([0.5, SQRT3 / 2])
    cell = np.array([[n, n / 2], [0.0, n * SQRT3 / 2]])
    return Assembly(centres=x, radii=np.full(keep.sum(), 0.5), cell=cell, name="oblique")


def test_oblique_cell_full_lattice_is_eq35():
    kn, ks = 17.5, 8.75
    hand = 2 * SQRT3 / 8 * np.array([[3 * kn + ks, kn - ks, 0], [kn - ks, 3 * kn + ks, 0], [0, 0, kn + ks]])
    for bc in ("periodic", "affine"):
        got = identify(oblique_lattice(), k_n=kn, k_s=ks, bc=bc, tensors=("C_M",))
        assert rel(got.C_M, hand) <= 1e-12


ROT_ASSEMBLIES = ["B", "C", "tri64", "vac6x6", "oblique"]


def rot_assembly(tri64, name):
    if name == "oblique":
        return oblique_lattice(6, (5, 13, 22))
    return assemblies(tri64)[name]


# ------------------------------------------------------------ the bases of the metamorphic tests

# The scaling, renumbering and rotation tests below compare the code with itself (exact laws); their
# base values are pinned here to the independent reference (tests/reference_experiments.py), on every
# assembly they use, with the constants they use (K_ns != 0, G > 0) and at a small stiffness ratio.
BASE_CONSTANTS = {"K_ns, G": dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3),
                  "K_s/K_n = 1e-3": dict(k_n=17.5, k_s=17.5e-3, k_ns=0.0, G=0.0)}


@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name, constants", [(name, "K_ns, G") for name in ROT_ASSEMBLIES]
                         + [("tri64", "K_s/K_n = 1e-3"), ("vac6x6", "K_s/K_n = 1e-3")])
def test_bases_of_the_metamorphic_tests_match_the_independent_reference(tri64, name, bc, constants):
    asm = rot_assembly(tri64, name)
    k = BASE_CONSTANTS[constants]
    got = identify(asm, bc=bc, **k)
    for t in TENSORS:
        ref = reference.relaxed_M(asm, t, bc, **k)
        assert rel(got.tensor(t), ref) <= 1e-10, (t, rel(got.tensor(t), ref))


@pytest.mark.parametrize("name", ROT_ASSEMBLIES)
def test_rotated_cell_C_tensors_are_covariant(tri64, name):
    asm = rot_assembly(tri64, name)
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    for bc in ("periodic", "affine"):
        ref = identify(asm, bc=bc, **k)
        for phi in (0.3, -0.3, 1.0, 2.5):
            got = identify(rotated(asm, phi), bc=bc, **k)
            assert got.diagnostics["n_contacts"] == ref.diagnostics["n_contacts"]
            for t in ("C_M", "C_m"):
                assert rel(got.tensor(t), rotate_matrix(ref.tensor(t), t, phi)) <= 1e-12, (bc, t, phi)
            # A in the affine mode: the energy is even in each delta, no orientation convention enters
            if bc == "affine":
                assert rel(got.A, rotate_matrix(ref.A, "A", phi)) <= 1e-12, phi


@pytest.mark.parametrize("name", ROT_ASSEMBLIES)
def test_rotated_cell_periodic_A_follows_the_upper_half_plane_rule(tri64, name):
    # docs/experiments.md: the periodic A imposes psi.J from the end that makes l point into the upper half
    # plane.  Rotating the cell by +pi/2 maps 'upper' onto the 'right' half plane of the original frame
    # (angle(l') in [0, pi) <=> angle(l) in [-pi/2, pi/2)): so A(rotated cell) is exactly the rotation of the
    # original cell's A under the 'right' rule.
    asm = rot_assembly(tri64, name)
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    got = identify(rotated(asm, np.pi / 2), bc="periodic", tensors=("A",), **k).A
    right = reference.relaxed_M(asm, "A", "periodic", **k, half_plane="right")     # the independent reference
    assert rel(got, rotate_matrix(right, "A", np.pi / 2)) <= 1e-10
    check_tensor(got, "periodic A")


def test_rotated_cell_periodic_A_covariant_only_without_half_plane_crossings():
    # hexagonal branches at 0, 60, 120 degrees: a rotation by phi in (0, 60 deg) keeps every branch's
    # orientation (no angle crosses 0 or pi) and A is covariant; phi = -0.3 sends the 0-degree branches into
    # the lower half plane and A changes by tens of percent (the documented orientation dependence).
    asm = lattice(6, 6, VAC)
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    ref = identify(asm, bc="periodic", tensors=("A",), **k).A
    for phi in (0.3, 1.0):
        got = identify(rotated(asm, phi), bc="periodic", tensors=("A",), **k).A
        assert rel(got, rotate_matrix(ref, "A", phi)) <= 1e-12
    got = identify(rotated(asm, -0.3), bc="periodic", tensors=("A",), **k).A
    assert rel(got, rotate_matrix(ref, "A", -0.3)) > 1e-2


@pytest.mark.parametrize("name", ["B", "C", "tri64"])
def test_rotated_cell_paper_mode_covariant(tri64, name):
    # B, C carry their own boundary sets and anchors (rotated with the cell); tri64 uses the default rules:
    # crossing contacts (rotation invariant) and the shortest anchor branch (unique lengths: no tie-break)
    asm = assemblies(tri64)[name]
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    ref = identify(asm, bc="paper", **k)
    for phi in (0.3, -0.3, 1.0, 2.5):
        got = identify(rotated(asm, phi), bc="paper", **k)
        for t in TENSORS:
            assert rel(got.tensor(t), rotate_matrix(ref.tensor(t), t, phi)) <= 1e-12, (t, phi)


def test_rotated_cell_paper_mode_monodisperse_tie_break_is_not_covariant():
    # docs/experiments.md: equal-length anchor candidates are tied and broken by the smallest angle in
    # [0, 2 pi): a convention that rotates with the cell only while no candidate angle wraps through 0.
    asm = lattice(6, 6, VAC)
    k = dict(k_n=17.5, k_s=8.75, G=0.3)
    ref = identify(asm, bc="paper", **k)
    got = identify(rotated(asm, 0.3), bc="paper", **k)
    for t in TENSORS:
        assert rel(got.tensor(t), rotate_matrix(ref.tensor(t), t, 0.3)) <= 1e-12
    got = identify(rotated(asm, -0.3), bc="paper", **k)
    assert rel(got.C_M, rotate_matrix(ref.C_M, "C_M", -0.3)) <= 1e-12       # no anchor in eq. (25)
    assert rel(got.C_m, rotate_matrix(ref.C_m, "C_m", -0.3)) > 1e-2         # the anchor choice changed


# ---------------------------------------------------------------------------------- noisy inversion

def fabric_of(asm):
    from grainmech.runtime.mechanics.contacts import fabric

    return fabric(find_contacts(asm.centres, asm.radii, asm.cell), asm.area)


def sym_noise(rng, shape):
    N = rng.standard_normal(shape)
    return 0.5 * (N + N.T)


def triu(M):
    i, j = np.triu_indices(M.shape[0])
    return M[i, j]


@pytest.mark.parametrize("density", ["isotropic", "measured"])
@pytest.mark.parametrize("kind", ["C_M", "C_m", "A"])
def test_noisy_inversion_error_bounded_by_condition_number(tri64, kind, density):
    """Least-squares perturbation bound: for consistent data y = D x and y + dy, dx = D^+ dy, so
    |dx| <= |dy| / s_min and |x| >= |y| / s_max, i.e. |dx|/|x| <= cond(D) |dy|/|y|: C = 1 (1.01 for
    round-off).  Checked for the column-scaled design (the reported ``cond_determined``, with the
    constants scaled by the column norms; undetermined constants dropped, their columns are zero) and,
    when everything is determined, for the raw design (``cond_unscaled``) with the raw constants."""
    fab = fabric_of(tri64)
    true = np.array({"C_M": (17.5, 8.75, 1.5), "C_m": (17.5, 8.75, 1.5), "A": (17.5, 8.75, 1.5, 0.02)}[kind])
    names = NAMES[2][kind]
    exact = model_matrix(kind, true, fab, density)
    probe = invert(exact, kind, fab, density)
    det = np.array([n not in probe.undetermined for n in names])
    P = probe.projector
    colnorm = np.linalg.norm(design_matrix(kind, fab, density, P), axis=0)
    ratios = []
    for noise in (1e-6, 1e-4, 1e-2):
        for seed in range(4):
            N = sym_noise(np.random.default_rng(seed), exact.shape)
            y = triu(exact if P is None else P @ exact @ P)
            dy = triu(N if P is None else P @ N @ P)
            dM = noise * np.linalg.norm(y) / np.linalg.norm(dy) * N          # |dy| = noise |y|
            inv = invert(exact + dM, kind, fab, density, subspace="full" if P is None else P)
            assert inv.undetermined == probe.undetermined
            assert all(np.isnan(inv.constants[n]) for n in inv.undetermined)
            xh = np.array([inv.constants[n] for n in names])
            assert np.all(np.isfinite(xh[det]))
            xs, xhs = (true * colnorm)[det], (xh * colnorm)[det]
            err_s = np.linalg.norm(xhs - xs) / np.linalg.norm(xs)
            assert err_s <= 1.01 * inv.cond_determined * noise + 1e-13, (noise, seed, err_s, inv.cond_determined)
            if det.all():
                err = np.linalg.norm(xh - true) / np.linalg.norm(true)
                assert err <= 1.01 * inv.cond_unscaled * noise + 1e-13, (noise, seed, err, inv.cond_unscaled)
            ratios.append(err_s / (inv.cond_determined * noise))
    # the noise does reach the constants (the bound is not vacuous) and the error is linear in the noise
    assert max(ratios) > 1e-3


def test_underdetermined_constants_are_named_never_returned(tri64):
    fab = fabric_of(tri64)
    rng = np.random.default_rng(3)
    # isotropic C^M (eq. 35) has no K_ns term: K_ns^M is undetermined, even with noise
    CM = model_matrix("C_M", (17.5, 8.75, 0.0), fab, "isotropic")
    for noise in (0.0, 1e-6, 1e-2):
        inv = invert(CM + noise * np.max(np.abs(CM)) * sym_noise(rng, (3, 3)), "C_M", fab, "isotropic")
        assert inv.undetermined == ["K_ns^M"] and np.isnan(inv.constants["K_ns^M"])
        assert inv.cond == np.inf and "K_ns^M" not in [k for k, v in inv.constants.items() if np.isfinite(v)]
        assert abs(inv.constants["K_n^M"] - 17.5) <= 10 * inv.cond_determined * noise * 17.5 + 1e-12
    # A with no rotational part seen: data restricted to psi without rotation gradient (e_ij psi_ij,k = 0),
    # passed as the subspace projector (runtime/invert.py docstring): G cannot be determined
    P = no_rotation_gradient_projector()
    A = P @ model_matrix("A", (17.5, 8.75, 0.0, 0.05), fab, "isotropic") @ P
    inv = invert(A + 1e-6 * np.max(np.abs(A)) * P @ sym_noise(rng, (8, 8)) @ P, "A", fab, "isotropic", subspace=P)
    assert "G" in inv.undetermined and np.isnan(inv.constants["G"])
    for n in ("K_n^g", "K_s^g"):
        assert inv.constants[n] == pytest.approx({"K_n^g": 17.5, "K_s^g": 8.75}[n], rel=1e-3)


def no_rotation_gradient_projector():
    """[8, 8] projector onto psi_ij,k with e_ij psi_ij,k = 0 (e_12 = 1, e_21 = -1), order 111..222."""
    E = np.zeros((8, 2))
    for k in range(2):
        E[notation.LABELS_A.index(f"12{k + 1}"), k] = 1.0
        E[notation.LABELS_A.index(f"21{k + 1}"), k] = -1.0
    Qe, _ = np.linalg.qr(E)
    return np.eye(8) - Qe @ Qe.T


def test_K_ns_g_is_visible_without_rotation_gradient():
    # the K_ns^g column of the isotropic closed form survives the projection onto e_ij psi_ij,k = 0
    # (half of A_g's largest k_ns entry), so only G is lost from such data, not K_ns^g
    P = no_rotation_gradient_projector()
    Ag = iso.A_g(0.0, 0.0, 1.0, 1.0, 1.0)
    assert np.max(np.abs(P @ Ag @ P)) == pytest.approx(0.5 * np.max(np.abs(Ag)), rel=1e-12)


# ------------------------------------------------------------------------------------------------ slow

@pytest.fixture(scope="module")
def big_packings():
    return {n: tridisperse(n, 1) for n in (1152, 4608)}


@pytest.mark.slow
@pytest.mark.parametrize("n", [1152, 4608])
def test_large_tridisperse_stiffness_ratio_sweep(big_packings, n):
    asm = big_packings[n]
    kn = 17.5
    for ratio in (0.0, 1e-4, 1e-2, 0.5, 1e2, 1e4):
        for bc in BCS:
            ident = identify(asm, k_n=kn, k_s=ratio * kn, bc=bc)
            for t in TENSORS:
                check_tensor(ident.tensor(t), f"N={n} {bc} {t} K_s/K_n={ratio}")
    k = dict(k_n=kn, k_s=0.5 * kn, k_ns=1.0, G=0.3)
    for bc in BCS:
        for method in ("condensation", "energy"):
            ref = identify(asm, bc=bc, method=method, **k)
            for lam in (1e-9, 1e12):
                got = identify(asm, bc=bc, method=method, **{key: lam * v for key, v in k.items()})
                for t in TENSORS:
                    assert rel(got.tensor(t), lam * ref.tensor(t)) <= 1e-12, (bc, method, t, lam)


@pytest.mark.slow
def test_large_tridisperse_renumbering_and_rotation(big_packings):
    asm = big_packings[1152]
    k = dict(k_n=17.5, k_s=8.75, k_ns=1.0, G=0.3)
    perm = np.random.default_rng(7).permutation(asm.n_grains)
    for bc in BCS:
        ref = identify(asm, bc=bc, **k)
        got = identify(permuted(asm, perm), bc=bc, **k)
        for t in TENSORS:
            assert rel(got.tensor(t), ref.tensor(t)) <= 1e-12
        rot = identify(rotated(asm, 0.7), bc=bc, **k)
        for t in ("C_M", "C_m") if bc == "periodic" else TENSORS:
            assert rel(rot.tensor(t), rotate_matrix(ref.tensor(t), t, 0.7)) <= 1e-11, (bc, t)


def _import_file(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def vm_module(tmp_path_factory):
    from grainmech.runtime.cli import main

    out = tmp_path_factory.mktemp("vm_stress")
    assert main(["derive", "--xi", "exp(kappa*cos(2*(t - t0)))", "--name", "vm_stress", "--out", str(out),
                 "--normalize"]) == 0
    return _import_file(out / "vm_stress.py", "_stress_vm")


@pytest.mark.slow
def test_generated_von_mises_module_for_huge_kappa(vm_module):
    kn, ks, kns, l, Np, t0 = 17.5, 8.75, 3.0, 1.3, 0.7, 0.3
    got = vm_module.C_M(kn, ks, kns, l, Np, kappa=1e10, t0=t0)
    lim = delta_limit(t0, kn, ks, kns, 0.0, l, Np)["C_M"]
    assert rel(got, lim) <= 1e-8


@pytest.mark.slow
def test_kappa_sweep_on_generated_von_mises_module(vm_module):
    from scipy.special import ive

    mod = vm_module
    kn, ks, kns, G, l, Np, t0 = 17.5, 8.75, 3.0, 0.4, 1.3, 0.7, 0.3
    lim = delta_limit(t0, kn, ks, kns, G, l, Np)
    N = 2**15           # peak width 1/(2 sqrt 1e4) = 5e-3 >> 2 pi / N = 1.9e-4
    for kappa in np.logspace(-2, 4, 13):
        # reference: trapezoid quadrature of eqs. (29)-(31) with xi = exp(kappa (cos 2(t-t0) - 1))/(2 pi ive(0, kappa))
        xi = lambda tt, kappa=kappa: np.exp(kappa * (np.cos(2 * (tt - t0)) - 1)) / (2 * np.pi * ive(0, kappa))  # noqa
        ref = as_matrices(*quadrature(xi, kn, ks, kns, G, l, Np, N=N))
        got = generated(mod, kn, ks, kns, G, l, Np, kappa=kappa, t0=t0)
        for k in got:
            check_tensor(got[k], f"user module {k} kappa={kappa}")
            assert np.max(np.abs(got[k] - ref[k])) <= 1e-12 * np.max(np.abs(ref[k])), (k, kappa)
            assert np.max(np.abs(got[k] - lim[k])) <= 36 / (8 * kappa) * np.max(np.abs(lim[k])) + 1e-12
