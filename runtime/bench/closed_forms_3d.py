"""Benchmark of the 3-D closed forms (``generated/closed_forms_3d.py``, ``generated/harmonics_3d.py``).

Two goals of the 3-D issue, measured side by side in one run (speed is measured, never asserted):

* ``derive``: the isotropic 3-D derivation (``grainmech.derive.codegen_3d.isotropic_forms``) and
  its code generation (``render``) under 2 s, each repeat in a fresh Python process (no cache
  warm); the imports of sympy/jinja2 and of the derive package are timed apart.  The harmonics
  module's derivation and rendering is timed too (information, no goal).
* ``evaluate``: all 3-D tensors (``C_M`` [6, 6], ``C_m`` [9, 9], ``A_g``, ``A_u`` [27, 27] and
  ``C_M_tensor`` [3]*4; ``A_g_tensor``/``A_u_tensor`` are views of ``A_g``/``A_u``) for ``n_sets``
  parameter sets within 5x of the time to write them: allocating and filling arrays of the same
  shapes.  1e6 sets of all tensors are 12.6 GB, so they are evaluated in blocks of ``block`` sets
  (each block's outputs dropped before the next), and the write floor is measured over the same
  blocks; the ratio is the median over repeats of (generated time) / (write time), each repeat
  timing write, isotropic and harmonics in turn.

``run(out=None, quick=False, log=print)`` returns the result dict and, with ``out`` (a folder),
writes ``out/closed_forms_3d.json`` atomically.  ``python -m grainmech.runtime.bench.closed_forms_3d
[OUT] [--quick]`` does the same from the command line.  Imports only numpy at import time.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

NAME = "closed_forms_3d"
SHAPES = {"C_M": (6, 6), "C_m": (9, 9), "A_g": (27, 27), "A_u": (27, 27), "C_M_tensor": (3, 3, 3, 3)}
GOAL_DERIVE_S = 2.0
GOAL_RATIO = 5.0

_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import sympy, jinja2
t1 = time.perf_counter()
from grainmech.derive import codegen_3d
t2 = time.perf_counter()
which = sys.argv[1]
if which == "isotropic":
    forms, spec = codegen_3d.isotropic_forms, codegen_3d.isotropic_spec
else:
    forms, spec = codegen_3d.harmonic_forms, codegen_3d.harmonics_spec
forms()
t3 = time.perf_counter()
text = codegen_3d.render(spec())
t4 = time.perf_counter()
print(json.dumps({"import_sympy_jinja2_s": t1 - t0, "import_derive_s": t2 - t1, "derive_s": t3 - t2,
                  "render_s": t4 - t3, "derive_render_s": t4 - t2, "lines": len(text.splitlines())}))
"""


def _machine() -> dict:
    info = {"python": platform.python_version(), "numpy": np.__version__, "cpu_count": os.cpu_count(),
            "platform": platform.platform(), "cpu": platform.processor(),
            "OPENBLAS_CORETYPE_set": "OPENBLAS_CORETYPE" in os.environ}
    try:
        info["loadavg"] = list(os.getloadavg())
    except OSError:
        pass
    try:
        import threadpoolctl

        info["blas"] = {"source": "threadpoolctl " + threadpoolctl.__version__,
                        # the library's file name only: no paths of the machine in the results
                        "libraries": [{**{k: d.get(k) for k in ("internal_api", "version", "num_threads")},
                                       "library": Path(d.get("filepath") or "").name}
                                      for d in threadpoolctl.threadpool_info()]}
    except ImportError:
        info["blas"] = {"source": "threadpoolctl not installed"}
    return info


def _root_env() -> dict:
    import grainmech

    env = dict(os.environ)
    root = str(Path(list(grainmech.__path__)[0]).resolve().parent)
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return env


def bench_derive(repeats: int, log=print) -> dict:
    """Fresh-process timings of the 3-D derivation + rendering (isotropic and harmonics)."""
    out = {}
    env = _root_env()
    for which in ("isotropic", "harmonics"):
        runs = []
        for _ in range(repeats if which == "isotropic" else max(1, repeats // 3)):
            p = subprocess.run([sys.executable, "-c", _CHILD, which], capture_output=True, text=True, env=env,
                               timeout=600)
            if p.returncode:
                raise RuntimeError(f"derive child failed: {p.stderr[-2000:]}")
            runs.append(json.loads(p.stdout))
        out[which] = {"runs": runs, "repeats": len(runs),
                      **{f"{k}_median": float(np.median([r[k] for r in runs]))
                         for k in ("import_sympy_jinja2_s", "import_derive_s", "derive_s", "render_s",
                                   "derive_render_s")}}
        log(f"3-D derive {which}: derive + render {out[which]['derive_render_s_median']:.3f} s "
            f"(imports {out[which]['import_sympy_jinja2_s_median'] + out[which]['import_derive_s_median']:.2f} s)")
    iso = out["isotropic"]
    out["goal"] = {"what": f"isotropic 3-D derivation and code generation under {GOAL_DERIVE_S} s",
                   "value_s": iso["derive_render_s_median"], "pass": iso["derive_render_s_median"] < GOAL_DERIVE_S,
                   "fresh_process_with_imports_s": iso["derive_render_s_median"] + iso["import_sympy_jinja2_s_median"]
                   + iso["import_derive_s_median"]}
    return out


def _params(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    p = {k: rng.uniform(0.5, 2.0, n) for k in ("k_n", "k_s", "G", "G_t", "l", "N_p")}
    return p


def _all(mod, p, **kw):
    a = (p["k_n"], p["k_s"], p["l"], p["N_p"])
    return [mod.C_M(*a, **kw), mod.C_m(*a, **kw), mod.A_g(*a, **kw), mod.A_u(p["G"], p["G_t"], p["l"], p["N_p"], **kw),
            mod.C_M_tensor(*a, **kw)]


def _write(n: int) -> None:
    for shp in SHAPES.values():
        a = np.empty((n,) + shp)
        a.fill(1.0)


def bench_evaluate(n_sets: int, block: int, repeats: int, log=print) -> dict:
    from grainmech.generated import closed_forms_3d as iso
    from grainmech.generated import harmonics_3d as harm

    block = min(block, n_sets)
    n_blocks = math.ceil(n_sets / block)
    p = _params(block)
    rng = np.random.default_rng(1)
    coeffs = {c: rng.uniform(-0.05, 0.05, block) for c in harm.COEFFICIENTS}
    # agreement: the harmonics module with all coefficients 0 is the isotropic one
    small = {k: v[:64] for k, v in p.items()}
    agree = max(float(np.max(np.abs(a - b)) / np.max(np.abs(b))) for a, b in zip(_all(harm, small), _all(iso, small)))

    def over_blocks(fn):
        t0 = time.perf_counter()
        for _ in range(n_blocks):
            r = fn()
            del r
        return time.perf_counter() - t0

    times = {"write": [], "isotropic": [], "harmonics": []}
    for rep in range(repeats):
        times["write"].append(over_blocks(lambda: _write(block)))
        times["isotropic"].append(over_blocks(lambda: _all(iso, p)))
        times["harmonics"].append(over_blocks(lambda: _all(harm, p, **coeffs)))
        log(f"3-D evaluate repeat {rep + 1}/{repeats}: write {times['write'][-1]:.2f} s, isotropic "
            f"{times['isotropic'][-1]:.2f} s, harmonics {times['harmonics'][-1]:.2f} s ({n_sets} sets)")
    ratios = {k: [t / w for t, w in zip(times[k], times["write"])] for k in ("isotropic", "harmonics")}
    res = {"n_sets": n_sets, "block": block, "n_blocks": n_blocks, "repeats": repeats,
           "bytes_per_set": int(8 * sum(np.prod(s) for s in SHAPES.values())), "tensors": list(SHAPES),
           "chunk": {"isotropic": iso.CHUNK, "harmonics": harm.CHUNK},
           "times_s": times, "median_s": {k: float(np.median(v)) for k, v in times.items()},
           "ratio_over_write": {k: float(np.median(v)) for k, v in ratios.items()},
           "ratio_over_write_per_repeat": ratios, "agreement_harmonics0_vs_isotropic": agree}
    res["goal"] = {"what": f"all 3-D tensors for {n_sets} parameter sets within {GOAL_RATIO}x of the time to "
                           "write them",
                   "ratio_isotropic": res["ratio_over_write"]["isotropic"],
                   "ratio_harmonics": res["ratio_over_write"]["harmonics"],
                   "pass": max(res["ratio_over_write"].values()) <= GOAL_RATIO}
    return res


def run(out=None, quick: bool = False, log=print) -> dict:
    """Both parts; ``out``: folder to write ``closed_forms_3d.json`` into (atomically)."""
    res = {"schema": "grainmech-bench/1", "benchmark": NAME, "quick": quick, "machine": _machine()}
    res["derive"] = bench_derive(repeats=2 if quick else 5, log=log)
    res["evaluate"] = bench_evaluate(n_sets=20_000 if quick else 1_000_000, block=20_000 if quick else 100_000,
                                     repeats=2 if quick else 3, log=log)
    res["goals"] = {"derive": res["derive"]["goal"], "evaluate": res["evaluate"]["goal"]}
    if out is not None:
        from grainmech.runtime.bench.harness import write_into

        write_into(out, NAME, res)
    return res


if __name__ == "__main__":
    from grainmech.runtime.bench.harness import module_main

    module_main(run)
