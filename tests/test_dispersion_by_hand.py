"""The Bloch system of dispersion.py written out by hand on the smallest cells, and the mode shares of hand-made modes.

Cells:

* ``chain``: two disks of radii R0 = 0.4 and R1 = 0.6 mm at x = 0.5 and 1.5 mm in a 2 x 10 mm cell, so each
  touches the other across the cell's middle and across its edge: two contacts, both with ``n = +-e1``,
  ``|l| = 1`` mm.  With the phase ``p = exp(i k1)`` on each contact's ``b`` end (``K(k)`` does not depend on
  which end is ``a``: swapping them multiplies a contact's rows by a unit phase) the contacts' rows over
  ``(u1_0, u2_0, w_0, u1_1, u2_1, w_1)`` are ``n = (-1, 0, 0, p, 0, 0)``, ``t = (0, -1, -R0, 0, p, -R1 p)``,
  ``theta = (0, 0, -1, 0, 0, p)`` and ``(p, 0, 0, -1, 0, 0)``, ``(0, p, -R0 p, 0, -1, -R1)``,
  ``(0, 0, p, 0, 0, -1)``; summed with ``D = [[K_n, K_ns, 0], [K_ns, K_s, 0], [0, 0, G]]`` they give the
  entries of :func:`chain_K` (``c = cos k1``, ``s = sin k1``; ``k2`` does not enter).
* ``sc``: one sphere (R = 0.5 mm) in the unit cube touching its own images along the three axes: with
  ``delta = (p - 1) u - R (1 + p) w x n`` and ``theta = (p - 1) w`` per axis ``n = e_j`` (``p = exp(i k_j)``),
  ``|p - 1|^2 = 2 (1 - c_j)``, ``|1 + p|^2 = 2 (1 + c_j)`` and ``conj(p - 1)(1 + p) = -2 i s_j`` give
  :func:`sc_K`.

Masses by hand: a disk ``m = rho 1e-15 pi R^2`` (1 mm thick), ``I = m R^2 / 2``; a sphere ``m = rho 1e-15 4/3 pi
R^3``, ``I = 2/5 m R^2``.  Tolerances: the entries are sums of a few products of numbers of order 1 to 40, so
1e-14 of the largest entry is round-off (a few ulps) and far below any changed term (1e-2 and more).
"""

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly, from_spec
from grainmech.runtime.mechanics.dispersion import (Dispersion, bloch_system, dispersion, micro_inertia, mode_shares,
                                                    shares_doc)

KN, KS, KNS, G, GT = 17.5, 8.75, 2.0, 0.3, 0.05
R0, R1 = 0.4, 0.6
RHO = 1000.0


def chain():
    return Assembly(centres=np.array([[0.5, 5.0], [1.5, 5.0]]), radii=np.array([R0, R1]), cell=np.diag([2.0, 10.0]),
                    name="chain")


def chain_K(k1, kn=KN, ks=KS, kns=KNS, g=G):
    c, s = np.cos(k1), np.sin(k1)
    i = 1j
    return np.array([
        [2 * kn, 2 * kns, 0, -2 * kn * c, -2 * kns * c, 2 * i * R1 * s * kns],
        [2 * kns, 2 * ks, 0, -2 * kns * c, -2 * ks * c, 2 * i * R1 * s * ks],
        [0, 0, 2 * ks * R0**2 + 2 * g, -2 * i * R0 * s * kns, -2 * i * R0 * s * ks, 2 * R0 * R1 * c * ks - 2 * g * c],
        [-2 * kn * c, -2 * kns * c, 2 * i * R0 * s * kns, 2 * kn, 2 * kns, 0],
        [-2 * kns * c, -2 * ks * c, 2 * i * R0 * s * ks, 2 * kns, 2 * ks, 0],
        [-2 * i * R1 * s * kns, -2 * i * R1 * s * ks, 2 * R0 * R1 * c * ks - 2 * g * c, 0, 0, 2 * ks * R1**2 + 2 * g]])


def sc_K(k, kn=KN, ks=KS, g=G, gt=GT, R=0.5):
    c, s = np.cos(k), np.sin(k)
    K = np.zeros((6, 6), dtype=complex)
    for j in range(3):
        others = [q for q in range(3) if q != j]
        K[j, j] = 2 * kn * (1 - c[j]) + sum(2 * ks * (1 - c[q]) for q in others)
        K[3 + j, 3 + j] = 2 * gt * (1 - c[j]) + sum(2 * ks * R**2 * (1 + c[q]) + 2 * g * (1 - c[q]) for q in others)
    # K_uw = K_wu = 2 i R K_s S with S = [[0, s3, -s2], [-s3, 0, s1], [s2, -s1, 0]]
    S = np.array([[0, s[2], -s[1]], [-s[2], 0, s[0]], [s[1], -s[0], 0]])
    K[:3, 3:] = K[3:, :3] = 2j * R * ks * S
    return K


def disk_mass(R):
    m = RHO * 1e-15 * np.pi * R**2
    return m, m * R**2 / 2


def test_the_chain_bloch_matrix_and_its_inertia_by_hand():
    bs = bloch_system(chain(), k_n=KN, k_s=KS, k_ns=KNS, G=G, rho=RHO)
    for k in ([0.7, -0.4], [-2.9, 3.3], [0.0, 0.0], [np.pi, 1.0]):
        want = chain_K(k[0])
        got = bs.K(np.array(k)).toarray()
        assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))
    m0, I0 = disk_mass(R0)
    m1, I1 = disk_mass(R1)
    np.testing.assert_allclose(bs.mass, [m0, m0, I0, m1, m1, I1], rtol=1e-15)
    assert bs.kind.tolist() == [0, 1, 2, 0, 1, 2] and bs.system.dofs.tolist() == [0, 1, 2, 3, 4, 5]
    assert bs.rotation.tolist() == [False, False, True, False, False, True]
    assert (bs.dim, bs.n_dofs, bs.n_acoustic, bs.rho) == (2, 6, 2, RHO)
    assert bs.volume == pytest.approx(20.0, rel=1e-15) and bs.cell.tolist() == [[2.0, 0.0], [0.0, 10.0]]
    assert sorted(np.abs(bs.l[:, 0]).tolist()) == [1.0, 1.0] and not np.any(bs.l[:, 1])
    # rho_bar: the two disks' mass over the 20 mm^3 of the cell (x 1e15 for kg/m^3)
    assert bs.mean_density == pytest.approx((m0 + m1) / 20.0, rel=1e-14)
    # the micro-inertia per unit mass: sum m R^2 / 4 over sum m
    assert micro_inertia(bs) == pytest.approx((m0 * R0**2 + m1 * R1**2) / 4 / (m0 + m1), rel=1e-14)


def test_the_chain_without_rotational_stiffness_drops_the_rotations():
    bs = bloch_system(chain(), k_n=KN, k_s=0.0, rho=RHO)
    K = chain_K(1.1, ks=0.0, kns=0.0, g=0.0)[np.ix_([0, 1, 3, 4], [0, 1, 3, 4])]
    assert np.max(np.abs(bs.K(np.array([1.1, 0.2])).toarray() - K)) <= 1e-14 * np.max(np.abs(K))
    assert bs.kind.tolist() == [0, 1, 0, 1] and bs.system.dofs.tolist() == [0, 1, 3, 4]
    assert not bs.rotation.any() and bs.n_acoustic == 2
    # K_s = 0 but G > 0: rotations kept, and the uniform rotation is free: a third acoustic branch
    assert bloch_system(chain(), k_n=KN, k_s=0.0, G=G, rho=RHO).n_acoustic == 3


def test_the_chain_spectrum_is_that_of_the_hand_matrix():
    k = np.array([[0.7, -0.4], [2.0, 0.0]])
    res = dispersion(chain(), k, k_n=KN, k_s=KS, k_ns=KNS, G=G, rho=RHO, n_branches=6)
    m0, I0 = disk_mass(R0)
    m1, I1 = disk_mass(R1)
    s = 1 / np.sqrt([m0, m0, I0, m1, m1, I1])
    for kv, w in zip(k, res.omega):
        lam = np.linalg.eigvalsh(s[:, None] * chain_K(kv[0]) * s[None, :])
        # two eigensolvers on a matrix of norm ~1e15: 1e-12 of the largest eigenvalue
        np.testing.assert_allclose(w**2, lam, rtol=0, atol=1e-12 * lam.max())


def test_a_simple_cubic_sphere_bloch_matrix_and_its_inertia_by_hand():
    bs = bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS, G=G, G_t=GT, rho=RHO)
    for k in ([0.7, -0.4, 1.9], [3.0, 0.1, -2.2], [0.0, 0.0, 0.0]):
        want = sc_K(np.array(k))
        got = bs.K(np.array(k)).toarray()
        assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))
    m = RHO * 1e-15 * 4 / 3 * np.pi * 0.5**3
    np.testing.assert_allclose(bs.mass, [m] * 3 + [0.4 * m * 0.25] * 3, rtol=1e-15)
    assert bs.kind.tolist() == [0, 1, 2, 3, 4, 5] and bs.rotation.tolist() == [False] * 3 + [True] * 3
    assert (bs.dim, bs.n_dofs, bs.n_acoustic, bs.volume) == (3, 6, 3, 1.0)
    assert bs.mean_density == pytest.approx(m, rel=1e-15)
    # G_t not given: the twist takes G
    want = sc_K(np.array([0.7, -0.4, 1.9]), gt=G)
    got = bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS, G=G, rho=RHO).K(np.array([0.7, -0.4, 1.9])).toarray()
    assert np.max(np.abs(got - want)) <= 1e-14 * np.max(np.abs(want))
    # K_s = 0 with G > 0: the three uniform rotations are free, six acoustic branches
    assert bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=0.0, G=G, rho=RHO).n_acoustic == 6


def test_the_bloch_systems_refusals_have_exact_words():
    with pytest.raises(ValueError) as e:
        bloch_system(chain(), k_n=KN, k_s=KS, G_t=0.1)
    assert str(e.value) == ("G_t (twisting stiffness about the normal) exists for spheres only; 'chain' is 2-D")
    for rho, words in ((True, "rho must be a grain density in kg/m^3, got True"),
                       ("dense", "rho must be a grain density in kg/m^3, got 'dense'"),
                       (None, "rho must be a grain density in kg/m^3, got None"),
                       (0.0, "rho must be a positive finite grain density in kg/m^3, got 0.0"),
                       (-1.0, "rho must be a positive finite grain density in kg/m^3, got -1.0"),
                       (float("inf"), "rho must be a positive finite grain density in kg/m^3, got inf")):
        with pytest.raises(ValueError) as e:
            bloch_system(chain(), k_n=KN, k_s=KS, rho=rho)
        assert str(e.value) == words
    assert bloch_system(chain(), k_n=KN, k_s=KS, rho="2650").rho == 2650.0       # a number written as text
    apart = Assembly(centres=np.array([[0.5, 5.0], [1.5, 5.0]]), radii=np.array([0.3, 0.3]),
                     cell=np.diag([2.0, 10.0]), name="apart")
    with pytest.raises(ValueError) as e:
        bloch_system(apart, k_n=KN, k_s=KS)
    assert str(e.value) == "assembly 'apart' has no contacts: no wave propagates"


def chain_system():
    return bloch_system(chain(), k_n=KN, k_s=KS, k_ns=KNS, G=G, rho=RHO)


def test_shares_of_hand_made_disk_modes():
    bs = chain_system()
    m0, I0 = disk_mass(R0)
    m1, I1 = disk_mass(R1)
    # columns: u1_0 = 1; (u1_0, u2_1, w_0) = (1j, 2, 3); (w_1) = 1 only
    U = np.zeros((6, 3), dtype=complex)
    U[0, 0] = 1.0
    U[0, 1], U[4, 1], U[2, 1] = 1j, 2.0, 3.0
    U[5, 2] = 1.0
    k = np.array([0.6, 0.8]) * 2.5                          # n = (0.6, 0.8)
    # mode 2: L = m0 |0.6 i|^2 + m1 |0.8 * 2|^2, T = m0 |-0.8 i|^2 + m1 |0.6 * 2|^2, R = 9 I0
    tot = m0 + 4 * m1 + 9 * I0
    want = np.array([[0.36, 0.64, 0.0],
                     [(0.36 * m0 + 2.56 * m1) / tot, (0.64 * m0 + 1.44 * m1) / tot, 9 * I0 / tot],
                     [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(mode_shares(bs, U, k), want, rtol=1e-14, atol=1e-16)
    # at k = 0 the directions are undefined (NaN), the rotational share is not
    at0 = mode_shares(bs, U, np.zeros(2))
    assert np.all(np.isnan(at0[:, :2]))
    np.testing.assert_allclose(at0[:, 2], want[:, 2], rtol=1e-14, atol=1e-16)


def test_shares_of_hand_made_sphere_modes():
    bs = bloch_system(from_spec("sc:1:1:1"), k_n=KN, k_s=KS, G=G, rho=RHO)
    m = bs.mass[0]
    inertia = 0.1 * m                                        # 2/5 m R^2 at R = 0.5
    # u = (1, 2i, 0), w = (0, 0, 1); n = (0, 0.6, 0.8): n.u = 1.2 i, |u|^2 = 5
    U = np.array([[1.0], [2j], [0.0], [0.0], [0.0], [1.0]])
    tot = 5 * m + inertia
    want = [[1.44 * m / tot, (5 - 1.44) * m / tot, inertia / tot]]
    np.testing.assert_allclose(mode_shares(bs, U, np.array([0.0, 1.2, 1.6])), want, rtol=1e-14)
    # the transverse share is that of both directions across k: a mode along e1 is transverse to (0, 0.6, 0.8);
    # a rotation about e1 (the first rotation row) is rotational only
    np.testing.assert_allclose(mode_shares(bs, np.eye(6)[:, [0, 3]], np.array([0.0, 0.6, 0.8])),
                               [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], rtol=0, atol=1e-16)


def test_shares_doc_writes_the_undefined_directions_as_null_with_the_reason():
    vals = np.array([[[np.nan, np.nan, 0.25], [np.nan, np.nan, 0.0]],
                     [[0.5, 0.125, 0.375], [1.0, 0.0, 0.0]]])
    doc = shares_doc(vals)
    assert doc == {"order": ["longitudinal", "transverse", "rotational"],
                   "values": [[[None, None, 0.25], [None, None, 0.0]], [[0.5, 0.125, 0.375], [1.0, 0.0, 0.0]]],
                   "null": ("at k = 0 a mode has no propagation direction, so its longitudinal and transverse shares "
                            "are undefined (null); the rotational share is defined")}
    assert all(type(x) is float for row in doc["values"][1] for x in row)
    # no NaN: no null reason; a [n, 3] table stays one list of rows
    assert shares_doc(vals[1:]) == {"order": ["longitudinal", "transverse", "rotational"],
                                    "values": [[[0.5, 0.125, 0.375], [1.0, 0.0, 0.0]]]}
    assert shares_doc(vals[1]) == {"order": ["longitudinal", "transverse", "rotational"],
                                   "values": [[0.5, 0.125, 0.375], [1.0, 0.0, 0.0]]}
    assert shares_doc(np.array([[0.5, 0.25, 0.25]], dtype=np.float32))["values"] == [[0.5, 0.25, 0.25]]


@pytest.mark.parametrize("bad", [(0, 0, 2), (1, 1, 0), (0, 1, 1)])
def test_shares_doc_refuses_any_other_non_finite_share(bad):
    from grainmech.errors import NonFiniteResultError

    vals = np.full((2, 2, 3), 0.25)
    vals[bad] = np.nan if bad[2] == 2 else np.inf
    with pytest.raises(NonFiniteResultError) as e:
        shares_doc(vals)
    assert str(e.value) == ("dispersion shares hold non-finite values other than the undefined directions at k = 0")


def test_to_dict_by_hand():
    d = Dispersion(wavevectors=np.array([[0.0, 0.0], [0.5, 0.0]]), omega=np.array([[0.0, 1.5], [2.0, 3.0]]),
                   shares=np.array([[[np.nan, np.nan, 0.0], [np.nan, np.nan, 1.0]],
                                    [[1.0, 0.0, 0.0], [0.0, 0.25, 0.75]]]),
                   labels=("acoustic", "optical"), modes=None, dofs=np.arange(3), diagnostics={"n_dofs": 3})
    doc = d.to_dict()
    assert doc == {"units": {"wavevectors": "1/mm", "omega": "rad/s"},
                   "wavevectors": [[0.0, 0.0], [0.5, 0.0]], "omega": [[0.0, 1.5], [2.0, 3.0]],
                   "shares": shares_doc(d.shares), "labels": ["acoustic", "optical"], "diagnostics": {"n_dofs": 3}}
    assert doc["shares"]["values"][1] == [[1.0, 0.0, 0.0], [0.0, 0.25, 0.75]] and "null" in doc["shares"]


def test_a_density_outside_the_range_of_the_bounds_is_refused_naming_rho_and_its_unit():
    tail = ("is out of range: it must be of magnitude at most 1e+30 (and, if positive, at least 1e-30), so that the "
            "products of up to ten inputs the model forms stay within float64's range (1e+-300)")
    for rho in (1e31, 1e-31):          # 1e-31 is refused only as a positive quantity below the range's floor
        with pytest.raises(ValueError) as e:
            bloch_system(chain(), k_n=KN, k_s=KS, rho=rho)
        assert str(e.value) == f"rho = {rho!r} kg/m^3 " + tail


def test_the_wave_vector_counts_of_a_direction_and_a_path_are_bounded_in_words():
    from grainmech.runtime.mechanics.dispersion import direction, path

    why = "(one eigenproblem per wave vector; 1e4 resolve a branch far below plotting resolution)"
    with pytest.raises(ValueError) as e:
        direction(30.0, 1.0, 10_001)
    assert str(e.value) == "n = 10001 is more than the 10,000 grainmech accepts " + why
    with pytest.raises(ValueError) as e:
        path([[0.0, 0.0], [1.0, 1.0]], 10_001)
    assert str(e.value) == "n_per_segment = 10001 is more than the 10,000 grainmech accepts " + why
    assert direction(30.0, 1.0, 10_000).shape == (10_000, 2)
    assert path([[0.0, 0.0], [1.0, 1.0]], 10_000).shape == (10_001, 2)


def test_an_object_without_a_name_is_refused_as_the_assembly():
    from types import SimpleNamespace

    with pytest.raises(ValueError) as e:
        bloch_system(SimpleNamespace(dim=4), k_n=KN, k_s=KS)
    assert str(e.value) == "Bloch dispersion models disks (2-D) and spheres (3-D); 'the assembly' is 4-D"
    with pytest.raises(ValueError) as e:
        bloch_system(SimpleNamespace(), k_n=KN, k_s=KS, G_t=0.1)       # no dim: disks
    assert str(e.value) == "G_t (twisting stiffness about the normal) exists for spheres only; 'the assembly' is 2-D"
    apart = SimpleNamespace(centres=np.array([[0.5, 5.0], [1.5, 5.0]]), radii=np.array([0.3, 0.3]),
                            cell=np.diag([2.0, 10.0]))
    with pytest.raises(ValueError) as e:
        bloch_system(apart, k_n=KN, k_s=KS)
    assert str(e.value) == "assembly '' has no contacts: no wave propagates"


def test_the_factor_cache_is_made_once_per_solver_and_auto_by_default():
    bs = chain_system()
    cache = bs.factor_cache()
    assert cache is bs.factor_cache("auto") and cache is bs.factor_cache()
    assert bs.factor_cache("splu") is not cache and bs.factor_cache("splu") is bs.factor_cache("splu")
