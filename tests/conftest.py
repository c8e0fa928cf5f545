"""Fixtures shared by several test modules, the thread pin of the test run and the ``numerical`` marker."""

import os

# One BLAS / OpenMP thread for the whole run (docs/testing.md, "Tolerances"): a loaded machine then slows the
# suite linearly instead of making threaded BLAS spin against the other processes (one module,
# test_dispersion_subspace_mutants, took 414 s with OpenBLAS's two threads against 31 s with one on two cores at
# a load of 12), and the round-off does not depend on how a threaded BLAS splits its sums.  Set before anything
# imports numpy, so that OpenBLAS starts with one thread, and inherited by every process the tests start
# (`python -m grainmech`, Dask's worker processes).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import numpy  # noqa: E402,F401  the BLAS libraries of numpy and scipy load here, after the variables
import pytest  # noqa: E402
import scipy.linalg  # noqa: E402,F401
from threadpoolctl import threadpool_limits  # noqa: E402

# and for this process in case a plugin loaded a BLAS before this file (the variables are read when a library
# loads): kept for the whole run (tests/test_threads.py checks both)
_PIN = threadpool_limits(limits=1)

#: the modules whose tests compare floating-point results with error bounds: `.ci/run` runs them a second time
#: under another OpenBLAS kernel family (`pytest -m numerical`); tests/test_threads.py checks that every name is
#: a module of this folder
NUMERICAL = frozenset("""
    test_assembly_dim test_average_tensors test_averaging test_averaging_3d test_band_gaps_by_hand
    test_bloch_eigen_by_hand test_branches_by_hand test_cg
    test_closed_forms test_closed_forms_3d test_contact_network_by_hand test_contact_space test_contacts test_cosserat
    test_cosserat_3d
    test_cosserat_by_hand
    test_damping_laws_by_hand test_density test_density_checks_by_hand test_density_model_by_hand
    test_density_reduction_by_hand
    test_disorder_3d test_dispersion test_dispersion_3d test_dispersion_3d_by_hand test_dispersion_continuum
    test_dispersion_gradient test_dispersion_longwave test_dispersion_method_option test_dispersion_models
    test_dispersion_mutants test_dispersion_report test_dispersion_scene test_dispersion_subspace
    test_dispersion_subspace_mutants test_ensemble_stats test_experiments test_factor test_identify
    test_identify_3d test_identify_diagnostics_by_hand test_identify_packing_3d test_inertia_gradient
    test_inertia_gradient_by_hand test_invert test_laws_boundaries_by_hand test_laws_intervals_by_hand
    test_longwave_closed_form_by_hand test_longwave_labels_by_hand test_optical_by_hand test_optical_entries_by_hand test_optical_hfh_by_hand test_packing
    test_packing_3d test_packing_kernels_by_hand test_plane_wave_fit_pieces_by_hand test_readme
    test_relaxed_micromorphic test_relaxed_micromorphic_by_hand test_report_scatter_by_hand test_reproduce
    test_scene test_scene_3d test_shared_factor test_size_laws_by_hand test_spectral_3d test_spectral_by_hand
    test_spectral_validity test_spectral_validity_by_hand test_sphere_by_hand test_sphere_text_by_hand test_stiffness test_stiffness_3d
    test_stress test_wave_models_3d test_wave_models_3d_by_hand
    test_assembly_by_hand test_assembly_io_by_hand test_density_pieces_by_hand test_derive_continuum_by_hand
    test_derive_cosserat_by_hand test_derive_longwave_by_hand test_dispersion_by_hand test_numerics_by_hand
    test_packing_by_hand test_report_numbers_by_hand test_scene_cache_by_hand test_spectral_lattice_3d_by_hand
    test_user_density_by_hand test_wave_validity_by_hand
    test_report_waves_by_hand test_bench_reference_by_hand
    test_bloch_subspace_by_hand test_codegen_by_hand test_longwave_by_hand test_packing_jammed_by_hand
    test_packing_relax_by_hand test_report_claims_by_hand
    test_unfold test_unfold_by_hand
    test_ensemble_member_by_hand
    test_cosserat_3d_by_hand
""".split())


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.stem in NUMERICAL:
            item.add_marker(pytest.mark.numerical)


@pytest.fixture(scope="package")
def dask_client():
    """One real LocalCluster of 2 worker processes (the embedded cluster of ``grainmech run``) for all
    the tests of this folder (a package-scoped fixture of a folder without ``__init__.py`` lives for the
    whole run): starting one costs seconds, so the ensemble and store tests share it."""
    from grainmech.runtime.ensembles.cluster import open_client

    with open_client(n_workers=2) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


@pytest.fixture
def client(dask_client):
    """The shared cluster with both workers up (a test may kill one; the nanny restarts it)."""
    dask_client.wait_for_workers(2, timeout=60)
    return dask_client
