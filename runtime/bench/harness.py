"""The shared harness of ``grainmech bench``: machine and BLAS description, timing, JSON/PNG output,
fresh child processes with their own peak memory.

Every benchmark module (:mod:`.derive`, :mod:`.closed_forms`, :mod:`.identify`, :mod:`.solvers`)
measures through these functions; :mod:`.summary` runs them and digests their JSON.  Every JSON
holds ``machine`` (cpu count and model, Python / numpy / scipy versions, the BLAS libraries
loaded and their threads from threadpoolctl, or ``numpy.show_config``, whether
``OPENBLAS_CORETYPE`` is set, the load average), the number of repeats behind each median, ratios
measured in the same run, and which optional paths ran.  Speed is measured, never asserted.

Only numpy at import time; sympy, mpmath, matplotlib and the optional solvers are imported inside
the functions that need them.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import grainmech

from grainmech import strict_json

BENCHMARKS = ("derive", "closed-forms", "identify", "solvers", "closed-forms-3d", "packing", "dispersion", "ensemble",
              "identify-3d", "spectral", "models")
SCHEMA = "grainmech-bench/1"
#: Paper's grain-pair constants (Section 4): K_n = 2 K_s = 17.5 kN/mm.
K_N, K_S = 17.5, 8.75
#: The folder that holds the ``grainmech`` package (a checkout's root, or site-packages): children run with it on
#: their path, so they import the same grainmech as the parent.
REPO_ROOT = Path(grainmech.__file__).resolve().parents[1]


def blas_info() -> dict:
    """The BLAS libraries loaded in this process, with threads, via threadpoolctl (else numpy.show_config)."""
    try:
        import threadpoolctl
    except ImportError:
        threadpoolctl = None
    if threadpoolctl is not None:
        libs = [{k: (package_path(v) if k == "filepath" else v) for k, v in d.items()
                 if k in ("user_api", "internal_api", "prefix", "filepath", "version", "num_threads",
                          "threading_layer", "architecture")}
                for d in threadpoolctl.threadpool_info()]
        return {"source": "threadpoolctl " + threadpoolctl.__version__, "libraries": libs}
    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg.get("Build Dependencies", {}).get("blas", {})
        return {"source": "numpy.show_config (threadpoolctl not installed: threads unknown)",
                "libraries": [{"name": blas.get("name"), "version": blas.get("version"),
                               "openblas configuration": blas.get("openblas configuration")}]}
    except Exception as exc:  # pragma: no cover - very old numpy
        return {"source": f"unavailable ({exc})", "libraries": []}


def package_path(path: str) -> str:
    """A library's file below ``site-packages/`` (or its bare name): which copy it is, without this
    machine's folders."""
    p = str(path).replace("\\", "/")
    for marker in ("site-packages/", "dist-packages/"):
        if marker in p:
            return marker + p.rsplit(marker, 1)[1]
    return p.rsplit("/", 1)[-1]


def blas_line(machine: dict) -> str:
    """Every BLAS library loaded, in words: API, version, kernels, threads, threading layer, file."""
    blas = machine.get("blas", {})
    parts = []
    for d in blas.get("libraries", []):
        if d.get("user_api", "blas") != "blas":
            continue
        threads = d.get("num_threads")
        bits = [d.get("architecture") and f"{d['architecture']} kernels",
                threads is not None and f"{threads} thread{'s' if threads != 1 else ''}",
                d.get("threading_layer") and f"{d['threading_layer']} threading",
                d.get("filepath") or d.get("name")]
        desc = ", ".join(str(b) for b in bits if b)
        parts.append(f"{d.get('internal_api', d.get('name'))} {d.get('version')} ({desc})")
    if not parts:
        return f"unknown ({blas.get('source', 'no BLAS information')})"
    where = "" if str(blas.get("source", "")).startswith("threadpoolctl") else f" [{blas.get('source')}]"
    core = "OPENBLAS_CORETYPE set" if machine.get("openblas_coretype_set") else "OPENBLAS_CORETYPE not set"
    return "; ".join(parts) + where + f"; {core}"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _mem_total_gb() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    return None


def optional_packages() -> dict:
    """Which optional packages are importable here (the paths that can run)."""
    out = {}
    for name, mod in (("matplotlib", "matplotlib"), ("threadpoolctl", "threadpoolctl"),
                      ("scikit-sparse (CHOLMOD)", "sksparse.cholmod"), ("pyamg", "pyamg"), ("mpmath", "mpmath")):
        try:
            m = __import__(mod, fromlist=["_"])
            top = sys.modules[mod.split(".")[0]]
            out[name] = getattr(top, "__version__", "installed")
            del m
        except Exception:
            out[name] = None
    return out


def machine_info() -> dict:
    import scipy

    try:  # load CHOLMOD's BLAS too, so threadpoolctl lists it beside numpy's
        import sksparse.cholmod  # noqa: F401
    except Exception:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    env = {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS",
                                          "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    return {
        "cpu_count": os.cpu_count(), "cpu_model": _cpu_model(), "memory_gb": _mem_total_gb(),
        "platform": platform.platform(), "python": platform.python_version(),
        "numpy": np.__version__, "scipy": scipy.__version__,
        "blas": blas_info(), "optional": optional_packages(),
        "openblas_coretype_set": env["OPENBLAS_CORETYPE"] is not None, "environment": env,
        "load_average_at_start": None if load is None else [round(x, 2) for x in load],
        "note": "a shared virtual machine: read times as medians on a possibly noisy host",
    }


def timed(fn, repeats: int) -> dict:
    """Run ``fn`` ``repeats`` times: ``{"median": s, "min": s, "times": [...], "repeats": n}``."""
    times = []
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return {"median": float(np.median(times)), "min": float(min(times)), "times": [float(t) for t in times],
            "repeats": len(times)}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else str(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def write_json(path: Path, doc: dict) -> Path:
    """Write ``doc`` as JSON through a temporary file in the same folder and ``os.replace`` (atomic)."""
    from grainmech.atomic import atomic_write_text

    return atomic_write_text(path, strict_json.dumps(_jsonable(doc), indent=1) + "\n")


def write_into(out, name: str, doc: dict) -> Path:
    """``out/<name>.json`` (the folder made if needed), written by :func:`write_json`."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    return write_json(folder / f"{name}.json", doc)


def module_main(run) -> None:
    """``python -m <benchmark> [OUT] [--quick]``: ``run(OUT or None, quick=...)``, then its goals as JSON."""
    args = [a for a in sys.argv[1:] if a != "--quick"]
    r = run(args[0] if args else None, quick="--quick" in sys.argv[1:])
    print(json.dumps(r["goals"], indent=1))


def pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        return plt
    except Exception:
        return None


def save_png(fig, path: Path) -> Path:
    """``fig.savefig`` to a temporary file, then rename (atomic)."""
    from grainmech.atomic import atomic_write

    return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110, bbox_inches="tight"))


def fit_exponent(n, t, lo=1e3, hi=1e5) -> dict | None:
    """Least squares ``log t = a + p log N`` over ``lo <= N <= hi``."""
    n, t = np.asarray(n, dtype=float), np.asarray(t, dtype=float)
    sel = (n >= lo * 0.999) & (n <= hi * 1.001) & np.isfinite(t) & (t > 0)
    if sel.sum() < 2:
        return None
    p, a = np.polyfit(np.log(n[sel]), np.log(t[sel]), 1)
    return {"exponent": float(p), "n_points": int(sel.sum()), "range": [float(n[sel].min()), float(n[sel].max())]}


def run_child(task: dict, timeout: float = 3600.0) -> dict:
    """Run ``_child_main`` on ``task`` in a fresh Python; return its JSON result plus the child's peak RSS.

    The peak RSS is the child's VmHWM (``/proc/self/status``, reset by exec), read by the child
    itself; where that is unavailable, ``ru_maxrss`` of the rusage ``os.wait4`` returns, which
    on Linux also counts the parent's peak at fork.  A child that fails or times out returns
    ``{"error": ...}``.
    """
    fd, out = tempfile.mkstemp(prefix="grainmech-bench-", suffix=".json")
    os.close(fd)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [sys.executable, "-c", "import sys; from grainmech.runtime.bench.harness import _child_main; _child_main(sys.argv[1:])",
           json.dumps(task), out]
    t0 = time.perf_counter()
    errf = tempfile.TemporaryFile()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=errf, env=env, cwd=str(REPO_ROOT))
    deadline = time.monotonic() + timeout
    status, usage, timed_out = None, None, False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            proc.kill()
            _, status, usage = os.wait4(proc.pid, 0)
            timed_out = True
            break
        time.sleep(0.02)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    try:
        res = json.loads(Path(out).read_text()) if Path(out).stat().st_size else {}
    except (OSError, ValueError):
        res = {}
    finally:
        if os.path.exists(out):
            os.unlink(out)
    if proc.returncode != 0 or timed_out or not res:
        errf.seek(0)
        tail = errf.read().decode(errors="replace").strip().splitlines()[-6:]
        res = dict(res, error=("timed out after %.0f s" % timeout) if timed_out else
                   f"exit {proc.returncode}: " + " | ".join(tail))
    errf.close()
    # The child's own high-water mark (VmHWM, reset by exec) when it could read it: ru_maxrss of a
    # child keeps the *parent's* peak across fork + exec on Linux (measured: every child of a
    # 1.7 GB parent reported 1687 MB), so it is only the fallback
    if res.get("vm_hwm_mb"):
        res["peak_rss_mb"], res["peak_rss_source"] = res["vm_hwm_mb"], "child's /proc/self/status VmHWM"
    else:
        res["peak_rss_mb"] = usage.ru_maxrss / 1024.0  # Linux: kB
        res["peak_rss_source"] = "os.wait4 ru_maxrss (includes the parent's peak at fork)"
    res["child_wall_s"] = wall
    return res


def vm_hwm_mb() -> float | None:
    """Peak resident set of this process since its exec, from ``/proc/self/status`` (Linux), in MB."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0  # kB
    except (OSError, ValueError, IndexError):
        pass
    return None


def _child_main(argv) -> None:
    task = json.loads(argv[0])
    kind = task.pop("kind")
    import importlib

    # kind -> (module, function); imported here, in the child, so the harness imports no benchmark
    module, func = {"derive": ("derive", "_child_derive"), "identify": ("identify", "_child_identify"),
                    "solver": ("solvers", "_child_solver"), "integrate": ("derive", "_child_integrate")}[kind]
    fn = getattr(importlib.import_module(f"grainmech.runtime.bench.{module}"), func)
    res = fn(**task)
    import resource

    res["self_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["vm_hwm_mb"] = vm_hwm_mb()
    Path(argv[1]).write_text(json.dumps(_jsonable(res)))


def suptitle(fig, text: str, fontsize: float = 8, **kw):
    """``fig.suptitle(text)`` wrapped to the figure's width (the machine line names every BLAS library and
    runs past the edge of a figure on one line): about 0.55 em per character at ``fontsize`` points."""
    import textwrap

    width = max(20, int(fig.get_figwidth() * 72 / (0.55 * fontsize)))
    return fig.suptitle(textwrap.fill(text, width), fontsize=fontsize, **kw)


def machine_line(res: dict) -> str:
    m = res.get("machine", {})
    return f"{m.get('cpu_count')} cores, {m.get('cpu_model', '')}; BLAS: {blas_line(m)}"
