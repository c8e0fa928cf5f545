"""The evaluations of the four closed-form tensors that the derive and closed-forms benchmarks time:
the generated modules (whole, or in chunks), ``sympy.lambdify`` of the raw expressions, and the
floor of merely writing outputs of the same shapes; random parameter sets.
"""

from __future__ import annotations


import numpy as np

from grainmech.runtime.bench.reference import SHAPES


def random_params(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    k_n = rng.uniform(1.0, 30.0, n)
    k_s = k_n * rng.uniform(0.05, 1.0, n)
    k_ns = np.sqrt(k_n * k_s) * rng.uniform(-0.5, 0.5, n)
    return {"k_n": k_n, "k_s": k_s, "k_ns": k_ns, "G": rng.uniform(0.0, 1.0, n),
            "l": rng.uniform(0.02, 0.06, n), "N_p": rng.uniform(200.0, 2000.0, n)}


def generated_all(mod, p, sl=slice(None), **harm):
    h = {k: v[sl] if np.ndim(v) else v for k, v in harm.items()}
    return {"C_M": mod.C_M(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "C_m": mod.C_m(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "A_g": mod.A_g(p["k_n"][sl], p["k_s"][sl], p["k_ns"][sl], p["l"][sl], p["N_p"][sl], **h),
            "A_u": mod.A_u(p["G"][sl], p["l"][sl], p["N_p"][sl], **h)}


def write_baseline(n: int) -> None:
    """Allocate and fill arrays of the four output shapes: the floor of any evaluation."""
    for shp in SHAPES.values():
        a = np.empty((n,) + shp)
        a.fill(1.0)


def chunked_generated(mod, p, n, chunk=8192, **harm):
    out = {k: np.empty((n,) + s) for k, s in SHAPES.items()}
    for i in range(0, n, chunk):
        sl = slice(i, min(n, i + chunk))
        r = generated_all(mod, p, sl, **harm)
        for k in out:
            out[k][sl] = r[k]
    return out


def lambdified(forms, fourier: bool):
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
