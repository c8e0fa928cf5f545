"""The words of dispersion()'s refusals and error texts that only sphere assemblies (3-D) reach, written out by hand.

The subspace method's refusal for spheres, an assembly of neither dimension (refused by ``bloch_system``, its wave
vectors read as 2-D first), and the inputs the non-finite-result error names for spheres (the twisting stiffness
``G_t`` only when given, the density).  A non-finite omega^2 needs a poisoned eigensolver (a Bloch matrix of a
checked assembly has none), as in test_dispersion.
"""

import re
from types import SimpleNamespace

import numpy as np
import pytest

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics.dispersion import dispersion

KN, KS = 17.5, 8.75
#: the eigensolver of disks only (bloch_subspace.py), refused for spheres before it is reached
DISKS_ONLY_METHOD = "subspace"


def test_the_subspace_refusal_for_spheres_names_the_methods_that_serve_them():
    with pytest.raises(ValueError) as e:
        dispersion(from_spec("sc:1:1:1"), [[0.1, 0.2, 0.3]], k_n=KN, k_s=KS, method=DISKS_ONLY_METHOD)
    assert str(e.value) == ("method='subspace' is for disks (2-D): its folded long waves and their zone reduction are "
                            "built on the disks' two translations and one rotation per grain; for spheres use "
                            "method='dense', 'sparse' or 'auto'")


@pytest.mark.parametrize("k", [[[0.1, 0.2]], [[0.1, 0.2, 0.3]]])
def test_an_assembly_of_another_dimension_is_refused_by_the_bloch_system(k):
    # its wave vectors are read as 2-D (the default), so a 2-D list passes that check and a 3-D one is named
    odd = SimpleNamespace(dim=4, name="tesseract")
    if len(k[0]) == 2:
        msg = r"^Bloch dispersion models disks \(2-D\) and spheres \(3-D\); 'tesseract' is 4-D$"
    else:
        msg = r"^wavevectors are 3-D \(\[m, 3\]\) but the assembly has disks \(2-D"
    with pytest.raises(ValueError, match=msg):
        dispersion(odd, k, k_n=KN, k_s=KS)


def poison(monkeypatch):
    import grainmech.runtime.mechanics.dispersion as dm

    real = dm.dense_eigen

    def poisoned(Kt, nb):
        w, V = real(Kt, nb)
        return np.r_[np.nan, w[1:]], V
    monkeypatch.setattr(dm, "dense_eigen", poisoned)


def test_the_non_finite_error_of_spheres_names_rho_and_the_twisting_stiffness_when_given(monkeypatch):
    from grainmech.errors import NonFiniteResultError

    poison(monkeypatch)
    sc = from_spec("sc:1:1:1")
    k = [[0.1, 0.0, 0.0], [0.5, 0.25, 0.0]]
    with pytest.raises(NonFiniteResultError) as e:
        dispersion(sc, k, k_n=KN, k_s=KS, G=0.3, G_t=0.05, rho=1000.0, n_branches=3)
    inputs = ("assembly='sc 1x1x1', k_n=17.5, k_s=8.75, k_ns=0, G=0.3, rho=1000, wavevectors in [0, 0.5], "
              "G_t=0.05")
    tail = "; a non-finite result is never returned as data"
    assert str(e.value) == "dispersion omega^2 has 2 non-finite entries (nan at [0, 0]) for " + inputs + tail
    with pytest.raises(NonFiniteResultError) as e:
        dispersion(sc, k, k_n=KN, k_s=KS, G=0.3, n_branches=3)       # G_t not given: not named
    assert str(e.value).endswith("for assembly='sc 1x1x1', k_n=17.5, k_s=8.75, k_ns=0, G=0.3, rho=2650, "
                                 "wavevectors in [0, 0.5]" + tail)
    assert not re.search("G_t", str(e.value))


def test_direction_3d_by_hand_and_its_refusals():
    from grainmech.runtime.mechanics.dispersion import direction_3d

    # |k| = 0, 1.5, 3 along (2, -1, 2) / 3: exact in binary but for the thirds (1e-16)
    k = direction_3d([2, -1, 2], 3.0, 3)
    want = np.array([[0.0, 0.0, 0.0], [1.0, -0.5, 1.0], [2.0, -1.0, 2.0]])
    np.testing.assert_allclose(k, want, rtol=1e-15, atol=0)
    assert k.dtype == float
    np.testing.assert_allclose(direction_3d((0, 0, 5), 2.0, 2, k_min=1.0), [[0, 0, 1.0], [0, 0, 2.0]], rtol=1e-15)
    np.testing.assert_array_equal(direction_3d((1, 0, 0), 1.0, 1), [[0.0, 0.0, 0.0]])     # one point: k_min
    for bad in ([1, 0], [np.inf, 0, 1], [0, 0, 0], [[1, 0, 0]]):
        with pytest.raises(ValueError, match=r"^a 3-D direction is a finite nonzero vector of three components, "
                                             rf"got {re.escape(repr(bad))}$"):
            direction_3d(bad, 1.0, 3)
    direction_3d([0.0, 0.0, -1.0], 1.0, 3)                      # a nonzero vector with zeros and no 1
    for k_min, k_max in ((0.5, 0.5), (-0.1, 1.0), (0.0, np.inf), (np.nan, 1.0)):
        with pytest.raises(ValueError, match=rf"^direction needs 0 <= k_min < k_max, got k_min={re.escape(repr(k_min))}"
                                             rf", k_max={re.escape(repr(k_max))}$"):
            direction_3d([1, 0, 0], k_max, 3, k_min=k_min)
    assert direction_3d([1, 0, 0], 1.0, 2, k_min=0.5)[0, 0] == 0.5            # 0 < k_min < 1 accepted
    from grainmech.errors import InputError

    with pytest.raises(InputError, match=r"^n must be a positive integer, got 0$"):
        direction_3d([1, 0, 0], 1.0, 0)
    with pytest.raises(InputError, match=r"^n = 10001 is more than the 10,000 grainmech accepts \(one eigenproblem per "
                                         r"wave vector; 1e4 resolve a branch far below plotting resolution\)$"):
        direction_3d([1, 0, 0], 1.0, 10_001)


def test_wave_vector_checks_name_the_shape_the_count_and_the_entry_out_of_range():
    from grainmech.errors import InputError
    from grainmech.runtime.mechanics.dispersion import MAX_WAVEVECTORS, check_wavevectors

    # no wave vector at all, of three components, on disks: the shape is named, not a dimension mismatch
    with pytest.raises(ValueError, match=r"^wavevectors must have shape \[m, 2\] \(1/mm\), got \[0, 3\]$"):
        check_wavevectors(np.zeros((0, 3)), 2)
    assert MAX_WAVEVECTORS == 100_000
    assert check_wavevectors(np.zeros((MAX_WAVEVECTORS, 3)), 3).shape == (100_000, 3)     # at the bound: accepted
    with pytest.raises(ValueError, match=r"^100001 wave vectors are more than the 100000 of one dispersion call "
                                         r"\(one eigenproblem each\)$"):
        check_wavevectors(np.zeros((MAX_WAVEVECTORS + 1, 3)), 3)
    k = np.zeros((3, 3))
    k[2, 1] = 1e300
    with pytest.raises(InputError, match=r"^wavevectors \(1/mm\) \(wave vector \[2, 1\]\) = 1e\+300 is out of range"):
        check_wavevectors(k, 3)
