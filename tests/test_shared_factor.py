"""One factorisation of the periodic K_ff per Bloch system: the periodic C^M, the long waves, the Cosserat
condensation and the folded-wave subspace share it (runtime/mechanics/dispersion.py, BlochSystem.factor_cache)."""

import numpy as np
import pytest

from grainmech.runtime.assembly import Assembly
from grainmech.runtime.assembly.spec import from_spec
from grainmech.runtime.mechanics.dispersion import bloch_system
from grainmech.runtime.mechanics.identify import identify, periodic_C_M
from grainmech.runtime.mechanics.longwave import long_wave

KW = dict(k_n=17.5, k_s=8.75)


@pytest.mark.parametrize("spec", ["B", "tridisperse:288:3", "fcc:1:1:1"])
def test_periodic_C_M_of_a_bloch_system_is_identifys(spec):
    a = from_spec(spec)
    bs = bloch_system(a, **KW)
    # the same system (build_system of the same contacts and constants), the same condensation and factor type:
    # equal to round-off (1e-13 of the largest entry leaves room for a different summation order, none expected)
    want = identify(a, bc="periodic", tensors=("C_M",), **KW).C_M
    np.testing.assert_allclose(periodic_C_M(bs), want, rtol=0, atol=1e-13 * np.max(np.abs(want)))


def test_the_long_waves_and_the_cosserat_condensation_reuse_the_factor_of_C_M():
    from grainmech.runtime.mechanics.cosserat import condense

    bs = bloch_system(from_spec("B"), k_n=17.5, k_s=8.75, G=1.0)
    periodic_C_M(bs)
    cache = bs.factor_cache("auto")
    assert len(cache.factors) == 1
    lw = long_wave(None, bloch=bs, k_n=17.5, k_s=8.75, G=1.0)
    assert lw.diagnostics["factor_reused"] is True
    condense(bs)
    assert len(cache.factors) == 1                      # no second factorisation of the same partition
    # a fresh system factors on its own and says so
    fresh = long_wave(from_spec("B"), k_n=17.5, k_s=8.75, G=1.0)
    assert fresh.diagnostics["factor_reused"] is False
    n = np.linspace(0, np.pi, 7)
    for a, b in zip(fresh.coefficients(n), lw.coefficients(n)):
        # the same factor type and solves, in one process: equal but for a threaded BLAS's summation order
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.max(np.abs(b)))


def test_a_cell_whose_network_does_not_span_it_is_refused():
    from grainmech.runtime.mechanics.factor import FloppyModeError

    row = Assembly(centres=np.c_[np.arange(4) + 0.5, np.full(4, 1.5)], radii=np.full(4, 0.5),
                   cell=np.diag([4.0, 3.0]), name="row")
    with pytest.raises(FloppyModeError, match=r"spans the periodic cell in 1 direction\(s\), not 2"):
        periodic_C_M(bloch_system(row, **KW))
