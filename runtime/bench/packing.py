"""Benchmark of the jammed packers (``grainmech bench packing``).

For each case (grain count N, target mean relative overlap), side by side in one run:

* ``numpy``: :func:`grainmech.runtime.packing.tridisperse` with ``kernel="numpy"``, the packer's
  numpy path (the protocol as it was before the compiled kernels, bit for bit), the reference
  of the 10x goal;
* ``numba``: the same function with ``kernel="numba"`` (:mod:`grainmech.runtime.packing.kernels`,
  the default where numba is installed): the same protocol, solver and tolerances;
* ``numba ladder`` (overlaps below :data:`LADDER_BELOW`): the numba kernel with
  ``protocol="ladder"`` (the pressure search down a ladder of pressures from the quench);
* ``numba quench_tol=0.1`` (up to :data:`MAX_REFERENCE` grains): the numba kernel with the
  ``quench_tol=`` option :data:`QUENCH_OPTION` (the quench stopped at a looser residual);
* ``jax-md FIRE``: ``jax_md.minimize.fire_descent`` (float64, CPU, periodic neighbour list) on the
  same problem: the same radii (the same seed's grains), the packing fraction the numba packer
  ended at, the same energy ``sum (R_a + R_b - r)^2 / 2`` (``soft_sphere`` with ``alpha = 2``,
  ``epsilon = sigma^2``) and the same force tolerance ``max_i |F_i| / mean contact force < tol``,
  checked every ``FIRE_CHUNK`` steps by the packer's own force kernel; started from uniformly
  random centres; jit compilation excluded (a warm-up chunk before the clock starts).

Each packing of ours is built in a child process with a wall-clock budget (a case over budget
is recorded as such, with its lower bound); the child builds a small packing first, so imports
and numba's compilation stay outside the clock.  Each packing is checked with
:func:`grainmech.runtime.packing.packing_diagnostics` (residual, contact number z, rattlers,
connectivity): a fast packing that is not jammed is a failure, not a result.  The JSON records
the machine (cpu, BLAS via threadpoolctl, load average at start and end), the packings' SHA-256,
ratios measured in the same run, and a verdict per goal.  Speed is measured, never asserted.
Only numpy / scipy at import time; jax is imported inside the FIRE runner, and its absence is
recorded, not fatal.

:func:`run_goals` runs the cases of the goals only (:data:`GOAL_CASES`, :data:`GOAL_SPHERE_CASES`; ``python -m
grainmech.runtime.bench.packing goals OUT_DIR [2d | 3d]``), a full run taking about an hour on a loaded
2-core machine.

:func:`bench_spheres` times the 3-D packer (:func:`grainmech.runtime.packing.spheres`, the
default tridisperse sizes) the same way and writes ``packing_3d.json``
(``python -m grainmech.runtime.bench.packing spheres OUT_DIR``).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from grainmech import strict_json

#: (N, overlap) of the goals of the 10x item: under these seconds on the benchmark machine
GOALS = {(100_000, 1e-2): 60.0, (4608, 1e-4): 6.0}
FULL_CASES = ((1152, 1e-2), (1152, 1e-4), (4608, 1e-2), (4608, 1e-4), (100_000, 1e-2))
QUICK_CASES = ((288, 1e-2), (288, 1e-4))
#: the numpy reference and FIRE are skipped above this size (the reference takes 11-15 min at 1e5)
MAX_REFERENCE = 20_000
#: wall-clock budget of one packing (s); the child is stopped beyond it
BUDGET = 600.0
#: the kernels compared (:mod:`grainmech.runtime.packing.kernels`), the reference first
KERNELS = ("numpy", "numba")
#: the cases below this overlap also run protocol="ladder" with the numba kernel (above it the ladder
#: has no stage: the quench ends at an overlap of about 1.4e-2)
LADDER_BELOW = 1e-3
#: the quench_tol= option measured beside the default with the numba kernel (docs/packing.md, "The quench
#: tolerance"), in 2-D up to MAX_REFERENCE grains and in 3-D where a sphere case lists it
QUENCH_OPTION = 0.1
QUENCH_ROW = f"numba quench_tol={QUENCH_OPTION:g}"
FIRE_CHUNK = 500
FIRE_MAX_STEPS = 400_000
SEED = 1
TOL = 1e-6


def _machine() -> dict:
    import scipy
    import scipy.linalg  # noqa: F401  (loads scipy's own BLAS, so threadpoolctl lists it too)

    try:
        import threadpoolctl

        from grainmech.runtime.bench.harness import package_path  # no folder of this machine in the JSON

        blas = [{**{k: d.get(k) for k in ("internal_api", "version", "num_threads")},
                 "filepath": package_path(d.get("filepath", ""))} for d in threadpoolctl.threadpool_info()]
    except ImportError:
        blas = "threadpoolctl not installed"
    return {"cpu_count": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "blas": blas,
            "openblas_coretype_set": "OPENBLAS_CORETYPE" in os.environ,
            "load_average_at_start": [round(x, 2) for x in os.getloadavg()]}


_CHILD = """
import hashlib, json, sys, time
from grainmech.runtime.packing import packing_diagnostics, spheres, tridisperse
kind, kernel, protocol = sys.argv[1], sys.argv[6], sys.argv[7]
n, seed, ov, tol = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
quench_tol = None if sys.argv[8] == "None" else float(sys.argv[8])
build = tridisperse if kind == "disks" else spheres
build(64, 0, overlap=1e-2, kernel=kernel)  # imports and compilation outside the clock
t0, c0 = time.perf_counter(), time.process_time()
a = build(n, seed, overlap=ov, tol=tol, kernel=kernel, protocol=protocol, quench_tol=quench_tol)
t, c = time.perf_counter() - t0, time.process_time() - c0
h = hashlib.sha256(a.centres.tobytes() + a.radii.tobytes() + a.cell.tobytes()).hexdigest()
print(json.dumps({"seconds": t, "cpu_seconds": c, "phi": a.packing_fraction, "sha256": h,
                  "diagnostics": packing_diagnostics(a).to_dict()}))
"""


def run_ours(kind: str, n: int, overlap: float, kernel: str, budget: float, log, protocol: str = "direct",
          quench_tol: float | None = None) -> dict:
    """One packing (``kind`` "disks" or "spheres", ``protocol`` of the pressure search, ``quench_tol`` of
    the quench, None: the default) built in a child process within ``budget`` seconds: ``{"seconds", "cpu_seconds", "phi", "sha256", "diagnostics"}``
    (``cpu_seconds``: the child's CPU time, which a loaded machine inflates less than the wall
    clock), or ``{"over_budget": True}`` / ``{"error"}``."""
    from grainmech.runtime.packing.kernels import HAVE_NUMBA

    if kernel == "numba" and not HAVE_NUMBA:
        return {"error": "numba not installed"}
    root = str(Path(__file__).resolve().parents[2])  # the checkout, so the child imports this code
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", _CHILD, kind, str(n), str(SEED), repr(overlap), repr(TOL), kernel,
                              protocol, repr(quench_tol)],
                             capture_output=True, text=True, timeout=budget, env=env, cwd=root)
    except subprocess.TimeoutExpired:
        log(f"{kind} N={n} overlap={overlap:g} {kernel} {protocol} quench_tol={quench_tol}: over the budget of {budget:g} s")
        return {"seconds": None, "over_budget": True, "budget_seconds": budget}
    if out.returncode != 0:
        return {"error": (out.stderr.strip().splitlines() or ["failed"])[-1]}
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["wall_seconds_with_imports"] = time.perf_counter() - t0
    rep = res["diagnostics"]
    log(f"{kind} N={n} overlap={overlap:g} {kernel} {protocol} quench_tol={quench_tol}: {res['seconds']:.2f} s, "
        f"phi={rep['phi']:.4f}, "
        f"z={rep['z']:.3f}, rattlers {rep['n_rattlers']}, residual {rep['max_residual']:.2e}")
    return res


def _fire(radii: np.ndarray, phi: float, log) -> dict:
    """jax-md FIRE from random centres at packing fraction ``phi``, to the packer's tolerance."""
    try:
        import jax

        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp
        from jax_md import energy, minimize, space
    except Exception as exc:  # not installed, or does not import: recorded in the JSON
        return {"error": f"jax-md unavailable: {type(exc).__name__}: {exc}"}
    from grainmech.runtime.assembly import Assembly
    from grainmech.runtime.packing import TRIDISPERSE_RADII, packing_diagnostics
    from grainmech.runtime.packing.jammed import box_side
    from grainmech.runtime.packing.soft import Soft, soft_state

    n = radii.size
    L = box_side(radii, phi)
    species = np.searchsorted(np.array(TRIDISPERSE_RADII), radii)
    Rs = np.array(TRIDISPERSE_RADII)
    sigma = Rs[:, None] + Rs[None, :]
    displacement, shift = space.periodic(L)
    neighbor_fn, energy_fn = energy.soft_sphere_neighbor_list(
        displacement, L, species=jnp.array(species), sigma=jnp.array(sigma), epsilon=jnp.array(sigma**2),
        alpha=2.0, dr_threshold=0.3 * float(Rs.min()))
    init, apply = minimize.fire_descent(energy_fn, shift)
    rng = np.random.Generator(np.random.PCG64(SEED + 1))
    x0 = jnp.array(rng.random((n, 2)) * L)

    @jax.jit
    def chunk(state, nbrs):
        def body(_, sn):
            s, nb = sn
            s = apply(s, neighbor=nb)
            return s, nb.update(s.position)
        return jax.lax.fori_loop(0, FIRE_CHUNK, body, (state, nbrs))

    soft = Soft(radii, L)

    def residual(x):
        F, delta, sig, _ = soft.forces(np.asarray(x))
        return soft_state(F, delta, sig).residual

    nbrs = neighbor_fn.allocate(x0)
    state = init(x0, neighbor=nbrs)
    jax.block_until_ready(chunk(state, nbrs))  # compile (excluded from the time)
    t0 = time.perf_counter()
    steps, res = 0, float("inf")
    while steps < FIRE_MAX_STEPS:
        state, nbrs = chunk(state, nbrs)
        if bool(nbrs.did_buffer_overflow):
            nbrs = neighbor_fn.allocate(state.position)
            continue
        steps += FIRE_CHUNK
        res = residual(state.position)
        if res < TOL:
            break
    t = time.perf_counter() - t0
    x = np.mod(np.asarray(state.position), L)
    x[x >= L] = 0.0
    rep = packing_diagnostics(Assembly(centres=x, radii=radii, cell=np.diag([L, L]), name="fire"))
    log(f"  jax-md FIRE: {t:.2f} s, {steps} steps, residual {res:.2e}")
    return {"seconds": t, "steps": steps, "converged": res < TOL, "residual_all_grains": res,
            "diagnostics": rep.to_dict(), "jax": jax.__version__}


def _quality_ok(d: dict) -> bool:
    rep = d["diagnostics"]
    return bool(rep["connected"] and rep["max_residual"] < 2 * TOL and 3.9 < rep["z"] < 4.8
                and rep["n_rattlers"] < 0.1 * rep["n_grains"])


def bench_packing(quick: bool = False, log=print, cases=None, budget: float = BUDGET) -> dict:
    """Run every case with both kernels and FIRE; return the JSON document (see the module docstring)."""
    from grainmech.runtime.packing import TRIDISPERSE_RADII, tridisperse_counts

    cases = cases or (QUICK_CASES if quick else FULL_CASES)
    machine = _machine()
    rows = []
    for n, ov in cases:
        row = {"n_grains": n, "overlap": ov, "tol": TOL, "seed": SEED}
        for kernel in KERNELS:
            if kernel == "numpy" and n > MAX_REFERENCE:
                row[kernel] = {"skipped": f"above {MAX_REFERENCE} grains (the reference takes 11-15 min at 1e5)"}
                continue
            row[kernel] = r = run_ours("disks", n, ov, kernel, budget, log)
            if "diagnostics" in r:
                r["jammed"] = _quality_ok(r)
        if ov < LADDER_BELOW and n <= MAX_REFERENCE:
            row["numba ladder"] = r = run_ours("disks", n, ov, "numba", budget, log, protocol="ladder")
            if "diagnostics" in r:
                r["jammed"] = _quality_ok(r)
            t_l, t_d = r.get("seconds"), row["numba"].get("seconds")
            row["speedup_ladder_vs_direct"] = t_d / t_l if t_l and t_d else None
        if n <= MAX_REFERENCE:
            row[QUENCH_ROW] = r = run_ours("disks", n, ov, "numba", budget, log, quench_tol=QUENCH_OPTION)
            if "diagnostics" in r:
                r["jammed"] = _quality_ok(r)
            t_q, t_d = r.get("seconds"), row["numba"].get("seconds")
            row["speedup_quench_option_vs_default"] = t_d / t_q if t_q and t_d else None
        done = [row[k] for k in reversed(KERNELS) if "phi" in row[k]]
        if n <= MAX_REFERENCE and done:
            # the seed's grains, drawn as tridisperse draws them
            rng = np.random.Generator(np.random.PCG64(SEED))
            radii = rng.permutation(np.repeat(np.array(TRIDISPERSE_RADII), tridisperse_counts(n)))
            row["jax-md FIRE"] = _fire(radii, done[0]["phi"], log)
        else:
            row["jax-md FIRE"] = {"skipped": f"above {MAX_REFERENCE} grains" if done else "no packing of ours"}
        t = row["numba"].get("seconds")
        t_ref, t_fire = row["numpy"].get("seconds"), row["jax-md FIRE"].get("seconds")
        row["speedup_vs_numpy"] = t_ref / t if t and t_ref else None
        row["speedup_vs_fire"] = t_fire / t if t and t_fire else None
        rows.append(row)
    goals = []
    for (n, ov), limit in GOALS.items():
        goals.append(verdict(f"N={n} at overlap {ov:g} in < {limit:g} s", limit, budget,
                              next((r["numba"] for r in rows if r["n_grains"] == n and r["overlap"] == ov), None)))
    machine["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    return {"schema": "grainmech-bench/1", "benchmark": "packing", "quick": quick, "machine": machine,
            "cases": rows, "goals": goals}


def verdict(goal: str, limit: float, budget: float, r: dict | None) -> dict:
    """A goal's verdict from the row of the packer that serves it (None: not run)."""
    if r is None or "error" in r:
        return {"goal": goal, "verdict": "not run"}
    if r.get("over_budget"):
        return {"goal": goal, "measured_seconds": f"> {budget:g}", "verdict": "fail"}
    ok = r["seconds"] < limit and r["jammed"]
    return {"goal": goal, "measured_seconds": r["seconds"], "jammed": r["jammed"], "verdict": "pass" if ok else "fail"}


def run(quick: bool = False, out_dir: Path | str = "bench-results", log=print) -> Path:
    """Entry of ``grainmech bench packing``: run :func:`bench_packing`, write ``out_dir/packing.json``
    atomically, return its path."""
    from grainmech.atomic import atomic_write_text

    doc = bench_packing(quick=quick, log=log)
    path = Path(out_dir) / "packing.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, strict_json.dumps(doc, indent=1) + "\n")


#: (N, overlap) of the 3-D goal (issue: a jammed packing of 1e4 spheres under 2 min; the overlap is
#: not named, so both the default 1e-4 and 1e-2 are measured)
GOALS_3D = {(10_000, 1e-2): 120.0, (10_000, 1e-4): 120.0}
#: (N, overlap, kernels): the numpy reference only where it fits its budget
SPHERE_CASES = ((500, 1e-4, KERNELS), (2000, 1e-4, ("numba",)), (10_000, 1e-2, ("numba",)),
                (10_000, 1e-4, ("numba",)))
SPHERE_CASES_QUICK = ((100, 1e-3, KERNELS),)
#: wall-clock budget of one 3-D case (s); the child is stopped beyond it
SPHERE_BUDGET = BUDGET


def sphere_quality_ok(rep: dict) -> bool:
    """Jammed (mechanically stable): connected, forces balanced to the tolerance, at least one contact more
    than the isostatic count of the load-bearing spheres (Goodrich, Liu & Nagel 2012), frictionless z of at
    least the isostatic bound, fewer than 10 % rattlers.  Whether it is also at the jamming onset is
    :func:`sphere_at_onset`: a packing compressed to overlap 1e-2 is jammed with z ~ 7.5."""
    n_live = rep["n_grains"] - rep["n_rattlers_frictionless"]
    return bool(rep["connected"] and rep["max_residual"] < 2 * TOL and rep["excess_contacts"] >= 1
                and 6.0 - 4.0 / max(n_live, 1) <= rep["z_frictionless"]
                and rep["n_rattlers_frictionless"] < 0.1 * rep["n_grains"])


def sphere_at_onset(rep: dict) -> bool:
    """Near the jamming onset: frictionless z within 0.6 of the isostatic 6 (``z - 6`` grows as
    ``(phi - phi_J)^(1/2)``, O'Hern et al. 2003: overlap 1e-4 gives z ~ 6.1, overlap 1e-2 z ~ 7.5)."""
    return bool(rep["z_frictionless"] < 6.6)


def bench_spheres(quick: bool = False, log=print, cases=None, budget: float = SPHERE_BUDGET) -> dict:
    """Time :func:`~grainmech.runtime.packing.spheres` per case and kernel in a child process (imports
    and compilation outside the clock: the child times the call itself); return the JSON document."""
    cases = cases or (SPHERE_CASES_QUICK if quick else SPHERE_CASES)
    machine = _machine()
    rows = []
    for n, ov, kernels in cases:
        for kernel in kernels:
            row = {"n_grains": n, "overlap": ov, "kernel": kernel, "tol": TOL, "seed": SEED, "budget_seconds": budget}
            if kernel == QUENCH_ROW:  # the numba kernel with the quench_tol= option
                res = run_ours("spheres", n, ov, "numba", budget, log, quench_tol=QUENCH_OPTION)
            else:
                res = run_ours("spheres", n, ov, kernel, budget, log)
            row.update(res)
            if "diagnostics" in res:
                rep = res["diagnostics"]
                row.update(jammed=sphere_quality_ok(rep), at_onset=sphere_at_onset(rep),
                           rattler_fraction=rep["n_rattlers_frictionless"] / n)
            else:
                row.update(jammed=False, at_onset=False)
            rows.append(row)
    goals = []
    for (n, ov), limit in GOALS_3D.items():
        r = next((r for r in rows if r["n_grains"] == n and r["overlap"] == ov and r["kernel"] == "numba"), None)
        goal = verdict(f"N={n} spheres at overlap {ov:g} in < {limit:g} s", limit, budget, r)
        if r is not None and "diagnostics" in r:     # a packing that was not finished is at no onset
            goal["at_onset"] = r["at_onset"]
        # the quench_tol= option beside it, for the record (the verdict is the default protocol's)
        q = next((r for r in rows if r["n_grains"] == n and r["overlap"] == ov and r["kernel"] == QUENCH_ROW), None)
        if q is not None:
            goal["with_quench_tol_option"] = {"quench_tol": QUENCH_OPTION, "measured_seconds": q.get("seconds"),
                                              "jammed": q["jammed"]}
        goals.append(goal)
    machine["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    return {"schema": "grainmech-bench/1", "benchmark": "packing-3d", "quick": quick, "machine": machine,
            "cases": rows, "goals": goals}


def _summary_form(doc: dict) -> dict:
    """The record in the form `grainmech bench` reads from every JSON of its folder for the summary
    (as its harness writes the 2-D record): the harness's machine description (the module's own,
    with the load averages of the run, as ``machine_detail``) and the goals by name."""
    from grainmech.runtime.bench.harness import machine_info
    from grainmech.runtime.bench.summary import goals_by_name

    doc = dict(doc)
    doc["machine_detail"] = detail = doc.pop("machine")
    doc["machine"] = {**machine_info(), "load_average_at_start": detail["load_average_at_start"]}
    doc["goals"] = goals_by_name(doc["goals"])
    return doc


def run_spheres(quick: bool = False, out_dir: Path | str = "bench-results", log=print) -> Path:
    """Run :func:`bench_spheres`, write ``out_dir/packing_3d.json`` atomically (goals by name, the
    summary's form), return its path."""
    from grainmech.atomic import atomic_write_text

    doc = _summary_form(bench_spheres(quick=quick, log=log))
    path = Path(out_dir) / "packing_3d.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, strict_json.dumps(doc, indent=1) + "\n")


#: the cases of the goals only (a full run takes an hour on a loaded 2-core machine): 2-D the two goal
#: cases, 3-D the goal size at both overlaps, the quench_tol= option beside the default at 1e-2
GOAL_CASES = tuple(GOALS)
GOAL_SPHERE_CASES = ((10_000, 1e-2, ("numba", QUENCH_ROW)), (10_000, 1e-4, ("numba",)))


def run_goals(out_dir: Path | str = "bench-results", log=print, dims=(2, 3)) -> list[Path]:
    """The goal cases of the disk (``2`` in ``dims``: :data:`GOAL_CASES`) and sphere (``3``:
    :data:`GOAL_SPHERE_CASES`) benchmarks, written as ``packing.json`` (the harness's form, as
    ``grainmech bench packing`` writes it) and ``packing_3d.json``; returns the paths."""
    paths = []
    if 2 in dims:
        paths.append(_run_goals_2d(out_dir, log))
    if 3 in dims:
        from grainmech.atomic import atomic_write_text

        doc3 = _summary_form(bench_spheres(log=log, cases=GOAL_SPHERE_CASES))
        paths.append(atomic_write_text(Path(out_dir) / "packing_3d.json",
                                       strict_json.dumps(doc3, indent=1) + "\n"))
    return paths


def _run_goals_2d(out_dir, log) -> Path:
    from grainmech.runtime.bench.harness import machine_info, write_into
    from grainmech.runtime.bench.summary import harness_record

    tic = time.perf_counter()
    machine = machine_info()
    res = bench_packing(log=log, cases=GOAL_CASES)
    doc = harness_record("packing", res, machine, time.perf_counter() - tic,
                         "python -m grainmech.runtime.bench.packing goals OUT_DIR 2d")
    return write_into(out_dir, "packing", doc)


if __name__ == "__main__":  # python -m grainmech.runtime.bench.packing spheres OUT_DIR [--quick]
    args = sys.argv[1:]
    if args and args[0] == "goals":  # python -m grainmech.runtime.bench.packing goals OUT_DIR [2d | 3d]
        dims = (2,) if "2d" in args[2:] else (3,) if "3d" in args[2:] else (2, 3)
        print(run_goals(out_dir=args[1] if len(args) > 1 else "bench-results", dims=dims))
        raise SystemExit(0)
    if not args or args[0] != "spheres":
        raise SystemExit("usage: python -m grainmech.runtime.bench.packing spheres|goals OUT_DIR [--quick]")
    print(run_spheres(quick="--quick" in args, out_dir=next((a for a in args[1:] if a != "--quick"), "bench-results")))
