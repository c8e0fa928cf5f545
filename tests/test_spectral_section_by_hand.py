"""``[ensemble.spectral]`` validated per dimension (runtime/ensembles/spectral_section.py): the refusals of a
direction of the other dimension and of a bad vector word for word, the nearest key suggested down to a ratio of
0.5, and the defaults and values of spheres written out by hand."""

import math
from pathlib import Path

import pytest

from grainmech.errors import InputError
from grainmech.runtime.ensembles.spectral_section import spectral_config

P = Path("d/e.toml")
SPHERE_POLS = ["longitudinal", "transverse1", "transverse2"]


def _refusal(t, dim):
    with pytest.raises(InputError) as e:
        spectral_config(P, t, dim)
    return str(e.value)


def test_a_vector_on_disks_and_an_angle_on_spheres_are_refused_word_for_word():
    assert _refusal({"k": [1.0], "direction": [1.0, 0.0, 0.0]}, 2) == (
        "e.toml: [ensemble] spectral 'direction': [1.0, 0.0, 0.0] is a vector, the direction of spheres (3-D); this "
        "scene's assembly is of disks: give an angle in degrees from x1")
    assert _refusal({"k": [1.0], "direction": 30}, 3) == (
        "e.toml: [ensemble] spectral 'direction': 30 is an angle, the direction of disks (2-D); this scene's "
        "assembly is of spheres: give a vector of three numbers, e.g. [1, 0, 0]")


@pytest.mark.parametrize("v", [[0.0, 0.0, 0.0], [0, 0, 0], [1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.0, 0.0, True],
                               [1.0, "0", 0.0], [1.0, 0.0, math.inf], [math.nan, 1.0, 0.0], "x", None])
def test_a_sphere_direction_must_be_three_finite_numbers_not_all_zero(v):
    assert _refusal({"k": [1.0], "direction": v}, 3) == (
        f"e.toml: [ensemble] spectral 'direction': expected a nonzero vector of three finite numbers, got {v!r}")


def test_sphere_directions_are_kept_as_given_as_floats_with_every_polarisation_by_default():
    # no normalisation: the member takes the direction of the vector; any entry may be zero, none need be 0 or 1
    for v in ([1, 1, 1], [0.0, 0.0, 2.5], [-3, 0, 0], [1.0, 0.0, 0.0], [2, -1, 0.5]):
        got = spectral_config(P, {"k": [40.0], "direction": v}, 3)
        assert got == {"k": [40.0], "direction": [float(x) for x in v], "steps": 1000, "polarisations": SPHERE_POLS}
        assert all(type(x) is float for x in got["direction"])
    assert spectral_config(P, {"k": [40]}, 3) == {"k": [40.0], "direction": [1.0, 0.0, 0.0], "steps": 1000,
                                                   "polarisations": SPHERE_POLS}
    got = spectral_config(P, {"k": [1, 2.5], "direction": [0, 1, 0], "steps": 2, "polarisations": ["transverse2"]}, 3)
    assert got == {"k": [1.0, 2.5], "direction": [0.0, 1.0, 0.0], "steps": 2, "polarisations": ["transverse2"]}


def test_the_nearest_key_is_suggested_from_a_similarity_of_one_half():
    # difflib's ratio 2 M / T: 'direcxxxxx' and 'direction' share 'direc' (M = 5, T = 19: 0.526, above 0.5 and
    # below difflib's default cutoff 0.6); 'stexxxx' and 'steps' share 'ste' (M = 3, T = 12: 0.5 exactly);
    # 'dirxxx' and 'direction' share 'dir' (M = 3, T = 15: 0.4), no suggestion
    for word, hint in (("direcxxxxx", "did you mean 'direction'? "), ("stexxxx", "did you mean 'steps'? "),
                       ("dirxxx", "")):
        assert _refusal({"k": [1.0], word: 1}, 2) == (
            f"e.toml: [ensemble] spectral {word!r}: unknown key; {hint}valid keys: k, direction, steps, polarisations")
