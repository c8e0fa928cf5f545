"""Where the identified Cosserat continuum follows the discrete branches of A, B and C (docs/dispersion.md).

    python tools/cosserat_validity.py [--out docs/bench/cosserat.json]

Assemblies A, B, C of Section 4 (``d = 1 mm``, ``K_n = 2 K_s = 17.5 kN/mm``, ``K_ns = 0``) with the rolling
stiffness ``G = 2 K_s R^2`` (twice the value below which A's curvature stiffness B is negative, so the Cosserat
energy is positive definite on all three); A along 0, 30, 60, 90 deg, B and C along 0 and 90 deg; 32 wave vectors
from 0 to the cell's first Brillouin zone boundary (``bloch_subspace.zone_boundary``).

Each of the three Cosserat branches is matched to a discrete branch (of all of them: on B and C the
branch that carries the uniform rotation is far above the lowest optical one) by its mode, not by its
place in the sorted order: the discrete mode ``U`` (``U^H M U = 1``) is projected onto the macro fields,
``w = M_E^-1/2 E^T M U`` (``E`` the uniform translations and rotation), and compared with the Cosserat mode ``T v``
(``T = diag(1, 1, i)``, ``phi = i phi'``); the assignment maximises the summed overlaps ``|v^H T^H w|^2``
(``scipy.optimize.linear_sum_assignment``).  The Cosserat branches are followed along ``|k|`` by eigenvector
continuity from the sorted order at the first ``|k| > 0`` (two acoustic, one optical: the rotational one).
Validity as ``wave_models.validity`` (last ``|k|`` before the first relative frequency error above 1 % / 5 %),
for the acoustic pair and the optical branch; beside them the same with sorted-order matching and the Cauchy
continuum (periodic C^M).  Also recorded: the constants, the rolling stiffness ``G*`` at which B stops being
positive definite (bisection), and B at the paper's ``G = 0``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech (grainmech/__init__.py finds derive/, runtime/ beside it)

KN, KS, R = 17.5, 8.75, 0.5
G_MEASURE = 2 * KS * R**2
DIRECTIONS = {"A": (0.0, 30.0, 60.0, 90.0), "B": (0.0, 90.0), "C": (0.0, 90.0)}
N_K = 32
TOLERANCES = (0.01, 0.05)


def follow(V):
    """Permutations [m, 3] that follow the Cosserat modes ``V`` [m, 3, 3] along the line by eigenvector continuity,
    starting from the sorted order at the first wave vector ``|k| > 0`` (index 1)."""
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    m = V.shape[0]
    perm = np.tile(np.arange(3), (m, 1))
    for i in range(2, m):
        O = np.abs(V[i - 1][:, perm[i - 1]].T @ V[i]) ** 2        # [previous branch, current column]
        perm[i] = linear_sum_assignment(-O)[1]
    return perm


def macro_projection(bs, modes):
    """``w`` [m, 3, nb]: the discrete modes projected onto the uniform translations and rotation, M-weighted."""
    import numpy as np

    from grainmech.runtime.mechanics.cosserat import macro_fields

    E = macro_fields(bs)
    ME = bs.mass @ E
    return np.einsum("da,d,mdb->mab", E, bs.mass, modes) / np.sqrt(ME)[None, :, None]


def line(asm_name, bs, c, angle, CM):
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, zone_boundary
    from grainmech.runtime.mechanics.cosserat import cosserat_omega
    from grainmech.runtime.mechanics.dispersion import direction, dispersion
    from grainmech.runtime.mechanics.wave_models import model_omega, validity

    t = np.deg2rad(angle)
    zb = zone_boundary(reciprocal(bs.cell), (np.cos(t), np.sin(t)))
    kv = direction(angle, zb, N_K)
    kmag = np.hypot(kv[:, 0], kv[:, 1])
    nb = bs.n_dofs                                                 # every branch: the rotational one of B, C is high
    disc = dispersion(None, kv, bloch=bs, n_branches=nb, k_n=KN, k_s=KS, return_modes=True, method="dense")
    wd_all = disc.omega
    w = macro_projection(bs, disc.modes)                           # [m, 3, nb]
    wc, V = cosserat_omega(c, kv)
    perm = follow(V)
    wc = np.take_along_axis(wc, perm, axis=1)                      # [m, 3]: acoustic, acoustic, optical
    V = np.take_along_axis(V, perm[:, None, :], axis=2)
    T = np.diag([1.0, 1.0, 1j])
    overlap = np.abs(np.einsum("mab,mad->mbd", (T @ V).conj(), w)) ** 2   # [m, cosserat branch, discrete branch]
    match = np.array([linear_sum_assignment(-overlap[i])[1] for i in range(kv.shape[0])])
    wd = np.take_along_axis(wd_all, match, axis=1)
    ov = np.take_along_axis(overlap, match[:, :, None], axis=2)[:, :, 0]
    d = 2 * R

    def val(disc_cols, model_cols):
        return [validity(kmag, disc_cols, model_cols, tol, d).to_dict() for tol in TOLERANCES]

    opt = lambda a: np.column_stack([a, a])  # noqa: E731  (validity reads two columns)
    wcs = np.sort(wc, axis=1)
    cauchy = model_omega("cauchy", {"C_M": CM}, kv, c.rho)

    def upto(v, cols):
        k = v["k_per_mm"]
        return None if k is None else float(ov[(kmag > 0) & (kmag <= k + 1e-12)][:, cols].min())

    acoustic = val(wd[:, :2], wc[:, :2])
    optical = val(opt(wd[:, 2]), opt(wc[:, 2]))
    return {"assembly": asm_name, "angle_deg": angle, "zone_boundary_per_mm": zb, "k_per_mm": kmag.tolist(),
            "omega_discrete_matched": wd.tolist(), "omega_cosserat": wc.tolist(), "overlap": ov.tolist(),
            "matched_discrete_branch": match.tolist(),
            "validity": {"acoustic": acoustic, "optical": optical},
            "min_overlap_in_range": {"acoustic": [upto(v, slice(0, 2)) for v in acoustic],
                                     "optical": [upto(v, slice(2, 3)) for v in optical]},
            "validity_sorted_order": {"acoustic": val(wd_all[:, :2], wcs[:, :2]),
                                      "optical": val(opt(wd_all[:, 2]), opt(wcs[:, 2]))},
            "validity_cauchy": val(wd_all[:, :2], cauchy),
            "long_wave_d_kN": long_wave_d(bs, c, angle),
            "omega_optical_k0": {"discrete_matched": float(wd[0, 2]), "cosserat": float(wc[0, 2]),
                                 "discrete_branch_index": int(match[0, 2]), "overlap": float(ov[0, 2])}}


def long_wave_d(bs, c, angle):
    """``d`` (kN) of the acoustic branches ``rho omega^2 = c k^2 + d k^4``: the discrete one (``long_wave``) and the
    Cosserat one, from its branches at ``|k| = 1e-2 /mm`` and ``2e-2 /mm`` (the ``k^6`` remainder eliminated)."""
    import numpy as np

    from grainmech.runtime.mechanics.cosserat import cosserat_omega
    from grainmech.runtime.mechanics.longwave import long_wave

    t = np.deg2rad(angle)
    n = np.array([[np.cos(t), np.sin(t)]])
    cd, dd = long_wave(None, bloch=bs, k_n=KN, k_s=KS, G=G_MEASURE).coefficients(n)
    rho = c.rho * 1e-15
    q = []
    for k in (1e-2, 2e-2):
        w, _ = cosserat_omega(c, k * n)
        q.append((rho * w[0, :2] ** 2 - cd[0] * k**2) / k**4)   # d + e k^2
    return {"discrete": dd[0].tolist(), "cosserat": ((4 * q[0] - q[1]) / 3).tolist(), "c": cd[0].tolist()}


def threshold(asm, lo=0.0, hi=20.0, steps=40):
    """The rolling stiffness G (kN mm) at which B's smallest eigenvalue crosses 0 (bisection; B rises with G)."""
    import numpy as np

    from grainmech.runtime.mechanics.cosserat import condense, match_constants
    from grainmech.runtime.mechanics.dispersion import bloch_system

    def bmin(G):
        return float(np.linalg.eigvalsh(match_constants(condense(bloch_system(asm, k_n=KN, k_s=KS, G=G))).B)[0])

    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bmin(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def measure() -> dict:
    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.mechanics.cosserat import condense, identify_cosserat, match_constants
    from grainmech.runtime.mechanics.dispersion import bloch_system
    from grainmech.runtime.mechanics.identify import identify

    out = {"assemblies": {}, "lines": []}
    for name, angles in DIRECTIONS.items():
        asm = paper_assembly(name)
        bs = bloch_system(asm, k_n=KN, k_s=KS, G=G_MEASURE)
        c = identify_cosserat(None, bloch=bs, k_n=KN, k_s=KS, G=G_MEASURE)
        CM = identify(asm, bc="periodic", tensors=("C_M",), k_n=KN, k_s=KS, G=G_MEASURE).C_M
        at0 = match_constants(condense(bloch_system(asm, k_n=KN, k_s=KS, G=0.0)))
        out["assemblies"][name] = {"constants": c.to_dict(), "G_star_kN_mm": threshold(asm),
                                   "B_at_G0_kN": at0.B.tolist(), "stable_at_G0": at0.stable}
        for a in angles:
            out["lines"].append(line(name, bs, c, a, CM))
    return out


def fmt(v):
    if v["k_per_mm"] is None:
        return "-"
    s = f"{v['wavelength_in_diameters']:.3g} d"
    return s + " (zone)" if v["whole_range"] else s


def markdown(doc) -> str:
    lines = ["| assembly, direction | acoustic 1 % / 5 % | optical (rotational) 1 % / 5 % | min overlap in the 5 % range "
             "(acoustic / optical) | sorted order: acoustic / optical 5 % | Cauchy 1 % / 5 % |",
             "|---|---|---|---|---|---|"]
    for r in doc["lines"]:
        v, s = r["validity"], r["validity_sorted_order"]
        mo = r["min_overlap_in_range"]
        f = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
        lines.append(f"| {r['assembly']}, {r['angle_deg']:g} deg | {fmt(v['acoustic'][0])} / {fmt(v['acoustic'][1])} | "
                     f"{fmt(v['optical'][0])} / {fmt(v['optical'][1])} | {f(mo['acoustic'][1])} / {f(mo['optical'][1])} | "
                     f"{fmt(s['acoustic'][1])} / {fmt(s['optical'][1])} | "
                     f"{fmt(r['validity_cauchy'][0])} / {fmt(r['validity_cauchy'][1])} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    args = ap.parse_args(argv)
    doc = measure()
    text = markdown(doc)
    print(text)
    for name, a in doc["assemblies"].items():
        cc = a["constants"]
        print(f"{name}: G* = {a['G_star_kN_mm']:.4g} kN mm, kappa = {cc['kappa']:.4g} GPa, F = {cc['F']}, "
              f"B = {cc['B']}, B(G=0) = {a['B_at_G0_kN']}, residual {cc['residual']:.2e}")
    if args.out:
        from grainmech import strict_json
        from grainmech.atomic import atomic_write_text

        payload = {"benchmark": "cosserat_validity", "command": "python tools/cosserat_validity.py --out " + args.out,
                   "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                   "units": {"k": "1/mm", "omega": "rad/s", "G": "kN mm", "B": "kN"}, "k_n": KN, "k_s": KS,
                   "G": G_MEASURE, "diameter_mm": 2 * R, "n_k": N_K, "tolerances": list(TOLERANCES), **doc,
                   "markdown": text}
        atomic_write_text(Path(args.out), strict_json.dumps(json.loads(json.dumps(payload)), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
