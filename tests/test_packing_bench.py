"""The sphere-packing benchmark's record (speed is measured there, never asserted here)."""

import json

from grainmech.runtime.bench import packing as bench
from grainmech.runtime.packing.kernels import HAVE_NUMBA


def test_sphere_benchmark_records_quality_and_budget(tmp_path, monkeypatch):
    kernel = "numba" if HAVE_NUMBA else "numpy"  # one kernel: a compiled child costs a minute on a loaded host
    monkeypatch.setattr(bench, "SPHERE_CASES_QUICK", ((64, 1e-3, (kernel,)),))
    path = bench.run_spheres(quick=True, out_dir=tmp_path, log=lambda *a: None)
    doc = json.loads(path.read_text())
    assert path.name == "packing_3d.json" and doc["benchmark"] == "packing-3d"
    (row,) = doc["cases"]
    assert row["kernel"] == kernel
    rep = row["diagnostics"]
    assert rep["dim"] == 3 and rep["n_grains"] == 64 and len(row["sha256"]) == 64
    # the verdict follows the stated jamming checks of the record itself: mechanically stable (jammed), and
    # separately near the onset (z within 0.6 of isostatic)
    n_live = 64 - rep["n_rattlers_frictionless"]
    assert row["jammed"] == (rep["connected"] and rep["max_residual"] < 2e-6 and rep["excess_contacts"] >= 1
                             and 6 - 4 / n_live <= rep["z_frictionless"]
                             and rep["n_rattlers_frictionless"] < 6.4)
    assert row["at_onset"] == (rep["z_frictionless"] < 6.6)
    # a compressed packing (z 7.5 at overlap 1e-2) is jammed but not at the onset; one short of isostatic is not
    dense = dict(rep, z_frictionless=7.5)
    assert bench.sphere_quality_ok(dense) == row["jammed"] and not bench.sphere_at_onset(dense)
    assert not bench.sphere_quality_ok(dict(rep, z_frictionless=6.0 - 4.0 / n_live - 1e-9))
    assert not bench.sphere_quality_ok(dict(rep, excess_contacts=0))
    assert row["rattler_fraction"] == rep["n_rattlers_frictionless"] / 64
    # by name, in the form the summary of `grainmech bench` reads (pass: None when not run)
    assert doc["goals"] == {"N=10000 spheres at overlap 0.01 in < 120 s": {"pass": None},
                            "N=10000 spheres at overlap 0.0001 in < 120 s": {"pass": None}}
    from grainmech.runtime.bench.summary import summary_markdown

    assert "N=10000 spheres at overlap 0.01 in < 120 s" in summary_markdown({"packing_3d": doc})
    assert doc["machine"]["load_average_at_start"] == doc["machine_detail"]["load_average_at_start"]
    assert "load_average_at_end" in doc["machine_detail"] and "libraries" in doc["machine"]["blas"]
    # a case beyond its wall-clock budget is recorded, not waited for, and fails its goal
    over = bench.bench_spheres(cases=((10_000, 1e-4, ("numpy",)),), budget=0.01, log=lambda *a: None)
    assert over["cases"][0]["over_budget"] and over["cases"][0]["jammed"] is False
    assert bench.verdict("g", 120.0, 0.01, over["cases"][0]) == {"goal": "g", "measured_seconds": "> 0.01",
                                                                  "verdict": "fail"}


def test_a_kernel_that_is_not_installed_is_recorded_not_run(monkeypatch):
    from grainmech.runtime.packing import kernels

    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)
    row = bench.run_ours("spheres", 64, 1e-3, "numba", 10.0, log=lambda *a: None)
    assert row == {"error": "numba not installed"}
    assert bench.verdict("g", 120.0, 600.0, row) == {"goal": "g", "verdict": "not run"}


def test_a_ladder_row_is_the_ladder_packing_of_the_seed():
    # the child builds the packing the protocol names: its SHA-256 against the packing built here
    import hashlib

    from grainmech.runtime.packing import tridisperse

    row = bench.run_ours("disks", 64, 1e-4, "numpy", 300.0, log=lambda *a: None, protocol="ladder")
    a = tridisperse(64, bench.SEED, overlap=1e-4, tol=bench.TOL, protocol="ladder")
    assert row["sha256"] == hashlib.sha256(a.centres.tobytes() + a.radii.tobytes() + a.cell.tobytes()).hexdigest()
    assert row["sha256"] != bench.run_ours("disks", 64, 1e-4, "numpy", 300.0, log=lambda *a: None)["sha256"]
    assert 0 < row["cpu_seconds"] and row["diagnostics"]["max_residual"] < 2 * bench.TOL


def test_a_quench_option_row_is_the_packing_of_that_quench_tol():
    # the child passes quench_tol= through: its SHA-256 against the packing built here with that option,
    # and not the default's
    import hashlib

    from grainmech.runtime.packing import tridisperse

    row = bench.run_ours("disks", 64, 1e-4, "numpy", 300.0, log=lambda *a: None, quench_tol=bench.QUENCH_OPTION)
    a = tridisperse(64, bench.SEED, overlap=1e-4, tol=bench.TOL, quench_tol=bench.QUENCH_OPTION)
    b = tridisperse(64, bench.SEED, overlap=1e-4, tol=bench.TOL)
    digest = [hashlib.sha256(p.centres.tobytes() + p.radii.tobytes() + p.cell.tobytes()).hexdigest() for p in (a, b)]
    assert row["sha256"] == digest[0] != digest[1]
    assert row["diagnostics"]["max_residual"] < 2 * bench.TOL
