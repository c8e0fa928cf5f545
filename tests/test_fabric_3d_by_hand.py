"""The fabric of a 3-D assembly (contacts.Fabric3D, fabric_from_branches) by hand, and its refusals.

Three branches along the axes, ``l = (2, 0, 0), (0, 1, 0), (0, 0, 1)`` in a volume 4: ``N_p = 3/4``,
``l2N_p = (4 + 1 + 1)/4``, ``l4N_p = (16 + 1 + 1)/4``.  The harmonics of the conventions (real,
4 pi-normalised, no Condon-Shortley phase): ``Y_20 = sqrt 5 P_2(cos theta)``, ``P_2(x) = (3x^2 - 1)/2``
(-1/2 on the equator, 1 at the pole); ``Y_22 = sqrt(5/12) 3 sin^2 theta cos 2 phi`` (3 sqrt(5/12)
along x, -3 sqrt(5/12) along y, 0 along z); ``a_lm = sum w Y_lm / sum w`` with ``w = |l|^2`` or
``|l|^4``.  Tolerance 1e-14 relative: a few roundings of O(1) numbers.
"""

import math

import numpy as np
import pytest

from grainmech.runtime.continuum import models
from grainmech.runtime.mechanics.contacts import Fabric3D, fabric_from_branches

L = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def test_fabric_of_three_axis_branches():
    f = fabric_from_branches(L, 4.0)
    assert (f.N_p, f.l2N_p, f.l4N_p) == (0.75, 1.5, 4.5)
    s = math.sqrt(5 / 12)
    for coeffs, w in ((f.coeffs_l2, [4.0, 1.0, 1.0]), (f.coeffs_l4, [16.0, 1.0, 1.0])):
        W = sum(w)
        assert coeffs["a2_0"] == pytest.approx(math.sqrt(5) * (-(w[0] + w[1]) / 2 + w[2]) / W, rel=1e-14)
        assert coeffs["a2_2"] == pytest.approx(3 * s * (w[0] - w[1]) / W, rel=1e-14)
        for name in ("a2_m2", "a2_m1", "a2_1"):                  # sin 2 phi, and the products with cos theta
            assert abs(coeffs[name]) < 1e-15
    # the sign of a branch vector does not matter (even harmonics)
    g = fabric_from_branches(L * [[-1.0], [1.0], [-1.0]], 4.0)
    for k, v in f.coeffs_l2.items():
        assert g.coeffs_l2[k] == pytest.approx(v, abs=1e-15)
    # a single contact is a fabric too
    one = fabric_from_branches(L[:1], 2.0)
    assert (one.N_p, one.l2N_p, one.l4N_p) == (0.5, 2.0, 8.0)
    d = f.to_dict()
    assert set(d) == {"N_p", "l2N_p", "l4N_p", "coeffs_l2", "coeffs_l4"}
    assert (d["N_p"], d["l2N_p"], d["l4N_p"]) == (0.75, 1.5, 4.5)
    assert d["coeffs_l2"] == f.coeffs_l2 and d["coeffs_l4"] == f.coeffs_l4


@pytest.mark.parametrize("branches,volume,text", [
    (np.ones((2, 2)), 1.0, "branches must be a non-empty [n, 3] array, got shape (2, 2)"),
    (np.ones(3), 1.0, "branches must be a non-empty [n, 3] array, got shape (3,)"),
    (np.ones((0, 3)), 1.0, "branches must be a non-empty [n, 3] array, got shape (0, 3)"),
    (np.array([[1.0, np.nan, 0.0]]), 1.0, "branches has non-finite entries"),
    (L, 0.0, "volume must be positive and finite, got 0.0"),
    (L, -1.0, "volume must be positive and finite, got -1.0"),
    (L, math.inf, "volume must be positive and finite, got inf"),
    (np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), 1.0, "branch vector 1 has zero length"),
])
def test_fabric_from_branches_refusals(branches, volume, text):
    with pytest.raises(ValueError) as err:
        fabric_from_branches(branches, volume)
    assert err.value.args[0] == text


@pytest.mark.parametrize("kw,text", [
    (dict(N_p=0.0), "Fabric3D.N_p must be positive and finite, got 0.0"),
    (dict(l2N_p=-1.0), "Fabric3D.l2N_p must be positive and finite, got -1.0"),
    (dict(l4N_p=math.nan), "Fabric3D.l4N_p must be positive and finite, got nan"),
    (dict(coeffs_l2={"a2_0": 0.1, "a3_9": 1.0}),
     "Fabric3D.coeffs_l2: unknown coefficients ['a3_9'] (expected names like a2_m1)"),
    (dict(coeffs_l4={"a2_0": math.inf}), "Fabric3D.coeffs_l4 has non-finite coefficients"),
])
def test_fabric3d_refusals(kw, text):
    args = dict(N_p=1.0, l2N_p=1.0, l4N_p=1.0) | kw
    with pytest.raises(ValueError) as err:
        Fabric3D(**args)
    assert err.value.args[0] == text
    with pytest.raises(ValueError) as err:
        models.as_fabric_3d(1.0)
    assert err.value.args[0] == "fabric must be a Fabric3D, got float"


def test_an_undetermined_constant_does_not_stop_the_others_being_judged():
    # NaN (undetermined) is skipped, the next constant still judged
    assert models.inadmissible_3d({"K_n^g": math.nan, "K_s^g": -1.0, "G": -2.0}) == [
        "K_s^g = -1 breaks K_s >= 0", "G = -2 breaks G >= 0"]
