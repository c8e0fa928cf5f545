"""A member's quantities (runtime/ensembles/stats.py, ``quantities``) from hand-made payloads: the long waves of
disks (angles) beside those of spheres (vectors), and the spectral functions of ``[ensemble.spectral]`` with every
field a member may record, written out name by name."""

from grainmech.runtime.ensembles.stats import quantities


def test_disk_long_waves_are_named_by_their_angles():
    q = quantities({"dispersion": {"long_wave": {"directions_deg": [0.0, 22.5], "c": [[1.5, 4], [1.25, 4.5]],
                                                 "d": [[-0.5, -2.0], [-0.25, -2.5]]}}})
    assert q == {"long_wave:c_0deg_1": 1.5, "long_wave:c_0deg_2": 4.0, "long_wave:c_22.5deg_1": 1.25,
                 "long_wave:c_22.5deg_2": 4.5, "long_wave:d_0deg_1": -0.5, "long_wave:d_0deg_2": -2.0,
                 "long_wave:d_22.5deg_1": -0.25, "long_wave:d_22.5deg_2": -2.5}
    assert all(type(v) is float for v in q.values())
    # a record with both keys is a disk record: its angles name the quantities
    both = quantities({"dispersion": {"long_wave": {"directions_deg": [90.0], "directions": [[0.0, 1.0]],
                                                    "c": [[1.0, 2.0]], "d": [[3.0, 4.0]]}}})
    assert sorted(both) == ["long_wave:c_90deg_1", "long_wave:c_90deg_2", "long_wave:d_90deg_1", "long_wave:d_90deg_2"]
    assert quantities({"dispersion": None}) == {} and quantities({"dispersion": {"long_wave": None}}) == {}


def test_spectral_quantities_name_the_field_the_polarisation_and_the_requested_wave_number():
    rows = [{"k_requested": 8, "k": 7.9,
             "polarisations": {"longitudinal": {"omega": 5e5, "omega_error": 10, "gamma": 2e3, "gamma_error": 3.0,
                                                "mode_spacing": 1e3, "weight": 0.9},
                               "transverse": {"omega": 3e5, "gamma": 4e3}}},
            {"k_requested": 0.5, "k": 0.52, "polarisations": {"transverse1": {"mode_spacing": 7.0}}}]
    q = quantities({"spectral": {"wavevectors": rows}})
    assert q == {"spectral:k_longitudinal_k8": 7.9, "spectral:omega_longitudinal_k8": 5e5,
                 "spectral:omega_error_longitudinal_k8": 10.0, "spectral:gamma_longitudinal_k8": 2e3,
                 "spectral:gamma_error_longitudinal_k8": 3.0, "spectral:mode_spacing_longitudinal_k8": 1e3,
                 "spectral:k_transverse_k8": 7.9, "spectral:omega_transverse_k8": 3e5,
                 "spectral:gamma_transverse_k8": 4e3,
                 "spectral:k_transverse1_k0.5": 0.52, "spectral:mode_spacing_transverse1_k0.5": 7.0}
    assert all(type(v) is float for v in q.values())
    assert quantities({"spectral": None}) == {} and quantities({"spectral": {}}) == {}
