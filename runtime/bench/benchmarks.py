"""Benchmarks of run time against error (``grainmech bench``).

Four benchmarks, each written as one JSON file (and a PNG plot when matplotlib is
importable) into an output folder, every file atomically (temporary file + rename):

* ``derive``: the exact derivation of eqs. (29)-(31) + code generation (fresh process per
  repeat, so no ``lru_cache`` is warm) against the same entries done with
  ``sympy.integrate`` over t; and the generated functions for many parameter sets against
  ``sympy.lambdify`` of the raw expressions, per-entry ``scipy.integrate.quad`` and the
  time to merely write output arrays of the same shapes.
* ``closed-forms``: generated closed forms (``generated/fourier_2d`` with the exact von
  Mises harmonics of ``grainmech.derive.density``) against lambdify and against trapezoid /
  Gauss-Legendre quadrature with n points and ``scipy.integrate.quad``: time for many
  parameter sets against the max relative error to a 30-digit mpmath reference.
* ``identify``: ``grainmech.runtime.mechanics.identify.identify`` on jammed tridisperse packings (Section 4.2,
  288 to 1e5 grains, built once and cached; 1e6 grains as the 1e5 packing tiled 2 x 5),
  each size and tensor set in a fresh subprocess whose peak RSS is its own VmHWM
  (tracemalloc misses C allocations; a child's ``ru_maxrss`` keeps the parent's peak);
  the error of the RVE (Hill-averaged) tensors against the largest assembly; the fitted
  exponent of time in N.
* ``solvers``: the condensed system ``K_ff`` of the paper's boundary mode with its 15
  right-hand sides (3 + 4 + 8 load parameters), on the same packings: the runtime's
  ``Factor`` once for all cases against the same factorisation made anew per load case (the
  paper's route) and against plain ``spsolve`` per case, SuperLU with MMD_AT_PLUS_A against
  COLAMD, CHOLMOD (scikit-sparse, optional) and CG with a smoothed-aggregation AMG
  preconditioner (pyamg, optional); time against residual.

``summary.md`` in the output folder digests every goal of every JSON there.

Every JSON holds ``machine`` (cpu count and model, Python / numpy / scipy versions, the
BLAS libraries loaded and their threads from threadpoolctl, or ``numpy.show_config``,
whether ``OPENBLAS_CORETYPE`` is set, the load average), the number of repeats behind each
median, ratios measured in the same run, and which optional paths ran.  Speed is
measured, never asserted.

This module imports only numpy / scipy at import time; sympy, mpmath, matplotlib and the
optional solvers are imported inside the functions that need them.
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
import warnings
from pathlib import Path

import grainmech

import numpy as np

BENCHMARKS = ("derive", "closed-forms", "identify", "solvers")
SCHEMA = "grainmech-bench/1"
#: Paper's grain-pair constants (Section 4): K_n = 2 K_s = 17.5 kN/mm.
K_N, K_S = 17.5, 8.75
#: The folder that holds the ``grainmech`` package (a checkout's root, or site-packages): children run with it on
#: their path, so they import the same grainmech as the parent.
REPO_ROOT = Path(grainmech.__file__).resolve().parents[1]


# =============================================================================================
# machine, timing, output
# =============================================================================================

def blas_info() -> dict:
    """The BLAS libraries loaded in this process, with threads, via threadpoolctl (else numpy.show_config)."""
    try:
        import threadpoolctl
    except ImportError:
        threadpoolctl = None
    if threadpoolctl is not None:
        libs = [{k: v for k, v in d.items() if k in ("user_api", "internal_api", "prefix", "filepath", "version",
                                                     "num_threads", "threading_layer", "architecture")}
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

    return atomic_write_text(path, json.dumps(_jsonable(doc), indent=1, allow_nan=False) + "\n")


def _pyplot():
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


def _fit_exponent(n, t, lo=1e3, hi=1e5) -> dict | None:
    """Least squares ``log t = a + p log N`` over ``lo <= N <= hi``."""
    n, t = np.asarray(n, dtype=float), np.asarray(t, dtype=float)
    sel = (n >= lo * 0.999) & (n <= hi * 1.001) & np.isfinite(t) & (t > 0)
    if sel.sum() < 2:
        return None
    p, a = np.polyfit(np.log(n[sel]), np.log(t[sel]), 1)
    return {"exponent": float(p), "n_points": int(sel.sum()), "range": [float(n[sel].min()), float(n[sel].max())]}


# =============================================================================================
# subprocess runner: each size in a fresh process, peak RSS from wait4
# =============================================================================================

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
    cmd = [sys.executable, "-c", "import sys; from grainmech.runtime.bench.benchmarks import _child_main; _child_main(sys.argv[1:])",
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


def _vm_hwm_mb() -> float | None:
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
    fn = {"derive": _child_derive, "identify": _child_identify, "solver": _child_solver,
          "integrate": _child_integrate}[kind]
    res = fn(**task)
    import resource

    res["self_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["vm_hwm_mb"] = _vm_hwm_mb()
    Path(argv[1]).write_text(json.dumps(_jsonable(res)))


# =============================================================================================
# 1. derive
# =============================================================================================

def _child_derive(which: str) -> dict:
    t0 = time.perf_counter()
    import jinja2  # noqa: F401
    import sympy  # noqa: F401
    t1 = time.perf_counter()
    from grainmech.derive import codegen
    t2 = time.perf_counter()
    spec = codegen.isotropic_spec() if which == "isotropic" else codegen.fourier_spec()
    t3 = time.perf_counter()
    text = codegen.render(spec)
    t4 = time.perf_counter()
    return {"import_sympy_jinja2_s": t1 - t0, "import_derive_s": t2 - t1, "derive_s": t3 - t2, "render_s": t4 - t3,
            "derive_render_s": t4 - t2, "lines": len(text.splitlines())}


def _independent_integrands():
    """The integrands of eqs. (29)-(31) written directly in sympy cos(t), sin(t) (not via grainmech.derive.average).

    Returns ``(t, entries)``: ``entries`` maps ``("C", idx)``, ``("A_g", idx)``, ``("A_u", idx)`` of the
    full-index tensors to ``integrand * xi`` for the isotropic density.
    """
    import itertools

    import sympy as sp

    t = sp.Symbol("t", real=True)
    k_n, k_s, k_ns, G = sp.symbols("k_n k_s k_ns G", real=True)
    l, N_p = sp.symbols("l N_p", positive=True)
    n = (sp.cos(t), sp.sin(t))
    s = (-sp.sin(t), sp.cos(t))
    K = [[k_n * n[i] * n[j] + k_s * s[i] * s[j] + k_ns * (n[i] * s[j] + s[i] * n[j]) for j in range(2)]
         for i in range(2)]
    eps = lambda i, j: (j - i) if i != j else 0  # noqa: E731  e_ij3, 0-based
    out = {}
    for i, j, k, m in itertools.product(range(2), repeat=4):
        out[("C", (i, j, k, m))] = l**2 * N_p * K[i][k] * n[j] * n[m]
    for i, j, k, m, p, q in itertools.product(range(2), repeat=6):
        out[("A_g", (i, j, k, m, p, q))] = l**4 * N_p / 4 * K[i][m] * n[j] * n[k] * n[p] * n[q]
        out[("A_u", (i, j, k, m, p, q))] = l**2 * N_p * G * eps(m, p) * eps(i, j) * n[k] * n[q]
    return t, out


def _child_integrate(which: str, max_entries: int | None, seed: int = 0, expand: bool = True) -> dict:
    """sympy.integrate over t of every (or a sample of) full-index entry, timed, checked against derive."""
    import random

    import sympy as sp

    from grainmech.derive import codegen
    from grainmech.derive.average import HARMONIC_SYMBOLS

    t, entries = _independent_integrands()
    xi = 1 / (2 * sp.pi)
    if which == "fourier":
        xi = xi * (1 + sum(HARMONIC_SYMBOLS[m][0] * sp.cos(m * t) + HARMONIC_SYMBOLS[m][1] * sp.sin(m * t)
                           for m in (2, 4, 6)))
    keys = list(entries)
    nonzero = [k for k in keys if entries[k] != 0]
    sample = keys
    if max_entries is not None and max_entries < len(nonzero):
        # a spread over the three tensors, deterministic
        rng = random.Random(seed)
        per = {name: [k for k in keys if k[0] == name and entries[k] != 0] for name in ("C", "A_g", "A_u")}
        sample = []
        while len(sample) < max_entries:
            for name in ("C", "A_g", "A_u"):
                if len(sample) < max_entries and per[name]:
                    sample.append(per[name].pop(rng.randrange(len(per[name]))))
    forms = codegen.isotropic_forms() if which == "isotropic" else codegen.fourier_forms()
    table = {"C": forms.C_tensor, "A_g": forms.A_g_tensor, "A_u": forms.A_u_tensor}
    times, mismatches = [], 0
    syms = sorted(set().union(*(sp.sympify(e).free_symbols for e in entries.values())) - {t}, key=str)
    syms += [s for m in (2, 4, 6) for s in HARMONIC_SYMBOLS[m]]
    rng = random.Random(1)
    point = {s: sp.Rational(rng.randint(1, 97), rng.randint(1, 13)) for s in syms}
    for key in sample:
        f = sp.expand(entries[key] * xi) if expand else entries[key] * xi
        t0 = time.perf_counter()
        val = sp.integrate(f, (t, 0, 2 * sp.pi))
        times.append(time.perf_counter() - t0)
        expected = sp.sympify(table[key[0]][key[1]])
        if sp.nsimplify(sp.simplify((val - expected).subs(point))) != 0:
            mismatches += 1
    total = float(sum(times))
    sampled = len(sample) < len(keys)
    return {"which": which, "expand": expand, "n_entries_total": len(keys), "n_entries_nonzero": len(nonzero),
            "n_entries_timed": len(sample),
            "timed_s": total, "extrapolated_total_s": total * len(nonzero) / max(1, len(sample)) if sampled else total,
            "extrapolated": sampled, "mismatches_vs_derive": mismatches,
            "note": ("integrand expanded, then " if expand else "integrand as written (not expanded), ")
                    + "sympy.integrate(f, (t, 0, 2*pi)) per full-index entry (16 of C, 64 of A^g, 64 of A^u: the "
                    "entries the derivation produces); a sample is drawn from the nonzero entries and scaled to "
                    "their number (zero integrands cost nothing)"}


def _random_params(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    k_n = rng.uniform(1.0, 30.0, n)
    k_s = k_n * rng.uniform(0.05, 1.0, n)
    k_ns = np.sqrt(k_n * k_s) * rng.uniform(-0.5, 0.5, n)
    return {"k_n": k_n, "k_s": k_s, "k_ns": k_ns, "G": rng.uniform(0.0, 1.0, n),
            "l": rng.uniform(0.02, 0.06, n), "N_p": rng.uniform(200.0, 2000.0, n)}


SHAPES = {"C_M": (3, 3), "C_m": (4, 4), "A_g": (8, 8), "A_u": (8, 8)}


def _generated_all(mod, p, sl=slice(None), **harm):
    h = {k: v[sl] if np.ndim(v) else v for k, v in harm.items()}
    return {"C_M": mod.C_M(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "C_m": mod.C_m(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "A_g": mod.A_g(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "A_u": mod.A_u(p["G"][sl], p["l"][sl], p["N_p"][sl], **h)}


def _write_baseline(n: int) -> None:
    """Allocate and fill arrays of the four output shapes: the floor of any evaluation."""
    for shp in SHAPES.values():
        a = np.empty((n,) + shp)
        a.fill(1.0)


def _chunked_generated(mod, p, n, chunk=8192, **harm):
    out = {k: np.empty((n,) + s) for k, s in SHAPES.items()}
    for i in range(0, n, chunk):
        sl = slice(i, min(n, i + chunk))
        r = _generated_all(mod, p, sl, **harm)
        for k in out:
            out[k][sl] = r[k]
    return out


def _lambdified(forms, fourier: bool):
    """``sympy.lambdify`` of each raw (not CSE'd) matrix entry; returns an evaluator filling [n, r, c] arrays."""
    import sympy as sp

    from grainmech.derive import tensors as T
    from grainmech.derive.average import HARMONIC_SYMBOLS

    hs = [s for m in (2, 4, 6) for s in HARMONIC_SYMBOLS[m]] if fourier else []
    argk = [T.k_n, T.k_s, T.k_ns, T.l, T.N_p] + hs
    argu = [T.G, T.l, T.N_p] + hs
    funcs = {}
    for name, M in forms.matrices().items():
        args = argu if name == "A_u" else argk
        items = [(i, j, sp.lambdify(args, M[i, j], "numpy", cse=False))
                 for i in range(M.rows) for j in range(M.cols) if M[i, j] != 0]
        funcs[name] = (name == "A_u", items)

    def evaluate(p, harm, n):
        hv = [harm[str(s)] for s in hs]
        out = {}
        for name, (is_u, items) in funcs.items():
            a = np.zeros((n,) + SHAPES[name])
            args = ([p["G"], p["l"], p["N_p"]] if is_u else [p["k_n"], p["k_s"], p["k_ns"], p["l"], p["N_p"]]) + hv
            for i, j, f in items:
                a[:, i, j] = f(*args)
            out[name] = a
        return out

    return evaluate


# ---- numeric integrands (for quadrature), independent of grainmech.derive.average and generated/ ---------

def integrand_basis(t: np.ndarray) -> dict:
    """Integrands of eqs. (29)-(31) at angles ``t`` [n], split by constant, packed as the conventions' matrices.

    Returns ``{("C_M", "k_n"): [n, 3, 3], ..., ("A_u", "G"): [n, 8, 8]}``: the matrix of
    ``K_ik n_j n_l`` (C), ``K_il n_j n_k n_m n_n / 4`` (A^g) with ``K`` the part of eq. (34)
    multiplying ``k_n``, ``k_s`` or ``k_ns``, and ``e_lm e_ij n_k n_n`` (A^u).  The prefactors
    ``l^2 N_p`` (C, A^u), ``l^4 N_p`` (A^g) and the density are left out.
    """
    from grainmech.derive import notation

    t = np.atleast_1d(np.asarray(t, dtype=float))
    n = np.stack([np.cos(t), np.sin(t)], -1)
    s = np.stack([-np.sin(t), np.cos(t)], -1)
    parts = {"k_n": np.einsum("ti,tj->tij", n, n), "k_s": np.einsum("ti,tj->tij", s, s),
             "k_ns": np.einsum("ti,tj->tij", n, s) + np.einsum("ti,tj->tij", s, n)}
    out = {}
    for kname, Kp in parts.items():
        C = np.einsum("tik,tj,tl->tijkl", Kp, n, n)
        out[("C_M", kname)] = notation.C_M_matrix(C)
        out[("C_m", kname)] = notation.C_m_matrix(C)
        Ag = np.einsum("til,tj,tk,tm,tn->tijklmn", Kp, n, n, n, n) / 4.0
        out[("A_g", kname)] = notation.A_matrix(Ag)
    eps = np.array([[0.0, 1.0], [-1.0, 0.0]])
    Au = np.einsum("lm,ij,tk,tn->tijklmn", eps, eps, n, n)
    out[("A_u", "G")] = notation.A_matrix(Au)
    return out


BASIS_KEYS = [(name, k) for name in ("C_M", "C_m", "A_g") for k in ("k_n", "k_s", "k_ns")] + [("A_u", "G")]


def _basis_matrix(t: np.ndarray) -> np.ndarray:
    b = integrand_basis(t)
    return np.concatenate([b[key].reshape(len(t), -1) for key in BASIS_KEYS], axis=1)  # [n, 331]


def _combine(Y: np.ndarray, p: dict, sl) -> dict:
    """Tensor values from basis integrals ``Y`` [m, 331] and the constants of the sets ``sl``."""
    out, col = {}, 0
    m = Y.shape[0]
    l2 = p["l"][sl] ** 2 * p["N_p"][sl]
    l4 = p["l"][sl] ** 4 * p["N_p"][sl]
    for name in ("C_M", "C_m", "A_g"):
        size = int(np.prod(SHAPES[name]))
        acc = np.zeros((m, size))
        for k in ("k_n", "k_s", "k_ns"):
            acc += p[k][sl][:, None] * Y[:, col:col + size]
            col += size
        pref = l4 if name == "A_g" else l2
        out[name] = (pref[:, None] * acc).reshape((m,) + SHAPES[name])
    out["A_u"] = ((p["G"][sl] * l2)[:, None] * Y[:, col:col + 64]).reshape((m, 8, 8))
    return out


def _xi_values(t: np.ndarray, kappa: float | None, t0: np.ndarray) -> np.ndarray:
    """Density at angles ``t`` [n] for each set's orientation ``t0`` [m]: [m, n]."""
    if kappa is None:
        return np.full((t0.shape[0], t.shape[0]), 1.0 / (2 * np.pi))
    from scipy.special import ive

    # exp(kappa cos 2(t - t0)) / (2 pi I0(kappa)) = exp(kappa (cos - 1)) / (2 pi ive(0, kappa)); the cosine
    # by angle addition (two outer products) instead of one cos per (set, node), so the baseline is not
    # slowed by a cost the fixed rule does not need
    c = np.multiply.outer(np.cos(2.0 * t0), np.cos(2.0 * t))
    c += np.multiply.outer(np.sin(2.0 * t0), np.sin(2.0 * t))
    c -= 1.0
    c *= kappa
    np.exp(c, out=c)
    c *= 1.0 / (2 * np.pi * ive(0, kappa))
    return c


def quadrature_rule(rule: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on [0, 2 pi): 'trapezoid' (periodic, equal weights) or 'gauss' (Gauss-Legendre)."""
    if rule == "trapezoid":
        return 2 * np.pi * np.arange(n) / n, np.full(n, 2 * np.pi / n)
    x, w = np.polynomial.legendre.leggauss(n)
    return np.pi * (x + 1.0), np.pi * w


def quadrature_all(rule: str, n_points: int, p: dict, m: int, kappa, t0, chunk: int = 16384) -> dict:
    """The four tensors of ``m`` parameter sets by an ``n_points`` quadrature rule, vectorised.

    Per chunk: density values [chunk, n] times the weights, one BLAS product with the basis
    [n, 331] of :func:`integrand_basis`, then the constants.  Exploits only the linearity of
    the integrands in the constants, not their closed form.
    """
    t, w = quadrature_rule(rule, n_points)
    basis = _basis_matrix(t)
    out = {k: np.empty((m,) + s) for k, s in SHAPES.items()}
    for i in range(0, m, chunk):
        sl = slice(i, min(m, i + chunk))
        X = _xi_values(t, kappa, t0[sl]) * w[None, :]
        r = _combine(X @ basis, p, sl)
        for k in out:
            out[k][sl] = r[k]
    return out


DEGREE = {"C_M": 4, "C_m": 4, "A_g": 6, "A_u": 2}
_COEFS: dict = {}


def monomial_coefficients() -> dict:
    """Exact monomial coefficients of every integrand of :func:`integrand_basis`.

    The integrands are homogeneous polynomials in (cos t, sin t) of degree 4 (C), 6 (A^g) and
    2 (A^u): ``sum_q c_q cos^(d-q) sin^q``.  ``c`` comes from a Vandermonde solve at d + 1
    angles, rounded to the dyadic rationals (multiples of 1/1024) that it must be; returns
    ``{key: [d + 1, entries] float array}`` (exact binary values).
    """
    if not _COEFS:
        for key in BASIS_KEYS:
            d = DEGREE[key[0]]
            tt = np.linspace(0.1, 1.4, d + 1)
            V = np.stack([np.cos(tt) ** (d - q) * np.sin(tt) ** q for q in range(d + 1)], 1)
            c = np.linalg.solve(V, integrand_basis(tt)[key].reshape(d + 1, -1))
            cr = np.round(c * 1024) / 1024
            if np.max(np.abs(c - cr)) > 1e-9:
                raise AssertionError("integrand coefficients are not dyadic rationals")
            _COEFS[key] = cr
    return _COEFS


def quad_all(p: dict, idx: np.ndarray, kappa, t0) -> tuple[dict, float]:
    """Per-entry ``scipy.integrate.quad`` of every matrix entry (153 per set) for the sets ``idx``; (values, s).

    Each entry's integrand is a scalar Python function (its monomial expansion times xi), as
    a careful user of quad would write it; ``epsabs=0, epsrel=1e-13, limit=200``, breakpoints
    at the von Mises peaks.
    """
    import math as m_

    from scipy.integrate import quad
    from scipy.special import ive

    coefs = monomial_coefficients()
    out = {k: np.zeros((len(idx),) + s) for k, s in SHAPES.items()}
    t_start = time.perf_counter()
    for r, i in enumerate(idx):
        pts = None
        if kappa is None:
            xi = lambda tt: 1.0 / (2 * m_.pi)  # noqa: E731
        else:
            tz, norm = float(t0[i]), 2 * m_.pi * float(ive(0, kappa))
            xi = lambda tt, tz=tz, norm=norm: m_.exp(kappa * (m_.cos(2.0 * (tt - tz)) - 1.0)) / norm  # noqa: E731
            pts = sorted({float(np.mod(tz, np.pi)), float(np.mod(tz, np.pi) + np.pi)})
        for name, shp in SHAPES.items():
            d = DEGREE[name]
            ks = ("G",) if name == "A_u" else ("k_n", "k_s", "k_ns")
            c = sum(p[k][i] * coefs[(name, k)] for k in ks)  # [d+1, entries]
            pref = p["l"][i] ** (4 if name == "A_g" else 2) * p["N_p"][i]
            for e in range(c.shape[1]):
                terms = [(float(c[q, e]), d - q, q) for q in range(d + 1) if c[q, e] != 0.0]

                def f(tt, terms=terms):
                    co, si = m_.cos(tt), m_.sin(tt)
                    return sum(cf * co ** a * si ** b for cf, a, b in terms) * xi(tt)
                with warnings.catch_warnings():  # epsrel 1e-13 is at round-off: quad says so; the error is measured
                    warnings.simplefilter("ignore")
                    val = quad(f, 0.0, 2 * m_.pi, points=pts, epsabs=0.0, epsrel=1e-13, limit=200)[0]
                out[name][r].flat[e] = pref * val
    return out, time.perf_counter() - t_start


def reference_all(p: dict, idx: np.ndarray, kappa, t0, dps: int = 30) -> dict:
    """High-precision reference of the four tensors for the sets ``idx``.

    The exact monomial coefficients of :func:`monomial_coefficients` combined with the
    moments ``int cos^p sin^q xi dt`` computed by ``mpmath.quad`` at ``dps`` digits
    (breakpoints at the density's peaks).  Independent of ``derive`` and ``generated``.
    """
    import mpmath as mp

    mp.mp.dps = dps
    coefs = monomial_coefficients()
    out = {k: np.zeros((len(idx),) + s) for k, s in SHAPES.items()}
    two_pi = 2 * mp.pi
    for r, i in enumerate(idx):
        if kappa is None:
            xi = lambda x: 1 / two_pi  # noqa: E731
            pts = [0, mp.pi / 2, mp.pi, 3 * mp.pi / 2, two_pi]
        else:
            K = mp.mpf(kappa)
            tz = mp.mpf(float(t0[i]))
            norm = two_pi * mp.besseli(0, K) * mp.exp(-K)
            xi = lambda x, K=K, tz=tz, norm=norm: mp.exp(K * (mp.cos(2 * (x - tz)) - 1)) / norm  # noqa: E731
            pts = [tz + j * mp.pi / 2 for j in range(5)]  # peaks at tz and tz + pi are breakpoints
        mom = {}
        for d in (2, 4, 6):
            for q in range(d + 1):
                mom[(d - q, q)] = mp.quad(lambda x: mp.cos(x) ** (d - q) * mp.sin(x) ** q * xi(x), pts)
        l, Np = mp.mpf(float(p["l"][i])), mp.mpf(float(p["N_p"][i]))
        for name, shp in SHAPES.items():
            ks = ("G",) if name == "A_u" else ("k_n", "k_s", "k_ns")
            d = DEGREE[name]
            pref = (l**4 if name == "A_g" else l**2) * Np
            size = int(np.prod(shp))
            vals = [mp.mpf(0)] * size
            for k in ks:
                cf = coefs[(name, k)]
                kk = mp.mpf(float(p[k][i]))
                for e in range(size):
                    vals[e] += kk * mp.fsum(mp.mpf(float(cf[q, e])) * mom[(d - q, q)]
                                            for q in range(d + 1) if cf[q, e] != 0)
            out[name][r] = np.array([float(pref * v) for v in vals]).reshape(shp)
    return out


def max_rel_error(vals: dict, ref: dict, rows=None) -> float:
    """max over sets and the four tensors of ``max|X - X_ref| / max|X_ref|`` (per tensor, per set)."""
    worst = 0.0
    for k in SHAPES:
        v = vals[k] if rows is None else vals[k][rows]
        r = ref[k]
        scale = np.max(np.abs(r.reshape(len(r), -1)), axis=1)
        err = np.max(np.abs((v - r).reshape(len(r), -1)), axis=1) / np.where(scale > 0, scale, 1.0)
        worst = max(worst, float(np.max(err)))
    return worst


def bench_derive(quick: bool = False, log=print) -> dict:
    import sympy

    from grainmech.derive import codegen

    reps = 1 if quick else 3
    res: dict = {"benchmark": "derive", "quick": quick}
    # (a) derivation + code generation, fresh process each repeat (no warm lru_cache)
    for which in ("isotropic", "fourier"):
        runs = [run_child({"kind": "derive", "which": which}, timeout=600) for _ in range(reps)]
        ok = [r for r in runs if "error" not in r]
        if not ok:
            res[f"derive_{which}"] = {"error": runs[0].get("error")}
            continue
        res[f"derive_{which}"] = {
            "repeats": len(ok),
            **{f"{k}_median": float(np.median([r[k] for r in ok]))
               for k in ("import_sympy_jinja2_s", "import_derive_s", "derive_s", "render_s", "derive_render_s")},
            "fresh_process_total_median_s": float(np.median([r["import_sympy_jinja2_s"] + r["import_derive_s"]
                                                             + r["derive_render_s"] for r in ok])),
        }
        log(f"derive {which}: derive+render {res[f'derive_{which}']['derive_render_s_median']:.3f} s")
    # (b) sympy.integrate of the same entries (fresh process; a sample, extrapolated, where stated)
    iso_entries = 6 if quick else None
    res["sympy_integrate_isotropic"] = run_child({"kind": "integrate", "which": "isotropic",
                                                  "max_entries": iso_entries}, timeout=3000)
    res["sympy_integrate_isotropic_as_written"] = run_child({"kind": "integrate", "which": "isotropic",
                                                             "max_entries": 3 if quick else None, "expand": False},
                                                            timeout=3000)
    if quick:
        res["sympy_integrate_fourier"] = {"skipped": "not run with --quick (about 20-40 s per entry)"}
    else:
        res["sympy_integrate_fourier"] = run_child({"kind": "integrate", "which": "fourier", "max_entries": 3},
                                                   timeout=3000)
    for which, key in (("isotropic", "isotropic"), ("fourier", "fourier"), ("isotropic", "isotropic_as_written")):
        d, s = res.get(f"derive_{which}", {}), res.get(f"sympy_integrate_{key}", {})
        if "derive_render_s_median" in d and "extrapolated_total_s" in s:
            s["ratio_sympy_integrate_over_derive_render"] = s["extrapolated_total_s"] / d["derive_render_s_median"]
    # (c) the generated functions for many parameter sets
    import grainmech.generated.closed_forms_2d as iso_mod
    import grainmech.generated.fourier_2d as four_mod

    n = 20_000 if quick else 1_000_000
    r_eval = 2 if quick else 5
    p = _random_params(n, seed=0)
    rng = np.random.default_rng(7)
    harm = {h: rng.uniform(-0.15, 0.15, n) for h in ("a2", "b2", "a4", "b4", "a6", "b6")}
    ev: dict = {"n_sets": n, "repeats": r_eval, "tensors": list(SHAPES),
                "output_bytes": int(n * sum(np.prod(s) for s in SHAPES.values()) * 8)}
    ev["write_baseline"] = timed(lambda: _write_baseline(n), r_eval)
    ev["generated_isotropic"] = timed(lambda: _generated_all(iso_mod, p), r_eval)
    ev["generated_fourier"] = timed(lambda: _generated_all(four_mod, p, **harm), r_eval)
    ev["generated_isotropic_chunked_8192"] = timed(lambda: _chunked_generated(iso_mod, p, n), r_eval)
    ev["generated_fourier_chunked_8192"] = timed(lambda: _chunked_generated(four_mod, p, n, **harm), r_eval)
    lam_iso = _lambdified(codegen.isotropic_forms(), fourier=False)
    lam_four = _lambdified(codegen.fourier_forms(), fourier=True)
    ev["lambdify_isotropic"] = timed(lambda: lam_iso(p, {}, n), max(1, r_eval // 2))
    ev["lambdify_fourier"] = timed(lambda: lam_four(p, harm, n), max(1, r_eval // 2))
    n_quad = 1 if quick else 8
    idx = np.arange(n_quad)
    qv, qs = quad_all(p, idx, None, np.zeros(n))
    ev["quad_isotropic"] = {"n_sets_timed": n_quad, "entries_per_set": int(sum(np.prod(s) for s in SHAPES.values())),
                            "timed_s": qs, "extrapolated_s": qs * n / n_quad, "extrapolated": True,
                            "note": "scipy.integrate.quad per matrix entry (epsrel 1e-13), timed on a subsample of "
                                    "parameter sets and scaled linearly to n_sets"}
    gv = _generated_all(iso_mod, p, slice(0, n_quad))
    lv = lam_iso({k: v[:n_quad] for k, v in p.items()}, {}, n_quad)
    ev["agreement_generated_vs_quad"] = max_rel_error(gv, qv)
    ev["agreement_lambdify_vs_generated"] = max_rel_error(lv, gv)
    base = ev["write_baseline"]["median"]
    ev["ratios"] = {
        "generated_isotropic_over_write": ev["generated_isotropic"]["median"] / base,
        "generated_fourier_over_write": ev["generated_fourier"]["median"] / base,
        "generated_isotropic_chunked_over_write": ev["generated_isotropic_chunked_8192"]["median"] / base,
        "lambdify_isotropic_over_generated": ev["lambdify_isotropic"]["median"] / ev["generated_isotropic"]["median"],
        "lambdify_fourier_over_generated": ev["lambdify_fourier"]["median"] / ev["generated_fourier"]["median"],
        "quad_over_generated_isotropic": ev["quad_isotropic"]["extrapolated_s"] / ev["generated_isotropic"]["median"],
    }
    res["evaluation"] = ev
    log(f"derive: generated iso {ev['generated_isotropic']['median']:.3f} s for {n} sets; "
        f"write {base:.3f} s; ratio {ev['ratios']['generated_isotropic_over_write']:.2f}")
    # goals
    d_iso, s_iso = res.get("derive_isotropic", {}), res.get("sympy_integrate_isotropic", {})
    goals = {}
    if "derive_render_s_median" in d_iso:
        goals["isotropic_derive_codegen_under_1s"] = {
            "value_s": d_iso["derive_render_s_median"], "pass": d_iso["derive_render_s_median"] < 1.0,
            "note": "derivation + rendering in a fresh process, sympy/jinja2 import excluded "
                    f"(import adds {d_iso['import_sympy_jinja2_s_median']:.2f} s)"}
    if "ratio_sympy_integrate_over_derive_render" in s_iso:
        goals["isotropic_50x_faster_than_sympy_integrate"] = {
            "ratio": s_iso["ratio_sympy_integrate_over_derive_render"],
            "pass": s_iso["ratio_sympy_integrate_over_derive_render"] >= 50,
            "extrapolated": s_iso.get("extrapolated", False),
            "baseline": "sympy.integrate of the expanded integrands (the faster way to call it)",
            "ratio_vs_unexpanded_integrands": res.get("sympy_integrate_isotropic_as_written", {}).get(
                "ratio_sympy_integrate_over_derive_render")}
    goals["four_tensors_within_3x_of_writing_outputs"] = {
        "ratio": ev["ratios"]["generated_isotropic_over_write"],
        "pass": ev["ratios"]["generated_isotropic_over_write"] <= 3.0,
        "ratio_fourier": ev["ratios"]["generated_fourier_over_write"],
        "ratio_chunked": ev["ratios"]["generated_isotropic_chunked_over_write"], "n_sets": n}
    res["goals"] = goals
    res["sympy"] = sympy.__version__
    return res


def plot_derive(res: dict, path: Path, plt) -> Path:
    ev = res["evaluation"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    labels, vals = [], []
    for which in ("isotropic", "fourier"):
        d, s = res.get(f"derive_{which}", {}), res.get(f"sympy_integrate_{which}", {})
        if "derive_render_s_median" in d:
            labels.append(f"{which}\nderive+codegen"); vals.append(d["derive_render_s_median"])
        if "extrapolated_total_s" in s:
            labels.append(f"{which}\nsympy.integrate" + ("*" if s.get("extrapolated") else ""))
            vals.append(s["extrapolated_total_s"])
    ax[0].bar(range(len(vals)), vals, color=["C0", "C3"] * 2)
    ax[0].set_xticks(range(len(vals)), labels, fontsize=8)
    ax[0].set_yscale("log"); ax[0].set_ylabel("seconds"); ax[0].set_title("derivation (* extrapolated)")
    items = [("write outputs", ev["write_baseline"]["median"]),
             ("generated iso", ev["generated_isotropic"]["median"]),
             ("generated iso\nchunked", ev["generated_isotropic_chunked_8192"]["median"]),
             ("generated fourier", ev["generated_fourier"]["median"]),
             ("lambdify iso", ev["lambdify_isotropic"]["median"]),
             ("lambdify fourier", ev["lambdify_fourier"]["median"]),
             ("quad iso*", ev["quad_isotropic"]["extrapolated_s"])]
    ax[1].bar(range(len(items)), [v for _, v in items], color="C0")
    ax[1].set_xticks(range(len(items)), [k for k, _ in items], fontsize=7, rotation=30)
    ax[1].set_yscale("log"); ax[1].set_ylabel("seconds")
    ax[1].set_title(f"C_M, C_m, A_g, A_u for {ev['n_sets']:.0e} parameter sets")
    fig.suptitle(_machine_line(res))
    out = save_png(fig, path)
    plt.close(fig)
    return out


def _machine_line(res: dict) -> str:
    m = res.get("machine", {})
    libs = m.get("blas", {}).get("libraries", [])
    blas = ", ".join(f"{d.get('internal_api', d.get('name'))} {d.get('version')} ({d.get('architecture', '?')})"
                     for d in libs if d.get("user_api", "blas") == "blas")
    return f"{m.get('cpu_count')} cores, {m.get('cpu_model', '')}; BLAS: {blas}"


# =============================================================================================
# 2. closed forms vs quadrature
# =============================================================================================

def bench_closed_forms(quick: bool = False, log=print) -> dict:
    """Time for 1e6 parameter sets (all four tensors) against max relative error.

    Generated closed forms, ``sympy.lambdify``, trapezoid and Gauss-Legendre rules of n points
    (vectorised: one BLAS product per chunk, :func:`quadrature_all`) and per-entry
    ``scipy.integrate.quad`` (timed on a few sets, extrapolated), for the isotropic density and
    von Mises densities of concentration 1, 10, 100, 1000.  The error of every method is
    measured against :func:`reference_all` on ``n_ref`` sets first; then each quadrature rule
    is timed once at 1e6 sets, and the cheapest rule of each family reaching 1e-12 is timed
    ``reps`` times (its median enters the goal).
    """
    import grainmech.generated.closed_forms_2d as iso_mod
    import grainmech.generated.fourier_2d as four_mod
    from grainmech.derive import codegen
    from grainmech.derive.density import von_mises_harmonics

    n = 10_000 if quick else 1_000_000
    n_ref = 1 if quick else 8
    n_quad = 1 if quick else 3
    # 5 repeats: at 1e6 sets the first call of a method often takes 2-4x longer (fresh pages for its
    # 1.2 GB of outputs on this VM), so the median of 3 could land on a slow call
    reps = 1 if quick else 5
    ns = (8, 32, 64) if quick else (8, 16, 24, 32, 40, 48, 56, 64, 96, 128, 192, 256, 384, 512)
    p = _random_params(n, seed=1)
    t0 = np.random.default_rng(3).uniform(0.0, np.pi, n)
    p_ref = {k: v[:n_ref] for k, v in p.items()}
    lam_four = _lambdified(codegen.fourier_forms(), fourier=True)
    write = timed(lambda: _write_baseline(n), reps)
    res: dict = {"benchmark": "closed-forms", "quick": quick, "n_sets": n, "repeats": reps,
                 "n_reference_sets": n_ref, "quadrature_points": list(ns),
                 "error_metric": "max over reference sets and the four tensors of max|X - X_ref| / max|X_ref|",
                 "reference": "mpmath.quad at 30 digits of the moments int cos^p sin^q xi dt (breakpoints at the "
                              "peaks), times the integrands' exact monomial coefficients",
                 "parameter_sets": "random k_n, k_s, k_ns, G, l, N_p and a random orientation t0 per set "
                                   "(von Mises xi = exp(kappa cos 2(t - t0)) / (2 pi I0(kappa)))",
                 "write_baseline": write,
                 "write_baseline_note": "allocating and filling the output arrays of the four tensors (1.22 GB at 1e6 "
                                        "sets): the floor of any method that returns them",
                 "densities": {}}
    idx = np.arange(n_ref)
    densities = (("isotropic", None), ("kappa=1", 1.0), ("kappa=10", 10.0), ("kappa=100", 100.0),
                 ("kappa=1000", 1000.0))
    if quick:  # the goal's density and the isotropic one only
        densities = (densities[0], densities[2])

    def harmonics(kappa, sl):
        a, b = von_mises_harmonics(kappa, t0[sl], m=2, order=6)
        return {f"a{j}": a[:, j] for j in (2, 4, 6)} | {f"b{j}": b[:, j] for j in (2, 4, 6)}

    for label, kappa in densities:
        tic = time.perf_counter()
        ref = reference_all(p, idx, kappa, t0)
        entry: dict = {"kappa": kappa, "reference_s": time.perf_counter() - tic, "methods": []}

        if kappa is None:
            gen = lambda sl=slice(None): _generated_all(iso_mod, p, sl)  # noqa: E731
            gen_label = "generated closed_forms_2d"
        else:
            def gen(sl=slice(None), kappa=kappa):
                return _generated_all(four_mod, {k: v[sl] for k, v in p.items()}, **harmonics(kappa, sl))
            gen_label = "generated fourier_2d + von_mises_harmonics"
            entry["harmonics_only"] = timed(lambda: harmonics(kappa, slice(None)), reps)
        tm = timed(lambda: gen(), reps)
        err = max_rel_error(gen(slice(0, n_ref)), ref)
        entry["methods"].append({"method": "generated", "label": gen_label, "time": tm, "max_rel_error": err})

        def lam(sl=slice(None), kappa=kappa):
            m = len(t0[sl])
            h = ({k: np.zeros(m) for k in ("a2", "b2", "a4", "b4", "a6", "b6")} if kappa is None
                 else harmonics(kappa, sl))
            return lam_four({k: v[sl] for k, v in p.items()}, h, m)
        tl = timed(lambda: lam(), 1)
        entry["methods"].append({"method": "lambdify", "label": "sympy.lambdify of the raw Fourier expressions",
                                 "time": tl, "max_rel_error": max_rel_error(lam(slice(0, n_ref)), ref)})
        # quadrature: errors on the reference sets first, then times at n sets
        errs = {(rule, k): max_rel_error(quadrature_all(rule, k, p_ref, n_ref, kappa, t0[:n_ref]), ref)
                for rule in ("trapezoid", "gauss") for k in ns}
        cheapest = {}
        for rule in ("trapezoid", "gauss"):
            ok = [k for k in ns if errs[(rule, k)] <= 1e-12]
            cheapest[rule] = min(ok) if ok else None
        for rule in ("trapezoid", "gauss"):
            for k in ns:
                r_ = reps if k == cheapest[rule] else 1
                tq = timed(lambda: quadrature_all(rule, k, p, n, kappa, t0), r_)
                entry["methods"].append({"method": rule, "n_points": k, "time": tq, "max_rel_error": errs[(rule, k)]})
        qv, qs = quad_all(p, np.arange(n_quad), kappa, t0)
        entry["methods"].append({"method": "scipy_quad", "label": "scipy.integrate.quad per entry, epsrel 1e-13",
                                 "n_sets_timed": n_quad, "timed_s": qs, "extrapolated": True,
                                 "time": {"median": qs * n / n_quad, "repeats": 1},
                                 "max_rel_error": max_rel_error(qv, {k: v[:n_quad] for k, v in ref.items()})})
        g = entry["methods"][0]
        entry["agreement_generated_vs_quad"] = max_rel_error(gen(slice(0, n_quad)), qv)
        best = None
        for mth in entry["methods"]:
            if mth["method"] in ("trapezoid", "gauss") and mth.get("n_points") == cheapest[mth["method"]]:
                if best is None or mth["time"]["median"] < best["time"]["median"]:
                    best = mth
        if best is not None:
            entry["cheapest_quadrature_at_1e-12"] = {
                "method": best["method"], "n_points": best["n_points"], "time_s": best["time"]["median"],
                "repeats": best["time"]["repeats"], "max_rel_error": best["max_rel_error"],
                "ratio_over_generated": best["time"]["median"] / g["time"]["median"],
                "ratio_over_write_baseline": best["time"]["median"] / write["median"]}
        else:
            entry["cheapest_quadrature_at_1e-12"] = None
        entry["generated_over_write_baseline"] = g["time"]["median"] / write["median"]
        entry["ratio_scipy_quad_over_generated"] = entry["methods"][-1]["time"]["median"] / g["time"]["median"]
        res["densities"][label] = entry
        log(f"closed-forms {label}: generated {g['time']['median']:.3f} s err {g['max_rel_error']:.1e}; "
            f"best quad@1e-12 {entry['cheapest_quadrature_at_1e-12']}")
    k10 = res["densities"]["kappa=10"]
    best = k10["cheapest_quadrature_at_1e-12"]
    res["goals"] = {"generated_100x_faster_than_quadrature_at_1e-12_kappa10": {
        "scipy_quad": {"ratio": k10["ratio_scipy_quad_over_generated"],
                       "pass": k10["ratio_scipy_quad_over_generated"] >= 100,
                       "max_rel_error": k10["methods"][-1]["max_rel_error"]},
        "vectorised_quadrature": None if best is None else {
            "ratio": best["ratio_over_generated"], "pass": best["ratio_over_generated"] >= 100,
            "method": f"{best['method']} n={best['n_points']}",
            "upper_bound_of_any_method_returning_the_tensors": best["ratio_over_write_baseline"],
            "note": "the ratio that a method costing only the output writes would reach against this rule; "
                    "below 100, the goal cannot be met against a BLAS-vectorised fixed rule by any code that "
                    "returns the four tensors"},
        "generated_max_rel_error": k10["methods"][0]["max_rel_error"]}}
    return res


def plot_closed_forms(res: dict, path: Path, plt) -> Path:
    dens = res["densities"]
    fig, axes = plt.subplots(1, len(dens), figsize=(4.2 * len(dens), 4), sharey=True)
    for ax, (label, e) in zip(np.atleast_1d(axes), dens.items()):
        for rule, mk in (("trapezoid", "o-"), ("gauss", "s-")):
            pts = [(m["max_rel_error"], m["time"]["median"], m["n_points"]) for m in e["methods"] if m["method"] == rule]
            x = [max(a, 1e-17) for a, _, _ in pts]
            ax.plot(x, [b for _, b, _ in pts], mk, ms=3, label=rule)
            for a, b, c in pts[::2]:
                ax.annotate(str(c), (max(a, 1e-17), b), fontsize=6)
        for m, mk in (("generated", "*"), ("lambdify", "^"), ("scipy_quad", "x")):
            for r in (r for r in e["methods"] if r["method"] == m):
                ax.plot(max(r["max_rel_error"], 1e-17), r["time"]["median"], mk, ms=10, label=m)
        ax.axvline(1e-12, color="grey", lw=0.5)
        ax.set_xscale("log"); ax.set_yscale("log"); ax.set_title(label); ax.set_xlabel("max relative error")
    np.atleast_1d(axes)[0].set_ylabel(f"seconds for {res['n_sets']:.0e} sets (4 tensors)")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(_machine_line(res) + "   (scipy_quad extrapolated from a subsample)", fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out


# =============================================================================================
# 3. identify, 4. solvers: assemblies
# =============================================================================================

#: Packings of the identify and solver benchmarks: the report's (grainmech.runtime.report.reproduce.OVERLAP, mean
#: overlap 1e-2, z ~ 4.5), seed 1.  At the onset overlap 1e-4 a 1e5 packing would take ~13 h here.
BENCH_OVERLAP = 1e-2
BENCH_SEED = 1
TRI_SIZES = (288, 1152, 4608, 18432, 100_000)
#: 1e6 grains: the 1e5 packing tiled 2 x 5 (grainmech.runtime.assembly.tile), a jammed assembly of 1e6
#: grains in seconds; relaxing one from scratch would take ~3.5 h (packing time ~ N^1.3)
TILED_FROM, TILES = 100_000, (2, 5)


def _packing_file(cache: Path, n: int) -> Path:
    return Path(cache) / f"tridisperse_N{n}_seed{BENCH_SEED}_overlap{BENCH_OVERLAP:g}.npz"


def cached_packing(n: int, cache: Path | None, log=print) -> tuple:
    """``(assembly, info)``: ``tridisperse(n, BENCH_SEED, overlap=BENCH_OVERLAP)``, built once per cache.

    ``info`` has the build time (measured when it was built, in this run or an earlier one:
    ``built_in_this_run`` says which), z, phi and the force residual of
    :func:`grainmech.runtime.packing.packing_diagnostics`.  Files are written atomically, so an
    interrupted build leaves no cache entry.
    """
    from grainmech.runtime.assembly import load, save
    from grainmech.runtime.packing import packing_diagnostics, tridisperse

    f = _packing_file(cache, n) if cache else None
    if f is not None and f.is_file() and f.with_suffix(".json").is_file():
        info = json.loads(f.with_suffix(".json").read_text())
        info["built_in_this_run"] = False
        return load(f), info
    tic = time.perf_counter()
    a = tridisperse(n, BENCH_SEED, overlap=BENCH_OVERLAP)
    sec = time.perf_counter() - tic
    d = packing_diagnostics(a)
    info = {"n_grains": n, "seed": BENCH_SEED, "overlap": BENCH_OVERLAP, "seconds": sec,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "z": float(d.z), "phi": float(d.phi),
            "mean_overlap": float(d.mean_overlap), "residual": float(d.max_residual)}
    if f is not None:
        save(a, f)
        write_json(f.with_suffix(".json"), info)
    log(f"identify: built tridisperse packing N={n} in {sec:.1f} s (z = {d.z:.3f})")
    return a, dict(info, built_in_this_run=True)


def _assembly_for(source: str, n: int, cache_dir: str | None):
    """``'tridisperse'``: the cached packing of ``n`` grains; ``'tiled'``: the 1e5 packing tiled."""
    cache = Path(cache_dir) if cache_dir else None
    if source == "tiled":
        from grainmech.runtime.assembly import tile

        return tile(cached_packing(TILED_FROM, cache)[0], *TILES)
    return cached_packing(n, cache)[0]


def _child_identify(source: str, n: int, tensors: list, cache_dir: str | None, solver: str = "auto",
                    bc: str = "paper") -> dict:
    from grainmech.runtime.mechanics.identify import identify

    t0 = time.perf_counter()
    a = _assembly_for(source, n, cache_dir)
    t1 = time.perf_counter()
    rss_before = _vm_hwm_mb()  # this process's own peak so far (ru_maxrss would include the parent's)
    r = identify(a, k_n=K_N, k_s=K_S, tensors=tuple(tensors), bc=bc, solver=solver)
    t2 = time.perf_counter()
    out = {"n_grains": int(a.n_grains), "assembly": a.name, "load_s": t1 - t0, "identify_s": t2 - t1,
           "solver": _diag_solver(r.diagnostics),
           "peak_rss_before_identify_mb": rss_before, "tensors": tensors, "bc": bc,
           "diagnostics": {k: v for k, v in r.diagnostics.items() if k != "rattlers"},
           "n_rattlers": len(r.diagnostics.get("rattlers", []))}
    from grainmech.runtime.continuum.averaging import vrh

    for name in ("C_M", "C_m", "A"):
        m = getattr(r, name)
        if m is not None:
            out[name] = np.asarray(m).tolist()
            try:
                out[name + "_hill"] = vrh(np.asarray(m), name).hill.tolist()
            except Exception as exc:  # a singular tensor the averaging refuses
                out[name + "_hill_error"] = str(exc)
    return out


def _diag_solver(d: dict) -> str | None:
    """The solver(s) identify() used, from its diagnostics (per tensor)."""
    found: set = set()
    for v in [d.get("solver")] + [t.get("solver") for t in d.get("tensors", {}).values() if isinstance(t, dict)]:
        if isinstance(v, (list, tuple)):
            found.update(str(x) for x in v)
        elif v is not None:
            found.add(str(v))
    return ",".join(sorted(found)) or None


def _rve_errors(rows: list) -> dict | None:
    """Hill averages of each N against the largest assembly: ``||H(N) - H(big)||_F / ||H(big)||_F``."""
    full = sorted((r for r in rows if r["tensors"] == ["C_M", "C_m", "A"]), key=lambda r: r["n_grains"])
    if len(full) < 2:
        return None
    big = full[-1]
    out = {"largest_n": big["n_grains"], "metric": "||Hill(N) - Hill(largest)||_F / ||Hill(largest)||_F "
           "(grainmech.runtime.continuum.averaging.vrh over rotations)", "rows": []}
    for r in full:
        e = {"n_grains": r["n_grains"]}
        for name in ("C_M", "C_m", "A"):
            h, hb = r.get(name + "_hill"), big.get(name + "_hill")
            if h is not None and hb is not None:
                e[name] = float(np.linalg.norm(np.subtract(h, hb)) / np.linalg.norm(hb))
        out["rows"].append(e)
    return out


def bench_identify(quick: bool = False, max_grains: int | None = None, out_dir: Path | None = None, log=print) -> dict:
    """Time and peak memory of ``identify()`` against N on jammed tridisperse packings (Section 4.2).

    Series ``auto`` (the default solver choice: CHOLMOD when scikit-sparse is importable) for
    each tensor alone and all three; series ``splu`` (the default install's SuperLU) for all
    three when CHOLMOD is available (otherwise ``auto`` already is SuperLU); C^M on 1e6 grains
    (the 1e5 packing tiled 2 x 5).  Each run is a fresh child process.
    """
    from grainmech.runtime.mechanics.experiments import cholmod_available

    cache = Path(out_dir) / "cache" if out_dir else None
    if cache:
        cache.mkdir(parents=True, exist_ok=True)
    cap = max_grains if max_grains else (300 if quick else 1_000_000)
    sizes = [s for s in ((288,) if quick else TRI_SIZES) if s <= cap]
    sets = [["C_M"], ["C_m"], ["A"], ["C_M", "C_m", "A"]]
    have_cholmod = cholmod_available()
    res: dict = {"benchmark": "identify", "quick": quick, "bc": "paper", "method": "condensation",
                 "k_n": K_N, "k_s": K_S, "cholmod_available": have_cholmod, "series": {},
                 "assemblies": f"tridisperse(N, seed={BENCH_SEED}, overlap={BENCH_OVERLAP:g}) (grainmech.runtime.packing), "
                               f"jammed periodic packings at the report's mean overlap; 1e6 grains: the "
                               f"{TILED_FROM} packing tiled {TILES[0]}x{TILES[1]} (grainmech.runtime.assembly.tile)",
                 "memory": "peak RSS of a fresh child process per run (its VmHWM), including the "
                           "Python + numpy + scipy baseline and the assembly"}
    packing = {}
    for n in sizes:  # built (or loaded) here, before any timed child, so no child pays for a packing
        _, info = cached_packing(n, cache, log)
        packing[n] = info
    fit = _fit_exponent(list(packing), [v["seconds"] for v in packing.values()], lo=1e2, hi=1e6)
    res["tridisperse_packing"] = {"packings": {str(k): v for k, v in packing.items()}, "fit": fit,
                                  "note": "build time of grainmech.runtime.packing.tridisperse, measured once when the packing "
                                          "was built (built_in_this_run says whether in this run) and cached in "
                                          "DIR/cache; not part of identify_s"}
    series = {"auto": sets if not quick else sets[-1:]}
    if have_cholmod:
        series["splu"] = sets[-1:]
    for solver, tsets in series.items():
        rows = []
        for n in sizes:
            for ts in tsets:
                r = run_child({"kind": "identify", "source": "tridisperse", "n": n, "tensors": ts,
                               "cache_dir": str(cache) if cache else None, "solver": solver}, timeout=3600)
                r["tensors"] = ts
                rows.append(r)
                log(f"identify N={n} {'+'.join(ts)} solver={solver}: "
                    + (r["error"] if "error" in r else f"{r['identify_s']:.2f} s ({r['solver']}), "
                                                         f"{r['peak_rss_mb']:.0f} MB"))
        ok = [r for r in rows if "error" not in r]
        fits = {}
        for ts in tsets:
            pts = [(r["n_grains"], r["identify_s"]) for r in ok if r["tensors"] == ts]
            if pts:
                fits["+".join(ts)] = _fit_exponent([a for a, _ in pts], [b for _, b in pts])
        res["series"][solver] = {"rows": rows, "fits": fits, "rve_error_vs_largest": _rve_errors(ok),
                                 "label": "solver='auto' (CHOLMOD when importable)" if solver == "auto" else
                                          "solver='splu' (SuperLU: the default install's path)"}
    # 1e6 grains, C^M only: the default choice (CHOLMOD when importable) and the default install's SuperLU
    if not quick and cap >= 1_000_000:
        for solver in (["cholmod"] if have_cholmod else []) + ["splu"]:
            r = run_child({"kind": "identify", "source": "tiled", "n": TILED_FROM * TILES[0] * TILES[1],
                           "tensors": ["C_M"], "cache_dir": str(cache) if cache else None, "solver": solver},
                          timeout=1800)
            r["tensors"] = ["C_M"]
            res.setdefault("C_M_1e6", {})[solver] = r
            log(f"identify 1e6 C_M {solver}: " + (r.get("error") or f"{r['identify_s']:.1f} s, "
                                                              f"{r['peak_rss_mb']:.0f} MB"))
    goals = {}
    auto = [r for r in res["series"].get("auto", {}).get("rows", []) if "error" not in r]
    fitv = res["series"].get("auto", {}).get("fits", {}).get("C_M+C_m+A")
    if fitv:
        goals["growth_no_faster_than_N^1.5"] = {"exponent": fitv["exponent"], "range": fitv["range"],
                                                "solver": ",".join(sorted({str(r["solver"]) for r in auto})),
                                                "pass": fitv["exponent"] <= 1.5}
    fits = res["series"].get("splu", {}).get("fits", {}).get("C_M+C_m+A")
    if fits:
        goals["growth_no_faster_than_N^1.5_splu"] = {"exponent": fits["exponent"], "range": fits["range"],
                                                     "solver": "splu", "pass": fits["exponent"] <= 1.5}
    for solver, c6 in res.get("C_M_1e6", {}).items():
        key = f"C_M_1e6_under_10min_16GB_{solver}"
        if "identify_s" in c6:
            # "16 GB" read as 16 GiB: peak_rss_mb is in MiB (VmHWM kB / 1024); 16e9 bytes would be 15 259 MiB
            goals[key] = {"seconds": c6["identify_s"], "peak_rss_mb": c6["peak_rss_mb"], "n_grains": c6["n_grains"],
                          "solver": c6.get("solver"), "memory_limit_mib": 16384,
                          "within_16e9_bytes": c6["peak_rss_mb"] * 2**20 < 16e9,
                          "pass": c6["identify_s"] < 600 and c6["peak_rss_mb"] < 16384}
        else:
            goals[key] = {"solver": solver, "pass": False, "why": c6.get("error")}
    res["goals"] = goals
    return res


def plot_identify(res: dict, path: Path, plt) -> Path:
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for source, s in res["series"].items():
        ok = [r for r in s["rows"] if "error" not in r]
        for j, ts in enumerate(sorted({"+".join(r["tensors"]) for r in ok})):
            pts = sorted((r["n_grains"], r["identify_s"], r["peak_rss_mb"]) for r in ok if "+".join(r["tensors"]) == ts)
            mk = "o-" if source == "auto" else "s--"
            ax[0].plot([p[0] for p in pts], [p[1] for p in pts], mk, ms=3, label=f"{source} {ts}", color=f"C{j}")
            ax[1].plot([p[0] for p in pts], [p[2] for p in pts], mk, ms=3, color=f"C{j}")
    for solver, c6 in res.get("C_M_1e6", {}).items():
        if "identify_s" in c6:
            mk = "k*" if solver == "cholmod" else "b*"
            ax[0].plot([c6["n_grains"]], [c6["identify_s"]], mk, ms=10, label=f"tiled tridisperse C_M ({solver})")
            ax[1].plot([c6["n_grains"]], [c6["peak_rss_mb"]], mk, ms=10)
    n = np.array([1e3, 1e6])
    ax[0].plot(n, 0.5 * (n / 1e4) ** 1.5, "k:", lw=0.8, label="N^1.5")
    for a in ax:
        a.set_xscale("log"); a.set_yscale("log"); a.set_xlabel("grains")
    ax[0].set_ylabel("identify() seconds"); ax[1].set_ylabel("peak RSS of the child process, MB")
    ax[0].legend(fontsize=6)
    fig.suptitle(_machine_line(res), fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out


# =============================================================================================
# 4. solvers
# =============================================================================================

def condensed_system(n: int, cache_dir: str | None = None):
    """``K_ff`` [nf, nf], the 15 right-hand sides ``X`` [nf, 15] of the paper mode (C^M, C^m, A) and the
    rigid-body modes ``R`` [nf, 3] of the free DOFs, on the cached tridisperse packing of ``n`` grains."""
    from grainmech.runtime.mechanics import experiments as ex
    from grainmech.runtime.mechanics.contacts import find_contacts
    from grainmech.runtime.mechanics.stiffness import contact_stiffness

    a = _assembly_for("tridisperse", n, cache_dir)
    c = find_contacts(a.centres, a.radii, a.cell)
    k = contact_stiffness(c.n_contacts, K_N, K_S)
    system = ex.build_system(a.centres, a.radii, a.area, c, k, boundary=a.boundary, anchor_branch=a.anchor_branch)
    cols, free = [], None
    for tensor in ("C_M", "C_m", "A"):
        e = ex.make_experiment(system, tensor, "paper")
        f = system.dofs[~e.prescribed]
        if free is None:
            free = f
        elif not np.array_equal(f, free):
            raise AssertionError("the paper mode's three experiments share one DOF partition")
        Q = system.B @ e.P + e.T
        cols.append((system.B.T @ (system.D @ Q))[free])
    K = system.S[free][:, free].tocsc()
    # near-null space for smoothed aggregation: translations x, y and the rigid rotation
    # (u = w e_z x x, w), the modes of a free elastic body; with pyamg's default (constants only)
    # CG needed 77-126 iterations per load case
    g, kind = free // 3, free % 3
    x, y = system.centres[g, 0], system.centres[g, 1]
    R = np.stack([(kind == 0) * 1.0, (kind == 1) * 1.0, np.where(kind == 0, -y, np.where(kind == 1, x, 1.0))], 1)
    return a, K, np.concatenate(cols, axis=1), R


def _residual(K, x, b) -> float:
    r = K @ x - b
    return float(np.max(np.linalg.norm(r, axis=0) / np.maximum(np.linalg.norm(b, axis=0), 1e-300)))


def _child_solver(n: int, method: str, max_cases: int | None = None, cache_dir: str | None = None) -> dict:
    t0 = time.perf_counter()
    a, K, X, R = condensed_system(n, cache_dir)
    out = {"n_grains": int(a.n_grains), "n_free_dofs": int(K.shape[0]), "nnz": int(K.nnz), "n_rhs": int(X.shape[1]),
           "build_s": time.perf_counter() - t0, "method": method}
    import scipy.sparse as sp
    import scipy.sparse.linalg as sla

    from grainmech.runtime.mechanics.experiments import Factor

    if method in ("factor_once", "cholmod"):
        # the runtime's own path: Jacobi scaling, SuperLU (MMD_AT_PLUS_A, SymmetricMode, diagonal pivots)
        # or CHOLMOD, one factorisation, all right-hand sides in one solve
        t1 = time.perf_counter()
        f = Factor(K, solver="splu" if method == "factor_once" else "cholmod")
        t2 = time.perf_counter()
        x = f.solve(X)
        t3 = time.perf_counter()
        out.update(factor_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, residual=_residual(K, x, X),
                   solver=f.solver, note="grainmech.runtime.mechanics.experiments.Factor")
        if method == "factor_once":
            out["fill_nnz"] = int(f.fill_nnz)
        else:
            out["blas"] = blas_info()
    elif method == "factor_per_case":
        # the same factorisation made anew for every load case (the paper's one experiment per case)
        cases = X.shape[1] if max_cases is None else min(max_cases, X.shape[1])
        t1 = time.perf_counter()
        xs = [Factor(K, solver="splu").solve(X[:, j]) for j in range(cases)]
        t2 = time.perf_counter()
        per = (t2 - t1) / cases
        out.update(cases_timed=cases, per_case_s=per, total_s=per * X.shape[1], extrapolated=cases < X.shape[1],
                   energy_method_52_cases_s=per * 52, residual=_residual(K, np.stack(xs, 1), X[:, :cases]),
                   note="grainmech.runtime.mechanics.experiments.Factor(solver='splu') re-made for each load case")
    elif method == "splu_colamd":
        # the runtime's SuperLU call with SuperLU's default column ordering instead of MMD_AT_PLUS_A
        d = 1.0 / np.sqrt(K.diagonal())
        Ks = (sp.diags(d) @ K @ sp.diags(d)).tocsc()
        t1 = time.perf_counter()
        lu = sla.splu(Ks, permc_spec="COLAMD", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        t2 = time.perf_counter()
        x = d[:, None] * lu.solve(d[:, None] * X)
        t3 = time.perf_counter()
        out.update(factor_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, permc_spec="COLAMD",
                   fill_nnz=int(lu.L.nnz + lu.U.nnz), residual=_residual(K, x, X))
    elif method == "pyamg_cg":
        import pyamg

        t1 = time.perf_counter()
        ml = pyamg.smoothed_aggregation_solver(K.tocsr(), B=R, symmetry="symmetric")
        t2 = time.perf_counter()
        xs, its = [], []
        for j in range(X.shape[1]):
            resid: list = []
            xs.append(ml.solve(X[:, j], tol=1e-10, accel="cg", maxiter=2000, residuals=resid))
            its.append(len(resid))
        t3 = time.perf_counter()
        x = np.stack(xs, axis=1)
        out.update(setup_s=t2 - t1, solve_s=t3 - t2, total_s=t3 - t1, iterations=its, residual=_residual(K, x, X),
                   tol=1e-10, levels=len(ml.levels))
    elif method == "spsolve_per_case":
        cases = X.shape[1] if max_cases is None else min(max_cases, X.shape[1])
        t1 = time.perf_counter()
        xs = [sla.spsolve(K, X[:, j]) for j in range(cases)]
        t2 = time.perf_counter()
        per = (t2 - t1) / cases
        out.update(cases_timed=cases, per_case_s=per, total_s=per * X.shape[1], extrapolated=cases < X.shape[1],
                   energy_method_52_cases_s=per * 52,
                   residual=_residual(K, np.stack(xs, 1), X[:, :cases]),
                   note="scipy.sparse.linalg.spsolve (SuperLU, default COLAMD) re-factoring for each load case")
    else:
        raise ValueError(f"unknown method {method!r}")
    return out


def bench_solvers(quick: bool = False, max_grains: int | None = None, out_dir: Path | None = None,
                  log=print) -> dict:
    from grainmech.runtime.mechanics.experiments import cholmod_available

    cache = Path(out_dir) / "cache" if out_dir else None
    if cache:
        cache.mkdir(parents=True, exist_ok=True)
    cap = max_grains if max_grains else (300 if quick else 100_000)
    sizes = [s for s in ((288,) if quick else TRI_SIZES) if s <= cap]
    for n in sizes:  # packings built (or loaded) before any timed child
        cached_packing(n, cache, log)
    methods = ["factor_once", "factor_per_case", "splu_colamd", "spsolve_per_case"]
    have = {"cholmod": cholmod_available(), "pyamg": True}
    try:
        import pyamg  # noqa: F401
    except ImportError:
        have["pyamg"] = False
    if have["cholmod"]:
        methods.append("cholmod")
    if have["pyamg"]:
        methods.append("pyamg_cg")
    res: dict = {"benchmark": "solvers", "quick": quick, "available": have, "methods": methods,
                 "problem": "K_ff of the paper boundary mode (boundary grains + immediate neighbours prescribed) and "
                            "its 15 right-hand sides (C^M 3, C^m 4, A 8) on the identify benchmark's tridisperse packings "
                            f"(seed {BENCH_SEED}, overlap {BENCH_OVERLAP:g}), K_n = 2 K_s = 17.5 kN/mm; one fresh "
                            "process per (size, method); pyamg: smoothed aggregation with the three rigid-body "
                            "modes as near-null space, CG to rtol 1e-10",
                 "rows": []}
    for n in sizes:
        for m in methods:
            task = {"kind": "solver", "n": n, "method": m, "cache_dir": str(cache) if cache else None}
            if m == "spsolve_per_case" and n > 5000:
                task["max_cases"] = 2 if n < 50000 else 1  # minutes per case at 1e5 grains
            if m == "factor_per_case" and n > 5000:
                task["max_cases"] = 3
            r = run_child(task, timeout=3000)
            res["rows"].append(r)
            log(f"solvers N={n} {m}: " + (r["error"] if "error" in r else
                                         f"{r['total_s']:.2f} s, residual {r['residual']:.1e}, "
                                         f"{r['peak_rss_mb']:.0f} MB"))
    ok = [r for r in res["rows"] if "error" not in r]
    res["ratios"] = []
    pairs = {  # name: (slower, faster) -- each a ratio of total seconds measured in this run
        "per_case_over_factor_once": ("factor_per_case", "factor_once"),
        "naive_spsolve_per_case_over_factor_once": ("spsolve_per_case", "factor_once"),
        "colamd_over_mmd": ("splu_colamd", "factor_once"),
        "splu_over_cholmod": ("factor_once", "cholmod"),
        "pyamg_cg_over_factor_once": ("pyamg_cg", "factor_once"),
    }
    for n in sizes:
        by = {r["method"]: r for r in ok if r.get("n_grains") == n}
        row = {"n_grains": n}
        for key, (slow, fast) in pairs.items():
            if slow in by and fast in by:
                row[key] = by[slow]["total_s"] / by[fast]["total_s"]
        row["extrapolated"] = [m for m in ("factor_per_case", "spsolve_per_case") if by.get(m, {}).get("extrapolated")]
        res["ratios"].append(row)
    for m in methods:
        pts = [(r["n_grains"], r["total_s"]) for r in ok if r["method"] == m]
        if pts:
            res.setdefault("fits", {})[m] = _fit_exponent([a for a, _ in pts], [b for _, b in pts])
    big = [r for r in res["ratios"] if "per_case_over_factor_once" in r]
    res["goals"] = {}
    if big:
        top = big[-1]
        res["goals"]["factor_once_10x_faster_than_per_case"] = {
            "n_grains": top["n_grains"], "ratio": top["per_case_over_factor_once"],
            "comparison": "grainmech.runtime.mechanics.experiments.Factor(solver='splu') once + 15 solves vs the same factorisation "
                          "made anew for each of the 15 load cases (the paper's one experiment per case)",
            "naive_spsolve_ratio": top.get("naive_spsolve_per_case_over_factor_once"),
            "extrapolated": top["extrapolated"],
            "all_ratios": {str(r["n_grains"]): r["per_case_over_factor_once"] for r in big},
            "pass": top["per_case_over_factor_once"] >= 10}
    return res


def plot_solvers(res: dict, path: Path, plt) -> Path:
    ok = [r for r in res["rows"] if "error" not in r]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for j, m in enumerate(res["methods"]):
        pts = sorted((r["n_grains"], r["total_s"], r["residual"]) for r in ok if r["method"] == m)
        if not pts:
            continue
        ax[0].plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, label=m, color=f"C{j}")
        ax[1].plot([max(p[2], 1e-17) for p in pts], [p[1] for p in pts], "o", label=m, color=f"C{j}")
    for a in ax:
        a.set_yscale("log")
    ax[0].set_xscale("log"); ax[0].set_xlabel("grains"); ax[0].set_ylabel("seconds, 15 right-hand sides")
    ax[1].set_xscale("log"); ax[1].set_xlabel("max relative residual")
    ax[0].legend(fontsize=7)
    fig.suptitle(_machine_line(res) + "  (per-case methods above 5e3 grains extrapolated from 1-3 timed cases)",
                 fontsize=8)
    out = save_png(fig, path)
    plt.close(fig)
    return out


# =============================================================================================
# driver
# =============================================================================================

def _verdict(v) -> str:
    return "" if v is None else ("pass" if v else "FAIL")


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, dict):
        return "; ".join(f"{k} {_fmt(x)}" for k, x in v.items()
                         if not isinstance(x, dict) and k != "note" and not (isinstance(x, list) and len(x) > 4))
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def summary_markdown(docs: dict) -> str:
    """A Markdown digest of benchmark documents ``{name: doc}``: machine, when, and every goal.

    Generated from the JSON so that quoted figures are copied, not retyped.
    """
    lines = ["# grainmech bench: summary", ""]
    seen = set()
    for name, d in docs.items():
        m = d.get("machine", {})
        key = (m.get("cpu_model"), m.get("cpu_count"))
        if key not in seen:
            seen.add(key)
            lines += [f"Machine: {_machine_line(d)}; {m.get('memory_gb')} GB; Python {m.get('python')}, "
                      f"numpy {m.get('numpy')}, scipy {m.get('scipy')}; OPENBLAS_CORETYPE set: "
                      f"{m.get('openblas_coretype_set')}; optional: {_fmt(m.get('optional', {}))}.", ""]
    lines += ["| benchmark | finished (load at start), wall | goal | measured | verdict |", "|---|---|---|---|---|"]
    for name, d in docs.items():
        la = d.get("machine", {}).get("load_average_at_start")
        when = f"{d.get('created', '?')} ({la[0] if la else '?'}), {d.get('wall_s', 0):.0f} s" + (
            ", QUICK" if d.get("quick") else "")
        for goal, g in d.get("goals", {}).items():
            parts = {k: v for k, v in g.items() if isinstance(v, dict) and "pass" in v} if isinstance(g, dict) else {}
            if parts:  # one row per compared baseline
                for sub, gv in parts.items():
                    lines.append(f"| {name} | {when} | {goal} vs {sub} | {_fmt({k: v for k, v in gv.items() if k != 'pass'})} "
                                 f"| {_verdict(gv.get('pass'))} |")
            else:
                lines.append(f"| {name} | {when} | {goal} | {_fmt({k: v for k, v in g.items() if k != 'pass'})} "
                             f"| {_verdict(g.get('pass'))} |")
    return "\n".join(lines) + "\n"


def run_benchmarks(which: str = "all", out: Path | str = "bench-results", quick: bool = False,
                   max_grains: int | None = None, log=print) -> list[Path]:
    """Run the chosen benchmark(s); write ``<name>.json`` (+ ``.png``) into ``out``; return the paths."""
    if which != "all" and which not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {which!r}; choose from {', '.join(BENCHMARKS)} or all")
    if max_grains is not None and max_grains < 100:
        raise ValueError(f"--max-grains must be at least 100, got {max_grains}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = BENCHMARKS if which == "all" else (which,)
    plt = _pyplot()
    paths = []
    for name in names:
        machine = machine_info()
        tic = time.perf_counter()
        if name == "derive":
            res, plot = bench_derive(quick, log), plot_derive
        elif name == "closed-forms":
            res, plot = bench_closed_forms(quick, log), plot_closed_forms
        elif name == "identify":
            res, plot = bench_identify(quick, max_grains, out, log), plot_identify
        else:
            res, plot = bench_solvers(quick, max_grains, out, log), plot_solvers
        doc = {"schema": SCHEMA, "benchmark": name, "machine": machine, "wall_s": time.perf_counter() - tic,
               "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
               "command": "grainmech bench " + name + (" --quick" if quick else "")
                          + (f" --max-grains {max_grains}" if max_grains else ""),
               "plot": None}
        doc.update(res)
        stem = name.replace("-", "_")
        if plt is not None:
            try:
                paths.append(plot(doc, out / f"{stem}.png", plt))
                doc["plot"] = f"{stem}.png"
            except Exception as exc:  # a plot must never lose the measurements
                doc["plot"] = f"failed: {exc}"
        else:
            doc["plot"] = "matplotlib not installed: JSON only (pip install matplotlib)"
        paths.insert(len(paths) - (1 if plt is not None and doc["plot"] == f"{stem}.png" else 0),
                     write_json(out / f"{stem}.json", doc))
        log(f"wrote {out / (stem + '.json')}" + (f" and {stem}.png" if doc['plot'] == f'{stem}.png' else ""))
    # the digest covers every benchmark JSON in the folder (this run's and earlier ones')
    from grainmech.atomic import atomic_write_text

    docs = {}
    for f in sorted(out.glob("*.json")):
        try:
            d = json.loads(f.read_text())
        except ValueError:
            continue
        if isinstance(d, dict) and d.get("schema") == SCHEMA:
            docs[f.stem] = d
    paths.append(atomic_write_text(out / "summary.md", summary_markdown(docs)))
    log(f"wrote {out / 'summary.md'}")
    return paths
