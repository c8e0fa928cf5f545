"""Mutation testing of the numerical core with mutmut (docs/testing.md): one module at a time.

    python tools/mutation.py MODULE [--workdir DIR] [--max-children N] [--timeout SECONDS] [--only NAME ...]

``MODULE`` is a key of :data:`TARGETS` (for example ``experiments``).  mutmut names a mutant after
the file's path, so the tests must import the module under that same dotted name: the script
stages a copy of the checkout in the installed layout (``src/grainmech/{derive,generated,runtime}``,
what ``pip install .`` builds), writes mutmut's settings for the module into the copy's
pyproject.toml, and runs ``mutmut run`` there against the module's own test files only.  The
checkout itself is never modified.  At the end it prints the score and every surviving mutant
with its diff (``mutmut show``).  Needs the ``dev`` extra (``pip install '.[dev]'``).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: module -> (files in the installed layout, the test files that exercise them)
TARGETS = {
    # test_average_tensors.py checks derive/ itself against quadrature and sympy.  (test_closed_forms.py
    # checks the committed generated/ modules, which a mutant of derive/ does not change; its user-density
    # tests reach derive/ through the CLI at seconds a test: minutes per surviving mutant.)
    "average": (["src/grainmech/derive/average.py"], ["tests/test_average_tensors.py"]),
    "tensors": (["src/grainmech/derive/tensors.py"], ["tests/test_average_tensors.py"]),
    "stiffness": (["src/grainmech/runtime/mechanics/stiffness.py"],
                  ["tests/test_stiffness.py", "tests/test_stiffness_3d.py", "tests/test_experiments.py",
                   "tests/test_reference_3d.py"]),
    # the 3-D experiments through test_identify_3d (test_identify_packing_3d jams a packing: 20 s a run)
    "experiments": (["src/grainmech/runtime/mechanics/experiments.py"],
                    ["tests/test_experiments.py", "tests/test_identify.py", "tests/test_identify_3d.py",
                     "tests/test_reference_3d.py"]),
    # the VRH driver (both dimensions) and the planar rotation group it averages over
    "averaging": (["src/grainmech/runtime/continuum/averaging.py", "src/grainmech/runtime/continuum/so2.py"],
                  ["tests/test_averaging.py", "tests/test_averaging_3d.py"]),
    # the rotation group of the 3-D averages
    "so3": (["src/grainmech/runtime/continuum/so3.py"], ["tests/test_averaging_3d.py"]),
    # the imposed deformations of eqs. (3)-(5) (the theta sign of eq. 5) and the CG backend
    "loads": (["src/grainmech/runtime/mechanics/loads.py"],
              ["tests/test_experiments.py", "tests/test_identify.py", "tests/test_identify_3d.py",
               "tests/test_reference_3d.py"]),
    # without the 12 s test of the two-level preconditioner on 1303 spheres (each surviving mutant would run it;
    # TwoLevel is checked against its dense formula, its use through Factor and identify by the other tests)
    "cg": (["src/grainmech/runtime/mechanics/cg.py"],
           ["tests/test_cg.py", "--deselect",
            "tests/test_cg.py::test_two_level_preconditioned_cg_matches_spsolve_in_fewer_iterations"]),
    # the factorisation backend: its own tests, the experiments' solves and floppy-mode refusals, CG through
    # Factor (without the 12 s preconditioner test, as for cg); test_stress.py and test_identify*.py reach it
    # through identify on the same paths at many seconds a test
    "factor": (["src/grainmech/runtime/mechanics/factor.py"],
               ["tests/test_factor.py", "tests/test_experiments.py", "tests/test_cg.py", "--deselect",
                "tests/test_cg.py::test_two_level_preconditioned_cg_matches_spsolve_in_fewer_iterations"]),
    # the inversion driver (both dimensions) and the 2-D model
    "invert": (["src/grainmech/runtime/continuum/inversion.py", "src/grainmech/runtime/continuum/invert.py"],
               ["tests/test_invert.py", "tests/test_averaging_3d.py"]),
    # the Bloch dynamical matrix of the assembly and its long-wave expansion
    # the eigensolvers were split out of dispersion.py into bloch_eigen.py: one target, as before the split;
    # test_dispersion_by_hand: the Bloch matrices of a two-disk chain and a simple cubic sphere, shares of hand-made modes
    "dispersion": (["src/grainmech/runtime/mechanics/dispersion.py", "src/grainmech/runtime/mechanics/bloch_eigen.py"],
                   ["tests/test_dispersion.py", "tests/test_dispersion_3d.py", "tests/test_dispersion_continuum.py",
                    "tests/test_dispersion_gradient.py", "tests/test_dispersion_longwave.py",
                    "tests/test_dispersion_models.py", "tests/test_dispersion_mutants.py",
                    "tests/test_dispersion_subspace.py", "tests/test_dispersion_subspace_mutants.py",
                    "tests/test_dispersion_3d_by_hand.py", "tests/test_dispersion_by_hand.py",
                    "tests/test_bloch_subspace_by_hand.py"]),
    # the eigensolvers alone (dense eigh, shift-invert Arnoldi, its SuperLU/CHOLMOD factor), measured apart from
    # dispersion.py: every test that reaches them through dispersion() in 2-D and 3-D, the subspace path's
    # fallback to shift-invert, the 3-D study's dense solves; test_bloch_eigen_by_hand reaches the CHOLMOD branch
    # through a stand-in sksparse.cholmod (dense solves), so the default fork isolation runs it without scikit-sparse
    "bloch_eigen": (["src/grainmech/runtime/mechanics/bloch_eigen.py"],
                    ["tests/test_dispersion.py", "tests/test_dispersion_3d.py", "tests/test_dispersion_mutants.py",
                     "tests/test_dispersion_subspace.py", "tests/test_wave_models_3d.py",
                     "tests/test_bloch_eigen_by_hand.py"]),
    # the 3-D continua (Christoffel matrix, Cauchy branches, l^2 = -d/c), zone boundaries, degenerate levels and the
    # study of a sphere assembly: test_wave_models_3d is the only test file that imports the module
    "wave_models_3d": (["src/grainmech/runtime/mechanics/wave_models_3d.py"],
                       ["tests/test_wave_models_3d.py", "tests/test_wave_models_3d_by_hand.py",
                        "tests/test_optical_hfh_by_hand.py"]),     # the last: the optical model in 3-D
    # the folded-wave subspace path (method='subspace'): only these files reach FoldedWaves; test_bloch_subspace_by_hand
    # also holds zone_boundary against the zone's definition (which no subspace test calls) and FoldedWaves.ritz on
    # pencils made by hand (column M-norms and near-dependent directions no assembly's basis has)
    "bloch_subspace": (["src/grainmech/runtime/mechanics/bloch_subspace.py"],
                       ["tests/test_bloch_subspace_by_hand.py", "tests/test_dispersion_subspace.py",
                        "tests/test_dispersion_subspace_mutants.py"]),
    "contact_space": (["src/grainmech/runtime/mechanics/contact_space.py"],
                      ["tests/test_contact_space.py", "tests/test_dispersion_subspace.py",
                       "tests/test_dispersion_subspace_mutants.py", "tests/test_dispersion_longwave.py"]),
    "longwave": (["src/grainmech/runtime/mechanics/longwave.py"],
                 ["tests/test_dispersion_longwave.py", "tests/test_dispersion_3d.py", "tests/test_dispersion_gradient.py",
                  "tests/test_dispersion_continuum.py",
                  # the subspace path applies R_0 to complex residuals (every column of a block used)
                  "tests/test_dispersion_subspace.py", "tests/test_dispersion_subspace_mutants.py",
                  # the spheres' record, refusals and Christoffel matrix on fcc by hand, the factor's reuse, the parts
                  # of d on hand-made matrices (exact and accidental degeneracies, the degeneracy bound)
                  "tests/test_longwave_by_hand.py"]),
    # the continua beside the assembly's branches and their validity range (1 % / 5 % cut-offs)
    "wave_models": (["src/grainmech/runtime/mechanics/wave_models.py"],
                    ["tests/test_validity_cutoffs.py", "tests/test_wave_models_by_hand.py",
                     "tests/test_dispersion_models.py", "tests/test_dispersion_method_option.py",
                     "tests/test_wave_models_3d.py", "tests/test_optical_hfh_by_hand.py"]),
    # the plane-wave part of A (the 15 sums, the design matrix, the fit)
    "wave_constants": (["src/grainmech/runtime/mechanics/wave_constants.py"],
                       ["tests/test_plane_wave_fit_by_hand.py", "tests/test_dispersion_gradient.py",
                        "tests/test_dispersion_models.py", "tests/test_wave_models_by_hand.py"]),
    # contacts, fabric, rattlers, spanning rank; the identification driver (2-D and 3-D references)
    "contacts": (["src/grainmech/runtime/mechanics/contacts.py"],
                 ["tests/test_contacts.py", "tests/test_fabric_3d_by_hand.py", "tests/test_experiments.py",
                  "tests/test_identify.py", "tests/test_reference_3d.py", "tests/test_contact_network_by_hand.py"]),
    # test_identify_diagnostics_by_hand also reaches periodic_C_M (through a Bloch system), which no other file here calls
    "identify": (["src/grainmech/runtime/mechanics/identify.py"],
                 ["tests/test_identify.py", "tests/test_identify_3d.py", "tests/test_reference_3d.py",
                  "tests/test_identify_diagnostics_by_hand.py"]),
    # the admissibility bounds of the constants (used by stiffness, inversion and scene validation)
    "admissibility": (["src/grainmech/runtime/mechanics/admissibility.py"],
                      ["tests/test_admissibility_bounds.py", "tests/test_stiffness.py", "tests/test_invert.py"]),
    # 3-D: the harmonics and exact moments on the sphere, the 3-D tensors of eqs. (29)-(31), their inversion
    "sphere": (["src/grainmech/derive/sphere.py"], ["tests/test_closed_forms_3d.py", "tests/test_tensors_3d_derive.py",
                                                    "tests/test_sphere_by_hand.py"]),
    # user text on the sphere; without test_cli_3d's two tests of the committed generated/ modules (a mutant of
    # derive/ does not change them, and they read them by the checkout's path, which the installed layout moves;
    # the check of the tree takes 5 s)
    "sphere_text": (["src/grainmech/derive/sphere_text.py"],
                    ["tests/test_closed_forms_3d.py", "tests/test_cli_3d.py", "tests/test_sphere_text_by_hand.py",
                     "--deselect", "tests/test_cli_3d.py::test_dim3_check_passes_on_the_committed_tree",
                     "--deselect", "tests/test_cli_3d.py::test_3d_inputs_hash_changes_with_template_density_and_"
                     "expressions"]),
    "tensors_3d": (["src/grainmech/derive/tensors_3d.py"], ["tests/test_tensors_3d_derive.py", "tests/test_closed_forms_3d.py"]),
    "notation": (["src/grainmech/derive/notation.py", "src/grainmech/derive/notation_3d.py"],
                 ["tests/test_closed_forms.py", "tests/test_closed_forms_3d.py", "tests/test_averaging_3d.py",
                  "tests/test_notation_by_hand.py"]),
    # the density pipeline: its tests and the by-hand files of each submodule (parser refusals, the reduction's products,
    # budgets and notes, the checks' words and lowest_value's grids, the model's evaluation); every test parses a text,
    # so the parser's mutants run last and longest
    "density": (["src/grainmech/derive/density/parser.py", "src/grainmech/derive/density/reduce.py",
                 "src/grainmech/derive/density/checks.py", "src/grainmech/derive/density/model.py"],
                ["tests/test_density.py", "tests/test_fuzz.py", "tests/test_density_checks_by_hand.py",
                 "tests/test_density_model_by_hand.py", "tests/test_density_parser_refusals_by_hand.py",
                 "tests/test_density_reduction_by_hand.py", "tests/test_density_pieces_by_hand.py"]),
    # the tables of the inversion per dimension (names, fabrics, admissibility in 2-D and 3-D)
    "models": (["src/grainmech/runtime/continuum/models.py"],
               ["tests/test_fabric_3d_by_hand.py", "tests/test_admissibility_bounds.py", "tests/test_invert.py",
                "tests/test_inversion_models_by_hand.py"]),
    # packings: the diagnostics by hand on unbalanced lattices, the protocol and its kernels
    # (test_packing.py and test_packing_3d.py reach the diagnostics through packings of 10-90 s a test)
    "packing_diagnostics": (["src/grainmech/runtime/packing/diagnostics.py"], ["tests/test_packing_diagnostics.py"]),
    "packing": (["src/grainmech/runtime/packing/jammed.py", "src/grainmech/runtime/packing/soft.py",
                 "src/grainmech/runtime/packing/relax.py", "src/grainmech/runtime/packing/sizes.py",
                 "src/grainmech/runtime/packing/precondition.py"],
                ["tests/test_packing.py", "tests/test_packing_3d.py", "tests/test_packing_diagnostics.py",
                 "tests/test_packing_by_hand.py"]),
    # the plain functions numba compiles, run as Python by hand (test_packing*.py reach them only compiled, with numba
    # installed, which mutmut cannot mutate, and jam packings at tens of seconds a test)
    "packing_kernels": (["src/grainmech/runtime/packing/kernels.py"], ["tests/test_packing_kernels_by_hand.py"]),
    # ensembles: statistics, the store's keys, the runs (runtime/ensembles/)
    "stats": (["src/grainmech/runtime/ensembles/stats.py"],
              ["tests/test_ensemble_stats.py", "tests/test_ensemble_stats_mutants.py",
               "tests/test_ensemble_stats_by_hand.py"]),
    # the store's keys and methods on temporary folders, called directly (no Dask: a Dask cluster's tests hang in
    # mutmut's forked processes, so test_ensemble.py and test_store.py's interrupted run are left out; the runs
    # reach the store through the same methods these tests call)
    "store": (["src/grainmech/runtime/ensembles/store.py"],
              ["tests/test_store_keys_mutants.py", "tests/test_store_by_hand.py", "tests/test_store.py",
               "--deselect", "tests/test_store.py::test_interrupted_run_reruns_only_unfinished_members_and_tampered_"
               "entries_are_recomputed"]),
    # the keys, sweeps, seeds, member plan and size bound without Dask (test_ensemble.py's five tests that start a cluster
    # are left out: a Dask cluster's tests hang in mutmut's forked processes; measured with --only on those functions);
    # a member's run, its packing task and its spectral payload called in this process (test_ensemble_member_by_hand),
    # the spheres' payload and mode spacing by test_disorder_3d's two tests of them (its others run scenes and ensembles)
    "ensemble": (["src/grainmech/runtime/ensembles/ensemble.py", "src/grainmech/runtime/ensembles/member.py"],
                 ["tests/test_ensemble.py", "tests/test_store_keys_mutants.py", "tests/test_ensemble_sweeps_by_hand.py",
                  "--deselect", "tests/test_ensemble.py::test_members_on_the_cluster_equal_the_scene_run_directly",
                  "--deselect", "tests/test_ensemble.py::test_a_worker_killed_mid_member_gives_the_numbers_of_an_"
                  "uninterrupted_run",
                  "--deselect", "tests/test_ensemble.py::test_cli_json_on_an_existing_scheduler_from_the_environment",
                  "--deselect", "tests/test_ensemble.py::test_the_command_lines_out_may_be_anywhere_and_a_scene_files_"
                  "dir_stays_inside",
                  "--deselect", "tests/test_ensemble.py::test_the_embedded_cluster_says_nothing_when_another_cluster_holds_"
                  "the_dashboard_port",
                  "tests/test_ensemble_member_by_hand.py",
                  "tests/test_disorder_3d.py::test_mode_spacing_and_lattice_vectors_in_3d",
                  "tests/test_disorder_3d.py::test_member_spectral_payload_of_an_fcc_crystal_is_its_closed_form_delta"]),
    # the branches followed by mode overlap (the acoustic pair of the continua's fits)
    "branches": (["src/grainmech/runtime/mechanics/branches.py"],
                 ["tests/test_inertia_gradient.py", "tests/test_branches_by_hand.py", "tests/test_wave_models_3d.py"]),
    # the band gaps of a sampled spectrum and a continuum's against the assembly's
    "band_gaps": (["src/grainmech/runtime/mechanics/band_gaps.py"], ["tests/test_band_gaps_by_hand.py"]),
    # the lowest optical branch followed from its k = 0 mode, each continuum's beside it
    "optical": (["src/grainmech/runtime/mechanics/optical.py"],
                ["tests/test_optical_by_hand.py", "tests/test_optical_entries_by_hand.py",
                 "tests/test_optical_hfh_by_hand.py"]),          # the last: the optical model's entries
    # the inertia-gradient continuum, its stability and its fit; without the fit on a known model (8 s) and the study
    # through wave_models (10 s): each surviving mutant of the fit would run them (the fit's residuals, Jacobian,
    # start, parametrisation and records are checked on small designs by test_inertia_gradient_by_hand);
    # test_wave_models_by_hand, test_wave_models_3d and the report tests reach it only through whole studies
    "inertia_gradient": (["src/grainmech/runtime/mechanics/inertia_gradient.py"],
                         ["tests/test_inertia_gradient.py", "tests/test_inertia_gradient_by_hand.py",
                          "tests/test_relaxed_micromorphic_by_hand.py",
                          "--deselect", "tests/test_inertia_gradient.py::"
                          "test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw",
                          "--deselect", "tests/test_inertia_gradient.py::"
                          "test_study_never_judges_the_fitted_model_on_its_training_directions"]),
    # the fits' pieces (soft-l1 loss, plane-wave maps, Cholesky parametrisation, 2x2 eigenpairs): the two fits that
    # use them, without their fits on a known model (8 s and 18 s) and the study (10 s), as for inertia_gradient and
    # relaxed_micromorphic (test_plane_wave_fit_by_hand is about wave_constants and does not reach this module)
    "plane_wave_fit": (["src/grainmech/runtime/mechanics/plane_wave_fit.py"],
                       ["tests/test_plane_wave_fit_pieces_by_hand.py", "tests/test_inertia_gradient.py",
                        "tests/test_inertia_gradient_by_hand.py", "tests/test_relaxed_micromorphic.py",
                        "tests/test_relaxed_micromorphic_by_hand.py",
                        "--deselect", "tests/test_inertia_gradient.py::"
                        "test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw",
                        "--deselect", "tests/test_inertia_gradient.py::"
                        "test_study_never_judges_the_fitted_model_on_its_training_directions",
                        "--deselect", "tests/test_relaxed_micromorphic.py::"
                        "test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw"]),
    # the Cosserat continuum of a lattice: constants, condensation, refusals
    "cosserat": (["src/grainmech/runtime/mechanics/cosserat.py"], ["tests/test_cosserat.py", "tests/test_cosserat_by_hand.py"]),
    # the relaxed micromorphic continuum: branches, long-wave d, cut-offs, the fit; without the fit on a known model
    # (37 s: each surviving mutant of the fit would run it; the fit's start, records and exactness are checked on
    # short fits by test_relaxed_micromorphic_by_hand)
    "relaxed_micromorphic": (["src/grainmech/runtime/mechanics/relaxed_micromorphic.py"],
                             ["tests/test_relaxed_micromorphic.py", "tests/test_relaxed_micromorphic_by_hand.py",
                              "--deselect", "tests/test_relaxed_micromorphic.py::"
                              "test_the_fit_recovers_a_known_stable_model_on_directions_it_never_saw"]),
    # the candidate laws of d(L) and Gamma(k): fits, intervals, comparison, verdicts; without the scene test
    # (it reads the example scene by its checkout path, which the installed layout moves, and runs a whole scene
    # at 10 s a mutant; the laws' numbers it reports are those the other tests check)
    "laws": (["src/grainmech/runtime/ensembles/laws.py"],
             ["tests/test_laws.py", "tests/test_damping_laws_by_hand.py", "tests/test_laws_records_by_hand.py",
              "tests/test_size_laws_by_hand.py", "tests/test_laws_intervals_by_hand.py",
              "tests/test_laws_boundaries_by_hand.py",
              "--deselect", "tests/test_laws.py::test_small_disorder_scaling_scene_reports_laws"]),
    # the study's verdict over the laws (gradient constant, speeds, continua, the largest cell's spectrum)
    "verdict": (["src/grainmech/runtime/ensembles/verdict.py"], ["tests/test_study_verdict_by_hand.py"]),
    # the plane-wave spectral functions of large cells (Lanczos, Gauss quadrature, peak and width); without the
    # command-line test (it runs `python -m grainmech spectral` in a subprocess at 5 s a mutant; the values it prints
    # are those the other tests check on the functions) and test_spectral_by_hand for the recursion, the quadrature
    # and the line shape against closed forms; lattice_wavevectors_3d by test_spectral_lattice_3d_by_hand and the one
    # test of test_disorder_3d that calls it (the file's others run scenes and ensembles)
    "spectral": (["src/grainmech/runtime/mechanics/spectral.py"],
                 ["tests/test_spectral.py", "tests/test_spectral_3d.py", "tests/test_spectral_by_hand.py",
                  "--deselect", "tests/test_spectral.py::test_the_command_line_prints_strict_json_with_the_lattice_"
                  "bloch_frequencies_and_names_a_bad_wave_vector",
                  "tests/test_spectral_lattice_3d_by_hand.py",
                  "tests/test_disorder_3d.py::test_mode_spacing_and_lattice_vectors_in_3d"]),
    # the definiteness checks every stable continuum uses (their callers' tests, of wave_models, inertia_gradient,
    # cosserat and relaxed_micromorphic, reach them through whole models at seconds a test): the by-hand matrices
    "definite": (["src/grainmech/runtime/mechanics/definite.py"], ["tests/test_definite_by_hand.py"]),
    # the input ranges and the finiteness of results at the boundary of every command: each rule at its edge, and
    # the commands' refusals of hostile values (in-process)
    "bounds": (["src/grainmech/runtime/bounds.py"], ["tests/test_bounds_by_hand.py", "tests/test_hostile_values.py"]),
    # the consistent long-wave closed form at an assembly's measured fabric (its sympy series tests check generated/
    # only and are not mapped to this module's functions)
    "longwave_closed_form": (["src/grainmech/runtime/mechanics/longwave_closed_form.py"],
                             ["tests/test_longwave_closed_form.py", "tests/test_longwave_closed_form_by_hand.py"]),
    # the report's seed statistics (prediction intervals) and its seed ensembles, by hand on small arrays and a
    # prepared store (test_reproduce.py reaches them through whole reproductions on Dask: minutes a run)
    "scatter": (["src/grainmech/runtime/report/scatter.py", "src/grainmech/runtime/report/seeds.py"],
                ["tests/test_report_scatter_by_hand.py"]),
    # the 3-D labels of the long-wave acoustic branches (L by polarisation, T the mean of the pair): the three tests
    # of test_disorder_3d that reach the module (the rule on small arrays, the FCC crystal's split, a packing
    # member's labels; the file's others read the shipped scenes, absent from the staged copy, or run a 14 s scene)
    # and test_longwave_labels_by_hand
    "longwave_labels": (["src/grainmech/runtime/mechanics/longwave_labels.py"],
                        ["tests/test_disorder_3d.py::test_longitudinal_branch_is_chosen_by_polarisation_and_the_pair_"
                         "is_averaged",
                         "tests/test_disorder_3d.py::test_fcc_crystal_transverse_pair_split_by_hand_known_amounts",
                         "tests/test_disorder_3d.py::test_packing_member_quantities_equal_long_wave_called_directly",
                         "tests/test_longwave_labels_by_hand.py"]),
    # the continua judged against spectral peaks: the lattice study (~3 s) and its pieces on small arrays
    # (direction_wavevectors, model_columns, range_decided, ioffe_regel) in test_spectral_validity_by_hand
    "spectral_validity": (["src/grainmech/runtime/mechanics/spectral_validity.py"],
                          ["tests/test_spectral_validity.py", "tests/test_spectral_validity_by_hand.py"]),
    # the density cache: its key, the entry's name (the content hash kept outside the file), parsing, the
    # confirming quadrature, lookup and writing (the key, names and refusals by hand in test_scene_cache_by_hand);
    # without test_hostile_cache's three scans of the source text
    # (they read runtime/ at the checkout's path, which the installed layout moves; no mutant changes what they
    # check) and its `grainmech derive --out` test (the derive command, not the cache, at a second a mutant)
    "scene_cache": (["src/grainmech/runtime/scenes/cache.py"],
                    ["tests/test_scene_cache_by_hand.py", "tests/test_hostile_cache.py", "--deselect",
                     "tests/test_hostile_cache.py::test_no_runtime_source_loads_code_from_a_file_or_text",
                     "--deselect",
                     "tests/test_hostile_cache.py::test_the_tables_of_the_dynamic_imports_hold_the_packages_own_names",
                     "--deselect", "tests/test_hostile_cache.py::test_the_density_cache_module_has_no_code_loading_left",
                     "--deselect",
                     "tests/test_hostile_cache.py::test_derive_out_still_writes_a_module_that_the_runtime_never_imports"]),
    # assemblies: the record and its validation, the 2-D builders (hexagonal lattice, A, B, C, tiling), the sphere
    # crystals, the files, the command line's spec and the size limits (written out by hand in test_assembly_by_hand
    # and test_assembly_io_by_hand); the tests that build and read assemblies
    # and test_hostile_sizes' grain counts of 10**400 (its other tests read scenes, FIFOs and 200 000 grains at
    # seconds a test, through the scene and file readers rather than these modules' rules)
    "assembly": (["src/grainmech/runtime/assembly/core.py", "src/grainmech/runtime/assembly/builders.py",
                  "src/grainmech/runtime/assembly/lattices.py", "src/grainmech/runtime/assembly/io.py",
                  "src/grainmech/runtime/assembly/spec.py", "src/grainmech/runtime/assembly/limits.py"],
                 ["tests/test_assembly_by_hand.py", "tests/test_assembly_io_by_hand.py", "tests/test_assembly.py",
                  "tests/test_assembly_dim.py",
                  "tests/test_hostile_sizes.py::test_grain_counts_like_10_to_the_400_are_refused"]),
    # the symbolic continua of derive/: a mutant of derive/ leaves the committed generated/ modules as they are, so only
    # tests that call the derivation itself can kill it (test_longwave_closed_form, test_dispersion_continuum and
    # test_cosserat check generated/ only); the consistent long-wave closed form against the 1-D chain by hand and
    # the Bloch matrices of the hexagonal and a rhombic lattice expanded apart from the module
    "derive_longwave": (["src/grainmech/derive/longwave.py"], ["tests/test_derive_longwave_by_hand.py"]),
    # the continua's plane-wave matrices against the plane wave substituted in the test with sympy (its rendering
    # through the Cosserat spec, the smallest plane-wave module: the full module takes 6 s to print)
    "derive_continuum": (["src/grainmech/derive/continuum.py"], ["tests/test_derive_continuum_by_hand.py"]),
    # the Cosserat continuum's plane-wave matrix, a hand 2x2 determinant along e1, its spec and rendered module
    "derive_cosserat": (["src/grainmech/derive/cosserat.py"], ["tests/test_derive_cosserat_by_hand.py"]),
    # [ensemble.spectral] validated per dimension: the by-hand refusals and defaults of disks, the tests of
    # test_laws and test_disorder_3d that reach it (the spheres' direction and polarisations; the files' others jam
    # packings or run scenes at seconds a test) and test_spectral_section_by_hand
    "spectral_section": (["src/grainmech/runtime/ensembles/spectral_section.py"],
                         ["tests/test_ensemble_sweeps_by_hand.py",
                          "tests/test_laws.py::test_spectral_section_refusals_name_the_key",
                          "tests/test_disorder_3d.py::test_sphere_ensemble_spectral_refusals_name_the_key",
                          "tests/test_disorder_3d.py::test_sphere_ensemble_seeds_packings_and_a_bad_member",
                          "tests/test_spectral_section_by_hand.py"]),
    # the report's validity table per model on hand-made branch records (rows, summaries, the acoustic pair, curves,
    # the best stable model, the finding, the table, the section's data with wave_models.study replaced by a stand-in),
    # the two tests of test_dispersion_report on hand-made rows and the record, and test_figures' continua figure;
    # the study itself (validity_data on the four cases) runs minutes and is reached by the report's tests only
    "wave_validity": (["src/grainmech/runtime/report/wave_validity.py"],
                      ["tests/test_wave_validity_by_hand.py",
                       "tests/test_dispersion_report.py::test_validity_summary_and_finding_from_hand_made_rows",
                       "tests/test_dispersion_report.py::test_the_wave_validity_record_and_the_report_share_one_summary",
                       "tests/test_figures.py::test_the_continua_figure_has_a_panel_per_case_and_direction_and_its_"
                       "legends_cover_no_data"]),
    # the packer's files against its tests that build no jammed packing: test_packing_by_hand (sizes, forces,
    # stiffness, the list's rebuild rule, the minimisers on hand-made states, refusals, one 32-disk packing) and the
    # unit tests of test_packing and test_packing_3d.  Their packings (0.5-2 s a test, 12 s in all, four times that
    # on a loaded machine) made each surviving mutant cost about a minute: 664 mutants of sizes, precondition and
    # soft would have taken 2.4 hours; the full "packing" target keeps them
    "packing_units": (["src/grainmech/runtime/packing/jammed.py", "src/grainmech/runtime/packing/soft.py",
                       "src/grainmech/runtime/packing/relax.py", "src/grainmech/runtime/packing/sizes.py",
                       "src/grainmech/runtime/packing/precondition.py"],
                      ["tests/test_packing_by_hand.py",
                       "tests/test_packing.py::test_counts_follow_section_4_2",
                       "tests/test_packing.py::test_cell_order_sorts_the_grains_by_cell",
                       "tests/test_packing.py::test_bad_arguments",
                       "tests/test_packing.py::test_newton_stiffness_is_the_derivative_of_the_forces",
                       "tests/test_packing.py::test_gauss_newton_stiffness_drops_only_the_tension_term",
                       "tests/test_packing.py::test_force_pass_against_brute_force",
                       "tests/test_packing.py::test_lbfgs_direction_is_the_bfgs_inverse_hessian",
                       "tests/test_packing.py::test_kernel_choice",
                       "tests/test_packing.py::test_size_distribution_is_the_conventions_one",
                       "tests/test_packing_3d.py::test_size_counts_by_largest_remainder",
                       "tests/test_packing_3d.py::test_bad_arguments",
                       "tests/test_packing_3d.py::test_stiffness_in_3d_is_the_derivative_of_the_forces",
                       # the minimisers' rules on one-coordinate stand-in energies: Newton's give-up decisions and
                       # line search, finish_in_box's rounds, the L-BFGS restart, the compiled memory Ring (with
                       # numba), the preconditioned finish, the enthalpy's scale c
                       "tests/test_packing_relax_by_hand.py",
                       # jammed.py's protocol (draws, stages, ladder, rounds, log, refusals) with stand-in
                       # minimisers that record their arguments and answer scripted states: 1 s in all
                       "tests/test_packing_jammed_by_hand.py"]),
    # the densities' numerics (ive, the von Mises harmonics, the trapezoid rule): the density tests that reach them
    # through Density.harmonics and von_mises_harmonics, test_stress's four von Mises tests (its others are
    # assemblies at seconds a test that never call the module) and test_numerics_by_hand
    "numerics": (["src/grainmech/derive/numerics.py"],
                 ["tests/test_density.py", "tests/test_density_model_by_hand.py", "tests/test_numerics_by_hand.py",
                  "tests/test_stress.py::test_von_mises_harmonics_do_not_overflow_and_tend_to_two",
                  "tests/test_stress.py::test_von_mises_harmonics_for_huge_kappa",
                  "tests/test_stress.py::test_peaked_density_text_stays_normalised",
                  "tests/test_stress.py::test_sharp_von_mises_approaches_the_single_direction_closed_form"]),
    # a user's density for `derive --xi`: test_user_density_by_hand and test_codegen's three fast tests of a user
    # density (its others render or check whole trees at 5-50 s a test; test_closed_forms' twelve user-module tests
    # write, import and integrate modules through the command line at 1-12 s a test, 40 s together)
    "user_density": (["src/grainmech/derive/user_density.py"],
                     ["tests/test_user_density_by_hand.py",
                      "tests/test_codegen.py::test_json_and_latex_for_a_user_density",
                      "tests/test_codegen.py::test_user_module_reports_odd_harmonics",
                      "tests/test_codegen.py::test_hostile_density_text_is_data_in_the_module_and_runs_nothing"]),
    # the report's numbers: the diameter the printed A implies, the rows' units and near-zero rule, which differences
    # need a finding, the paper's computable claims.  test_reproduce.py's tests on its module fixture run a whole
    # `grainmech reproduce --quick` (minutes: per surviving mutant) and are left out by naming the file's constructed
    # tests one by one; test_report_numbers_by_hand reaches the same functions on the printed tables and small rows
    "report_diameter": (["src/grainmech/runtime/report/diameter.py"], ["tests/test_report_numbers_by_hand.py"]),
    "report_rows": (["src/grainmech/runtime/report/rows.py"],
                    ["tests/test_report_numbers_by_hand.py", "tests/test_report_scatter_by_hand.py",
                     "tests/test_cli_wording.py", "tests/test_figures.py", "tests/test_plot.py",
                     "tests/test_reproduce.py::test_scatter_verdicts_on_constructed_values_follow_the_prediction_"
                     "interval_and_the_rounding",
                     "tests/test_reproduce.py::test_one_seed_gives_no_verdict_and_the_finding_says_so"]),
    "report_findings": (["src/grainmech/runtime/report/findings.py"],
                        ["tests/test_report_numbers_by_hand.py", "tests/test_report_scatter_by_hand.py",
                         "tests/test_reproduce.py::test_scatter_verdicts_on_constructed_values_follow_the_prediction_"
                         "interval_and_the_rounding",
                         "tests/test_reproduce.py::test_one_seed_gives_no_verdict_and_the_finding_says_so"]),
    # the claims on hand-made runs (test_report_claims_by_hand: every field whole, each verdict on both sides of its
    # bound, the other boundary modes through a stand-in identify) and on the real identification of A, B and C
    "report_claims": (["src/grainmech/runtime/report/claims.py"],
                      ["tests/test_report_numbers_by_hand.py", "tests/test_cli_wording.py",
                       "tests/test_report_claims_by_hand.py"]),
    # the numpy printer: the printed text of small sympy expressions and the imports it records, by hand (the
    # closed-form tests read the committed generated/ modules, which a mutant of derive/ does not change)
    "printer": (["src/grainmech/derive/printer.py"], ["tests/test_printer_by_hand.py"]),
    # the appendix's verdicts: the comparison of hand-made printed/derived pairs, the report's counts, records and
    # table, eq. (34) with its sign changes and two entries of eq. (31a) by hand, the report's findings from hand-made
    # closed forms and hypotheses (compare_with), the hypotheses' arrangements and scores, the tables' evidence from
    # hand-made tables; compare() and hypotheses() once each on the derivation (test_appendix.py, which checks the
    # derivation against sympy.integrate at 5-30 s a test, minutes per mutant, is left out)
    "appendix": (["src/grainmech/derive/appendix.py"], ["tests/test_appendix_by_hand.py"]),
    # the long-wave section's table, findings and seed statistics from hand-made rows, the rows of assemblies A and B
    # (under a second a row) against eq. (35), eq. (31a) and the consistent closed form, waves_data and waves_section
    # with stand-ins for the row, the packing and the validity study (test_dispersion_report.py and test_reproduce.py
    # build the rows of every assembly and packing in slow fixtures, seconds to minutes a test, so they are left out)
    "report_waves": (["src/grainmech/runtime/report/waves.py"], ["tests/test_report_waves_by_hand.py"]),
    # the benchmarks' second implementation of eqs. (29)-(31): the integrands at hand angles, the rules, the tensors
    # against eq. (35), Appendix I, scipy quadrature and a dense trapezoid reference written in the test (per-entry
    # quad on one or two sets, mpmath moments at 15 digits on the von Mises density: under a second a test), the
    # sympy integrands at hand values (test_bench.py, which checks the benchmarks themselves against the same
    # reference, is left out)
    "bench_reference": (["src/grainmech/runtime/bench/reference.py"], ["tests/test_bench_reference_by_hand.py"]),
    # the lowest optical branch by high-frequency homogenisation: the Bloch expansion, the curvature against the
    # triangular lattice's closed form and the dense spectrum's differences, the split, the refusals, the study entry
    "optical_hfh": (["src/grainmech/runtime/mechanics/optical_hfh.py"], ["tests/test_optical_hfh_by_hand.py"]),
    "unfold": (["src/grainmech/runtime/mechanics/unfold.py"], ["tests/test_unfold.py", "tests/test_unfold_by_hand.py"]),
    # the code generator: a mutant changes the generated/ modules, which only `grainmech derive --check` compares, so
    # test_codegen_by_hand renders small hand specs (2-D entries and 3-D table kernels, every harmonics mode, reshapes,
    # aliases, user data) in memory, checks the text's documented structure and the inputs hash's payload, executes
    # the text and compares its numbers with sympy; the specs of the committed modules on stand-in closed forms, the
    # isotropic ones against eq. (35) and the Lame form.  Of test_codegen, the five tests that render in process or
    # import one small module; its others regenerate every committed module (the full derivation, 20-60 s a test)
    "codegen": (["src/grainmech/derive/codegen.py", "src/grainmech/derive/codegen_2d.py",
                 "src/grainmech/derive/codegen_3d.py"],
                ["tests/test_codegen_by_hand.py",
                 "tests/test_codegen.py::test_inputs_hash_changes_with_the_template_and_the_density",
                 "tests/test_codegen.py::test_every_character_class_round_trips_into_an_importable_module_as_data",
                 "tests/test_codegen.py::test_user_text_in_title_or_command_is_refused_by_the_renderer",
                 "tests/test_codegen.py::test_module_names_that_would_shadow_or_overflow_are_refused",
                 "tests/test_codegen.py::test_3d_user_command_with_a_newline_is_data_not_code"]),
    # the 3-D Cosserat constants of a condensed sphere cell (matching order by order, stability, refusals, branches):
    # test_cosserat_3d (every test under a second: the simple cubic lattice by hand, the Bloch spectrum, supercells,
    # the sphere study and the command line) and test_cosserat_3d_by_hand (hand-made condensed matrices)
    "cosserat_3d": (["src/grainmech/runtime/mechanics/cosserat_3d.py"],
                    ["tests/test_cosserat_3d.py", "tests/test_cosserat_3d_by_hand.py"]),
    # the 3-D Cosserat continuum's plane-wave matrix: a mutant of derive/ leaves the committed generated/cosserat_3d.py
    # as it is (test_cosserat_3d checks that module only), so test_cosserat_3d_by_hand calls the derivation (the
    # pieces, the Hessian against a numpy plane-wave Hessian written in the test, the spec, the rendered module)
    "derive_cosserat_3d": (["src/grainmech/derive/cosserat_3d.py"], ["tests/test_cosserat_3d_by_hand.py"]),
}


def stage(workdir: Path, targets: list[str], tests: list[str], forkserver: bool = False,
          timeout_multiplier: float | None = None) -> None:
    """Copy the checkout into ``workdir`` in the installed layout and configure mutmut there.

    ``forkserver``: mutmut's ``process_isolation = "forkserver"`` with ``forkserver_warmup = "none"``: the
    process that forks the mutants' test processes only imports pytest, and every test (the baseline, the
    mapping of tests to functions, each mutant's) runs in a fresh child.  With the default ``fork``
    isolation mutmut forks each mutant from a process that has run the suite, and a child forked after
    CHOLMOD's OpenMP threads started waits forever on their lock (docs/testing.md)."""
    if workdir.exists():
        shutil.rmtree(workdir)
    pkg = workdir / "src" / "grainmech"
    pkg.mkdir(parents=True)
    for f in (ROOT / "grainmech").glob("*.py"):
        shutil.copy2(f, pkg / f.name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for sub in ("derive", "generated", "runtime"):
        shutil.copytree(ROOT / sub, pkg / sub, ignore=ignore)
    for sub in ("tests", "docs", "tools"):
        shutil.copytree(ROOT / sub, workdir / sub, ignore=ignore)
    for target in targets:
        path = workdir / target
        path.write_text(undecorate_caches(path.read_text()))
    with open(workdir / "tests" / "conftest.py", "a") as f:
        f.write(FRESH_CACHES)
    text = (ROOT / "pyproject.toml").read_text()
    # also_copy: mutmut runs the tests in its own copy (mutants/), which holds only src and tests by default;
    # some tests read the documentation they pin (docs/dispersion.md) or this script's targets
    settings = {"source_paths": ["src"], "only_mutate": list(targets), "also_copy": ["docs", "tools"],
                "pytest_add_cli_args_test_selection": tests,
                "pytest_add_cli_args": ["-p", "no:cacheprovider", "-q"]}
    if forkserver:
        settings.update(process_isolation="forkserver", forkserver_warmup="none")
    if timeout_multiplier is not None:
        # mutmut's wall-clock bound per mutant is (its tests' baseline seconds + 1) times this (default 15)
        settings["timeout_multiplier"] = float(timeout_multiplier)
    lines = ["", "[tool.mutmut]"] + [f"{k} = {json.dumps(v)}" for k, v in settings.items()]
    (workdir / "pyproject.toml").write_text(text + "\n".join(lines) + "\n")


#: Appended to the staged tests/conftest.py.  mutmut forks each mutant's tests from a process that has
#: already run the suite, so a warm ``lru_cache`` would hand the tests the unmutated results: every
#: cache of the package is emptied before the first test of each process (a mutant's tests then share
#: the mutant's own cached results, as in a real run), and before every test while mutmut records
#: which tests reach which function (else it would name only the first test that filled a cache).
#: modules of derive/ and runtime/ that compute no number and no key of their own, each with the reason: what they
#: do is tested where they are used (tests/test_mutation_scope.py checks that every module is a target, here, or in
#: NOT_YET_TARGETED, so a new module that computes a number cannot land unmeasured without a name in one of them)
NOT_TARGETED = {
    "derive/__init__.py": "package marker",
    "derive/density/__init__.py": "re-exports of the density pipeline (its modules are the density target)",
    "derive/density/symbols.py": "the sympy symbols of the angle and the parameters",
    "derive/appendix_printed.py": "data: the appendix's entries as printed",
    "derive/paper_tables.py": "data: reads the paper's tables from the package's CSV",
    "derive/templates/chunked.tmpl.py": "jinja2 template text",
    "derive/templates/dispersion.tmpl.py": "jinja2 template text",
    "derive/templates/module.tmpl.py": "jinja2 template text",
    "runtime/__init__.py": "package marker",
    "runtime/assembly/__init__.py": "re-exports",
    "runtime/continuum/__init__.py": "package marker",
    "runtime/ensembles/__init__.py": "re-exports",
    "runtime/mechanics/__init__.py": "package marker",
    "runtime/packing/__init__.py": "re-exports and the builder's dispatch to jammed / soft",
    "runtime/report/__init__.py": "package marker",
    "runtime/report/paper_tables.py": "re-export of derive/paper_tables.py",
    "runtime/scenes/__init__.py": "re-exports",
    "runtime/bench/__init__.py": "package marker",
    "runtime/progress.py": "progress lines on stderr",
    "runtime/report/drawing.py": "matplotlib drawings of assemblies",
    "runtime/report/figures.py": "matplotlib figures of numbers computed elsewhere",
    "runtime/report/render.py": "Markdown and CSV text of the report's rows",
    "runtime/report/reproduce.py": "runs the report's pipeline; its numbers come from the modules it calls",
    "runtime/scenes/checks.py": "typed checks of scene values (refusals, tested by test_scene and the hostile tests)",
    "runtime/scenes/schema.py": "dataclasses of the scene sections",
    "runtime/scenes/scene.py": "the scene's top-level dataclass",
    "runtime/scenes/validate.py": "TOML to schema, refusals (test_scene, test_hardening, test_fuzz)",
    "runtime/scenes/validate_assembly.py": "the [assembly] section's refusals",
    "runtime/scenes/validate_density.py": "the [density] section's refusals",
    "runtime/scenes/plan.py": "the text of --plan",
    "runtime/scenes/render.py": "results.json / .md / .csv text",
    "runtime/scenes/outdir.py": "output folders and swaps: a safety rule, not a number (test_hostile_data_loss, test_hardening)",
    "runtime/scenes/dims.py": "per-dimension tables of names and steps",
    "runtime/scenes/execute.py": "runs the steps; every number comes from the library modules it calls",
    "runtime/scenes/dispersion_3d.py": "runs the sphere [dispersion] step; numbers from dispersion and longwave",
    "runtime/ensembles/run.py": "Dask orchestration of the members; statistics from stats.py, keys from store.py",
    "runtime/ensembles/report.py": "ensemble.json / .md / .csv / .png of numbers computed in stats, laws, verdict",
    "runtime/cli/__init__.py": "argument parsing and dispatch",
    "runtime/cli/appendix.py": "prints derive/appendix.py's verdicts",
    "runtime/cli/bench.py": "dispatch to the benchmarks",
    "runtime/cli/derive.py": "argument checks and files of grainmech derive (the numbers: derive/)",
    "runtime/cli/dispersion.py": "argument checks and printing of grainmech dispersion",
    "runtime/cli/dispersion_spectral.py": "argument checks and printing of grainmech dispersion --spectral",
    "runtime/cli/dispersion_unfold.py": "grainmech dispersion --unfold: prints the record of unfold.study_unfolded",
    "runtime/cli/identify.py": "argument checks and printing of grainmech identify",
    "runtime/cli/invert.py": "argument checks and printing of grainmech invert",
    "runtime/cli/plausible.py": "the unit-range warnings' text",
    "runtime/cli/plot.py": "grainmech plot-assembly",
    "runtime/cli/reproduce.py": "grainmech reproduce's files",
    "runtime/cli/run.py": "grainmech run",
    "runtime/cli/run_ensemble.py": "grainmech run on an ensemble scene",
    "runtime/cli/store.py": "grainmech store's printing (the store's logic: the store target)",
    **{f"runtime/bench/{name}.py": "benchmark: times and records; its errors are measured against bench/reference.py"
       for name in ("assemblies", "benchmarks", "closed_forms", "closed_forms_3d", "derive", "dispersion", "ensemble",
                    "evaluators", "harness", "identify", "identify_3d", "models", "packing", "solvers", "spectral",
                    "summary")},
    "runtime/ensembles/cluster.py": "the Dask client (embedded or existing), its signals, logs and progress line; "
                                    "execute submits the members and gathers their records, whose numbers reach the "
                                    "store through member.py and the statistics through run.py's reading of it",
}

#: modules that compute a number or a key and have no target yet (docs/testing.md, "Not yet measured")
NOT_YET_TARGETED: dict[str, str] = {}


FRESH_CACHES = """

# --- staged by tools/mutation.py: empty caches per process / per test (see FRESH_CACHES there)
import functools as _mutation_functools
import os as _mutation_os
import sys as _mutation_sys

_mutation_cleared_in = [None]


@pytest.fixture(autouse=True)
def _mutation_fresh_caches():
    stats = _mutation_os.environ.get("MUTANT_UNDER_TEST") == "stats"
    if stats or _mutation_cleared_in[0] != _mutation_os.getpid():
        _mutation_cleared_in[0] = _mutation_os.getpid()
        for _name, _module in list(_mutation_sys.modules.items()):
            if _name.startswith("grainmech.") and _module is not None:
                for _value in list(vars(_module).values()):
                    if isinstance(_value, _mutation_functools._lru_cache_wrapper):
                        _value.cache_clear()
    yield
"""


def undecorate_caches(text: str) -> str:
    """Move each top-level ``@lru_cache(...)`` decorator below its function as ``f = lru_cache(...)(f)``.

    mutmut skips decorated functions (apart from ``staticmethod``/``classmethod``); the rewritten
    module caches the same function, and mutmut mutates its body."""
    import ast

    lines = text.splitlines(keepends=True)
    edits = []
    for node in ast.parse(text).body:
        if not isinstance(node, ast.FunctionDef) or len(node.decorator_list) != 1:
            continue
        dec = node.decorator_list[0]
        call = dec.func if isinstance(dec, ast.Call) else dec
        name = call.attr if isinstance(call, ast.Attribute) else getattr(call, "id", "")
        if name not in ("lru_cache", "cache"):
            continue
        edits.append((dec.lineno - 1, dec.end_lineno, node.end_lineno, ast.get_source_segment(text, dec), node.name))
    for first, last, end, dec, fname in sorted(edits, reverse=True):
        lines.insert(end, f"{fname} = {dec}({fname})\n")
        del lines[first:last]
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("module", choices=sorted(TARGETS))
    p.add_argument("--workdir", type=Path, default=None,
                   help="staging folder (default: build/mutation/MODULE in the checkout)")
    p.add_argument("--max-children", type=int, default=1, help="parallel test processes (default 1)")
    p.add_argument("--timeout", type=float, default=3600.0, help="bound on the whole run, seconds")
    p.add_argument("--forkserver", action="store_true",
                   help="fork every test process from a process that ran no test (the CHOLMOD branches can run)")
    p.add_argument("--memory-limit", type=float, default=None, metavar="GB",
                   help="address-space limit of mutmut and its test processes (a mutant that grows an array without "
                        "bound then fails with MemoryError at once instead of filling the machine until its timeout)")
    p.add_argument("--timeout-multiplier", type=float, default=None,
                   help="mutmut's per-mutant bound as a multiple of its tests' baseline time (mutmut's default 15); "
                        "a mutant that loops forever costs that bound")
    p.add_argument("--only", nargs="*", default=[],
                   help="run only these mutants (names or globs as mutmut prints them), e.g. to re-check survivors")
    args = p.parse_args(argv)
    targets, tests = TARGETS[args.module]
    workdir = args.workdir or ROOT / "build" / "mutation" / args.module
    stage(workdir, targets, tests, forkserver=args.forkserver, timeout_multiplier=args.timeout_multiplier)
    mutmut = [sys.executable, "-m", "mutmut"]

    def limit():  # in the mutmut process before it starts; its forked test processes inherit the limit
        import resource

        size = int(args.memory_limit * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (size, size))

    try:
        subprocess.run(mutmut + ["run", "--max-children", str(args.max_children)] + args.only, cwd=workdir,
                       timeout=args.timeout, check=False, preexec_fn=limit if args.memory_limit else None)
    except subprocess.TimeoutExpired:
        print(f"mutmut run stopped after {args.timeout:.0f} s: the results below are partial")
    subprocess.run(mutmut + ["export-cicd-stats"], cwd=workdir, check=False)
    stats = json.loads((workdir / "mutants" / "mutmut-cicd-stats.json").read_text())
    # the score is over the mutants that ran: a "suspicious" or "segfault" one ran and was not killed by a test
    # failure, so it counts as not killed (and is listed below); "not checked" (a run stopped by its bound),
    # "skipped" and "no tests" did not run
    killed = stats["killed"] + stats["timeout"]
    tested = killed + stats["survived"] + stats["suspicious"] + stats["segfault"]
    print(f"{args.module}: {killed}/{tested} mutants killed "
          f"({100.0 * killed / max(tested, 1):.1f} %), stats {stats}")
    out = subprocess.run(mutmut + ["results"], cwd=workdir, capture_output=True, text=True).stdout
    # every mutant that ran and was neither killed nor timed out is listed ("suspicious" and "segfault" ones
    # too: each needs a verdict); "not checked" ones (outside --only, or after the bound) are only counted
    status = {ln.split(":")[0].strip(): ln.rsplit(":", 1)[1].strip() for ln in out.splitlines() if ":" in ln}
    names = [n for n, s in status.items() if s not in ("killed", "timeout", "not checked")]
    for s in sorted(set(status.values())):
        print(f"{s}: {sum(v == s for v in status.values())}")
    for target in targets:
        dotted = target.removeprefix("src/").removesuffix(".py").replace("/", ".")
        mine = [n for n in names if n.startswith(dotted + ".")]
        for name in mine:
            if status[name] != "survived":
                print(f"{name.rsplit('.', 1)[-1]}: {status[name]}")
        print("\n".join(survivor_diffs(workdir / "mutants" / target, mine)))
    return 0


def survivor_diffs(mutated: Path, names: list[str]) -> list[str]:
    """One line per changed line of each mutant in ``names``: its function copy against the original.

    (``mutmut show`` does the same one mutant per process, which takes seconds each.)"""
    import ast
    import difflib

    text = mutated.read_text()
    src = text.splitlines()
    funcs = {}
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and "__mutmut_" in node.name:
            # with the def line, its name blanked: a mutated default argument changes only that line
            lines = src[node.lineno - 1:node.end_lineno]
            funcs[node.name] = [lines[0].replace(node.name, "f", 1)] + lines[1:]
    lines = []
    for full in names:
        short = full.rsplit(".", 1)[-1]
        orig = funcs.get(short.rsplit("__mutmut_", 1)[0] + "__mutmut_orig")
        if orig is None or short not in funcs:
            lines.append(f"{short}: (source not found)")
            continue
        for d in difflib.unified_diff(orig, funcs[short], lineterm="", n=0):
            if d[:1] in "+-" and not d.startswith(("+++", "---")):
                lines.append(f"{short}  {d.strip()}")
    return lines


if __name__ == "__main__":
    sys.exit(main())
