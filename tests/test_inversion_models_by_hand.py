"""The per-dimension tables of the inversion (continuum/models.py) by hand: the fabric checks and the
dimension of a fabric.

``as_fabric`` refuses a positive fabric number below ``bounds.MIN_MAGNITUDE`` = 1e-30 and a harmonic above
``bounds.MAX_MAGNITUDE`` = 1e30, naming the entry (the range of runtime/bounds.py); ``as_fabric_3d`` takes
the dict of ``Fabric3D.to_dict()`` with exactly its five keys; ``dim_of_fabric`` is 3 for a ``Fabric3D`` or
its dict (the key ``coeffs_l2``), 2 otherwise.  Every expected value is written out here; no tolerance
(exact words, exact numbers passed through).
"""

import pytest

from grainmech.runtime import bounds
from grainmech.runtime.continuum import models
from grainmech.runtime.mechanics.contacts import Fabric, Fabric3D

HARMONICS = {k: 0.0 for k in ("a2", "b2", "a4", "b4", "a6", "b6")}
FABRIC_2D = {"N_p": 2.0, "l2N_p": 3.0, "l4N_p": 5.0, "harmonics": dict(HARMONICS),
             "harmonics_l2": dict(HARMONICS), "harmonics_l4": dict(HARMONICS)}


def test_fabric_numbers_below_the_smallest_positive_magnitude_are_refused_by_name():
    # 1e-40 > 0 passes the fabric's own positivity test; the range of bounds.py (positive: >= 1e-30) refuses it
    for key in ("N_p", "l2N_p", "l4N_p"):
        with pytest.raises(ValueError) as err:
            models.as_fabric(FABRIC_2D | {key: 1e-40})
        assert err.value.args[0] == f"fabric[{key!r}] = 1e-40 is out of range: it must be {bounds.RANGE_TEXT}"
    # at the bound itself the number is kept as given
    f = models.as_fabric(FABRIC_2D | {"N_p": 1e-30})
    assert (f.N_p, f.l2N_p, f.l4N_p) == (1e-30, 3.0, 5.0)


def test_a_harmonic_beyond_the_largest_magnitude_is_refused_by_name():
    with pytest.raises(ValueError) as err:
        models.as_fabric(FABRIC_2D | {"harmonics_l4": HARMONICS | {"b4": -1e31}})
    assert err.value.args[0] == f"fabric['harmonics_l4']['b4'] = -1e+31 is out of range: it must be {bounds.RANGE_TEXT}"


def test_a_3d_fabric_dict_round_trips_and_its_keys_are_exactly_five():
    f = Fabric3D(N_p=0.75, l2N_p=1.5, l4N_p=4.5, coeffs_l2={"a2_0": 0.25}, coeffs_l4={"a2_2": -0.5})
    g = models.as_fabric_3d(f.to_dict())
    assert isinstance(g, Fabric3D)
    assert (g.N_p, g.l2N_p, g.l4N_p, g.coeffs_l2, g.coeffs_l4) == (0.75, 1.5, 4.5, {"a2_0": 0.25}, {"a2_2": -0.5})
    assert models.as_fabric_3d(f) is f
    d = f.to_dict()
    del d["l4N_p"]
    d["extra"] = 1.0
    with pytest.raises(ValueError) as err:
        models.as_fabric_3d(d)
    assert err.value.args[0] == ("a 3-D fabric dict has exactly the keys ['N_p', 'coeffs_l2', 'coeffs_l4', 'l2N_p', "
                                 "'l4N_p'], got ['N_p', 'coeffs_l2', 'coeffs_l4', 'extra', 'l2N_p']")


def test_the_dimension_of_a_fabric_is_3_for_a_fabric3d_or_its_dict_and_2_otherwise():
    f3 = Fabric3D(N_p=1.0, l2N_p=1.0, l4N_p=1.0)
    assert models.dim_of_fabric(f3) == 3
    assert models.dim_of_fabric(f3.to_dict()) == 3
    assert models.dim_of_fabric({"coeffs_l2": {}}) == 3
    assert models.dim_of_fabric(models.as_fabric(FABRIC_2D)) == 2
    assert isinstance(models.as_fabric(FABRIC_2D), Fabric)
    assert models.dim_of_fabric(FABRIC_2D) == 2
    assert models.dim_of_fabric(None) == 2
