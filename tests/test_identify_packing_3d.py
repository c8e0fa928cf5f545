"""identify on a jammed sphere packing (issue: 'Packings: C^M symmetric and positive definite, the rotation
average isotropic within the sampling error, energy method equal to condensation')."""

import numpy as np
import pytest

from grainmech.runtime.continuum import averaging
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.packing import spheres

K = dict(k_n=17.5, k_s=8.75, G=0.3, G_t=0.1)


@pytest.fixture(scope="module")
def packing():
    # 200 spheres of the Section 4.2 sizes, compressed to a mean overlap of 1e-2 (z well above isostatic)
    return spheres(200, 1, overlap=1e-2)


@pytest.fixture(scope="module")
def periodic(packing):
    return {m: identify(packing, **K, bc="periodic", method=m) for m in ("condensation", "energy")}


def test_packing_C_M_is_symmetric_positive_definite_and_below_the_voigt_bound(packing, periodic):
    C = periodic["condensation"].C_M
    assert C.shape == (6, 6)
    np.testing.assert_array_equal(C, C.T)
    assert np.linalg.eigvalsh(C).min() > 1e-3 * np.linalg.eigvalsh(C).max()
    # relaxing the fluctuations can only lower the energy: C_affine - C_periodic is positive semi-definite
    C_aff = identify(packing, **K, bc="affine", tensors=("C_M",)).C_M
    assert np.linalg.eigvalsh(C_aff - C).min() > -1e-10 * np.abs(C_aff).max()
    assert np.linalg.eigvalsh(C_aff - C).max() > 1e-3 * np.abs(C_aff).max()   # and it does relax


def test_packing_energy_method_equals_condensation(periodic):
    a, b = periodic["condensation"], periodic["energy"]
    for t in ("C_M", "C_m", "A"):
        x, y = getattr(a, t), getattr(b, t)
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-9 * np.abs(x).max(), err_msg=t)


def test_packing_C_M_is_isotropic_within_the_sampling_error(periodic):
    # A random packing is isotropic only statistically: the departure of C^M from its SO(3) average is a
    # fluctuation of the contact fabric, of relative size ~ 1/sqrt(number of contacts); allow 3 of those.
    r = periodic["condensation"]
    C = r.C_M
    iso = averaging.vrh(C, "C_M").voigt    # the exact rotation average (the isotropic projection)
    dev = np.linalg.norm(C - iso) / np.linalg.norm(iso)
    nc = r.diagnostics["n_contacts"]
    assert 0 < dev < 3.0 / np.sqrt(nc)
