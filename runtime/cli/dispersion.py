"""``grainmech dispersion``: Bloch branches of an assembly beside the Cauchy, gradient and micromorphic continua.

Along directions (``--direction DEG``, repeatable; default 0 and 90) it prints, per model, the
frequency and the wavelength (in mean grain diameters) up to which the model's acoustic branches
follow the assembly's within 1 % and 5 %, and the long-wave constants ``c(n)``, ``d(n)``.  Along
a ``--path`` of wave vectors it prints the branches.  ``--json`` prints everything as JSON;
``--out DIR`` writes ``dispersion.json`` and, with matplotlib, ``dispersion.png``.

Sphere assemblies (``sc``, ``bcc``, ``fcc``, ``spheres:N:SEED``): a direction is a vector
``--direction 1,1,0`` (any nonzero length; default 1,0,0, 1,1,0 and 1,1,1) and a path point
``k1,k2,k3``; the models are ``cauchy`` and ``inertia_gradient_longwave``
(:mod:`grainmech.runtime.mechanics.wave_models_3d`), the models of the plane are refused by name.  An
angle on spheres, or a vector on disks, is an error.

Units: wave vectors in 1/mm, omega in rad/s, c in GPa, d in kN (GPa mm^2), rho in kg/m^3.
"""

from __future__ import annotations

import argparse
import sys

from grainmech import strict_json

DEFAULTS = {"kn": 17.5, "ks": 8.75, "kns": 0.0, "G": 0.0, "rho": 2650.0}


#: The files ``--out`` receives (an output folder of grainmech: runtime/scenes/outdir.py).
DISPERSION_FILES = ("dispersion.json", "dispersion.png")

def add_arguments(parser: argparse.ArgumentParser) -> None:
    from grainmech.runtime.assembly import SPEC_HELP

    parser.add_argument("--assembly", required=True, help=SPEC_HELP)
    parser.add_argument("--direction", action="append", default=None,
                        help="direction of the wave vectors: disks (2-D) an angle in degrees from x1 (default 0 and "
                             "90); spheres (3-D) a vector 'n1,n2,n3' of any nonzero length, e.g. 1,1,0 (default "
                             "1,0,0, 1,1,0 and 1,1,1); repeatable")
    parser.add_argument("--path", default=None,
                        help="polyline of wave vectors in 1/mm, 'k1,k2;k1,k2;...' (spheres 'k1,k2,k3;...'; instead "
                             "of --direction)")
    parser.add_argument("--kmax", type=float, default=None, help="largest |k| along a direction, 1/mm (default: the boundary of the cell's first Brillouin zone along "
                             "it; beyond it the branches are folded, and a warning says so)")
    parser.add_argument("--nk", type=int, default=32, help="wave vectors per direction or path segment (default 32)")
    parser.add_argument("--branches", type=int, default=6, help="number of branches (default 6)")
    parser.add_argument("--models", default=None,
                        help="comma-separated subset of cauchy,gradient,micromorphic,inertia_gradient_longwave,"
                             "inertia_gradient,relaxed_micromorphic,cosserat,inertia_gradient_optical ('' for none; default "
                             "cauchy,gradient,micromorphic); "
                             "spheres: of cauchy,inertia_gradient_longwave,inertia_gradient_optical,cosserat (default the first two). "
                             "inertia_gradient_longwave has l^2 = -d/c from the long waves (every constant determined); "
                             "inertia_gradient_optical adds the lowest optical branch with its exact k = 0 cut-off and "
                             "curvature (determined); "
                             "inertia_gradient and relaxed_micromorphic are fitted on the training directions "
                             "7.5 + 15 j deg and judged on the others; cosserat is refused where its "
                             "energy is indefinite (touching disks need G > K_s R^2; touching spheres G > K_s R^2 and G_t > 0)")
    parser.add_argument("--A-from", dest="A_from", default="longwave",
                        help="A of the gradient model: longwave (fit of the expansion), paper or periodic (identify)")
    parser.add_argument("--micro-from", dest="micro_from", default="paper",
                        help="C^m and A of the micromorphic model: paper (eqs. 26-27) or periodic")
    parser.add_argument("--kn", type=float, default=DEFAULTS["kn"], help="K_n, kN/mm (default 17.5)")
    parser.add_argument("--ks", type=float, default=DEFAULTS["ks"], help="K_s, kN/mm (default 8.75)")
    parser.add_argument("--kns", type=float, default=DEFAULTS["kns"], help="K_ns, kN/mm (default 0)")
    parser.add_argument("--G", type=float, default=DEFAULTS["G"], help="moment stiffness G, kN mm (default 0)")
    parser.add_argument("--Gt", dest="G_t", type=float, default=None,
                        help="spheres only: twisting stiffness G_t about the contact normal, kN mm (default G)")
    parser.add_argument("--rho", type=float, default=DEFAULTS["rho"], help="grain density, kg/m^3 (default 2650)")
    parser.add_argument("--method", default="auto",
                        help="eigensolver of the discrete branches: auto (default), dense, sparse (shift-invert, one "
                             "complex factorisation per wave vector) or subspace (folded long waves, one real "
                             "factorisation; large cells, docs/dispersion.md)")
    parser.add_argument("--spectral", action="store_true",
                        help="plane-wave spectral functions instead of branches: per wave vector on the cell's "
                             "reciprocal lattice and polarisation, S(omega), its peak omega and width gamma (rad/s) "
                             "with uncertainties (Lanczos; docs/dispersion.md)")
    parser.add_argument("--wavevector", action="append", default=None,
                        help="with --spectral: a wave vector 'k1,k2' in 1/mm on the cell's reciprocal lattice "
                             "(repeatable; default: --nk lattice vectors up to --kmax along each --direction)")
    parser.add_argument("--steps", type=int, default=1000, help="with --spectral: Lanczos steps (default 1000)")
    parser.add_argument("--unfold", action="store_true",
                        help="Cauchy and the long-wave inertia gradient against the acoustic branches unfolded "
                             "past the cell's first zone (the dominant Bloch mode of each branch's plane wave), to a "
                             "wavelength of 2 d along each --direction (default: disks every 15 deg, spheres the "
                             "cube axes 1,0,0 1,1,0 1,1,1), --nk wave vectors; "
                             "1 %% and 5 %% wavelengths and where the branches end (docs/dispersion.md)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument("--out", default=None, help="folder for dispersion.json and dispersion.png")
    from grainmech.runtime.cli import plausible

    plausible.add_argument(parser)


def parse_path(text: str, dim: int = 2):
    """'k1,k2;k1,k2;...' -> [p, 2] floats (spheres 'k1,k2,k3;...' -> [p, 3]; a whitelist parser: numbers, commas,
    semicolons)."""
    import numpy as np

    form = "'k1,k2'" if dim == 2 else "'k1,k2,k3'"
    pts = []
    for i, part in enumerate(str(text).split(";")):
        bits = [b.strip() for b in part.split(",")]
        if len(bits) != dim:
            other = {2: " (a 3-D point on a 2-D assembly of disks)", 3: " (a 2-D point on a 3-D assembly of spheres)"}
            raise ValueError(f"--path point {i + 1} {part!r}: expected {form} (1/mm)"
                             + (other[dim] if len(bits) in (2, 3) else ""))
        try:
            pts.append([float(b) for b in bits])
        except ValueError:
            raise ValueError(f"--path point {i + 1} {part!r}: not {('two', 'three')[dim - 2]} numbers") from None
    p = np.array(pts)
    if p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"--path needs at least two finite points {form[:-1]};{form[1:]}")
    return p


#: the heads of the assembly specs of each dimension (runtime/assembly/spec.py); a file is read to know
SPEC_DIM = {"a": 2, "b": 2, "c": 2, "hexagonal": 2, "tridisperse": 2, "sc": 3, "bcc": 3, "fcc": 3, "spheres": 3}


def spec_dim(spec: str) -> int | None:
    """The dimension of an assembly spec from its text (no assembly built), None for a file."""
    return SPEC_DIM.get(str(spec).strip().split(":")[0].lower())


def parse_directions(texts, dim: int) -> tuple:
    """``--direction`` values: angles in degrees (disks) or vectors 'n1,n2,n3' (spheres), with an error naming the
    mismatch (an angle on spheres, a vector on disks)."""
    out = []
    for t in texts:
        bits = [b.strip() for b in str(t).split(",")]
        try:
            vals = [float(b) for b in bits]
        except ValueError:
            raise ValueError(f"--direction {t!r}: expected {'an angle in degrees' if dim == 2 else 'a vector n1,n2,n3'}"
                             ", not a number") from None
        if dim == 2:
            if len(vals) != 1:
                raise ValueError(f"--direction {t!r} is a vector, but the assembly is 2-D (disks): a 2-D direction is "
                                 "an angle in degrees from x1, e.g. --direction 30")
            if not abs(vals[0]) <= 360.0:
                raise ValueError(f"--direction must be an angle in degrees within [-360, 360], got {vals[0]!r}")
            out.append(vals[0])
        else:
            if len(vals) != 3:
                raise ValueError(f"--direction {t!r}: the assembly is 3-D (spheres), whose direction is a vector of "
                                 "three components n1,n2,n3 (e.g. --direction 1,1,0), not an angle")
            import math

            if not all(math.isfinite(v) for v in vals) or not any(v != 0 for v in vals):
                raise ValueError(f"--direction {t!r}: a 3-D direction must be a finite nonzero vector")
            out.append(tuple(vals))
    return tuple(out)


def _models(text: str | None, dim: int = 2, name: str = "") -> tuple[str, ...]:
    from grainmech.runtime.mechanics.wave_models import MODELS
    from grainmech.runtime.mechanics.wave_models_3d import DEFAULT_MODELS_3D, refuse_plane_models

    if text is None:
        return DEFAULT_MODELS_3D if dim == 3 else ("cauchy", "gradient", "micromorphic")
    models = tuple(m.strip() for m in str(text).split(",") if m.strip())
    if dim == 3:
        try:
            refuse_plane_models(models, name)
        except ValueError as e:
            raise ValueError(f"--models: {e}") from None
        return models
    for m in models:
        if m not in MODELS:
            raise ValueError(f"--models: unknown model {m!r}; expected some of {', '.join(MODELS)}")
    return models


def _path_result(asm, args, models) -> dict:
    import numpy as np

    from grainmech.runtime.mechanics.dispersion import dispersion, path

    kv = path(parse_path(args.path, asm.dim), args.nk, dim=asm.dim)
    res = dispersion(asm, kv, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, rho=args.rho,
                     n_branches=args.branches, return_modes=False, method=args.method, G_t=args.G_t)
    out = res.to_dict()
    out["assembly"] = asm.name
    if models and asm.dim == 3:
        from grainmech.runtime.mechanics.longwave import long_wave

        lw = long_wave(asm, k_n=args.kn, k_s=args.ks, G=args.G, G_t=args.G_t, rho=args.rho)
        from grainmech.runtime.mechanics.wave_models_3d import DIRECTIONS_3D

        out["long_wave"] = lw.to_dict_directions(np.array(DIRECTIONS_3D, dtype=float))
        out["note"] = "models along a path are not compared (validity ranges are computed along --direction)"
    elif models:
        from grainmech.runtime.mechanics.wave_models import study

        s = study(asm, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, rho=args.rho, directions_deg=(),
                  models=models, A_from=args.A_from, micro_from=args.micro_from)
        out["long_wave"] = s["long_wave"]
        out["note"] = "models along a path are not compared (validity ranges are computed along --direction)"
    out["cumulative_k"] = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(kv, axis=0).T))]).tolist()
    return out


def _text_3d(r: dict) -> list[str]:
    """The text report of a sphere assembly (:func:`wave_models_3d.study_3d`)."""
    lines = [f"assembly {r['assembly']} (3-D): rho = {r['rho']:g} kg/m^3, rho_bar = {r['rho_bar']:.6g} kg/m^3, mean "
             f"diameter {r['mean_diameter_mm']:.4g} mm", "",
             "long waves: rho_bar omega^2 = c k^2 + d k^4 (c GPa, d kN), three branches by ascending c"]
    for n, c, d in zip(r["long_wave"]["directions"], r["long_wave"]["c"], r["long_wave"]["d"]):
        lines.append(f"  n = ({n[0]:.4g}, {n[1]:.4g}, {n[2]:.4g}): c = " + ", ".join(f"{x:.6g}" for x in c)
                     + "   d = " + ", ".join(f"{x:.6g}" for x in d))
    for e in r["directions"]:
        v = e["direction"]
        lines += ["", f"direction ({v[0]:g}, {v[1]:g}, {v[2]:g}), |k| up to {max(e['k']):.4g} 1/mm:"]
        for m, me in e["models"].items():
            if me.get("refused"):
                lines.append(f"  {m:<26} refused: {me['refused']}")
                continue
            lines.append(f"  {m:<26} " + _validity_text(me["validity"]) + ("" if me["stable"] else " [unstable]"))
        lines += _optical_text(e.get("optical"))
    return lines


def _validity_text(validity: list[dict]) -> str:
    """One model's validity entries (``wave_models.Validity.to_dict``) as the text output's words."""
    parts = []
    for v in validity:
        if v["k_per_mm"] is None:
            parts.append(f"{100 * v['tol']:g} %: not even at the first |k|")
        else:
            tail = " (whole range)" if v["whole_range"] else ""
            parts.append(f"{100 * v['tol']:g} %: omega <= {v['omega_rad_s']:.4g} rad/s, wavelength >= "
                         f"{v['wavelength_in_diameters']:.3g} d{tail}")
    return "; ".join(parts)


def _text(r: dict) -> list[str]:
    if r.get("dim") == 3:
        return _text_3d(r)
    lines = [f"assembly {r['assembly']}: rho = {r['rho']:g} kg/m^3, rho_bar = {r['rho_bar']:.6g} kg/m^3, mean diameter "
             f"{r['mean_diameter_mm']:.4g} mm, micro-inertia ell2 = {r['ell2']:.4g} mm^2",
             f"constants: {', '.join(f'{k} from {v}' for k, v in r['constants'].items())}", ""]
    lw = r["long_wave"]
    lines.append("long waves: rho_bar omega^2 = c k^2 + d k^4 (c GPa, d kN), branches by ascending c")
    for i in range(0, len(lw["angles_deg"]), 12):
        c, d = lw["c"][i], lw["d"][i]
        lines.append(f"  {lw['angles_deg'][i]:6.1f} deg: c = {c[0]:.6g}, {c[1]:.6g}   d = {d[0]:.6g}, {d[1]:.6g}")
    fit = lw["plane_wave_fit"]
    lines.append(f"  plane-wave part of A: {fit['rank']} of 15 combinations determined, condition {fit['condition']:.3g}, "
                 f"fit residual {fit['residual']:.2g}")
    for e in r["directions"]:
        lines += ["", f"direction {e['angle_deg']:g} deg, |k| up to {max(e['k']):.4g} 1/mm:"]
        for m, me in e["models"].items():
            if me.get("refused"):
                lines.append(f"  {m:<25} refused: {me['refused']}")
                continue
            if me["validity"] is None:
                lines.append(f"  {m:<25} not judged: {me.get('null', '')}")
                continue
            flag = "" if me.get("stable", True) else " [unstable: indefinite energy]"
            lines.append(f"  {m:<25} " + _validity_text(me["validity"]) + flag)
        lines += _optical_text(e.get("optical"))
    return lines


def _optical_text(opt: dict | None) -> list[str]:
    """The lowest optical branch of one direction (runtime/mechanics/optical.py) and the models that have one."""
    if not opt or opt["discrete"].get("cutoff_rad_s") is None:
        return []
    out = [f"  lowest optical branch: cut-off {opt['discrete']['cutoff_rad_s']:.5g} rad/s at k = 0, followed by its mode"]
    for m, o in opt["models"].items():
        if "discrete_cutoff_rad_s" not in o:
            continue
        if o.get("cutoff_relative_error") is None:
            out.append(f"    {m:<25} {o.get('null', '')}")
            continue
        parts = []
        for v in o["validity"]:
            parts.append(f"{100 * v['tol']:g} %: " + (f"wavelength >= {v['wavelength_in_diameters']:.3g} d"
                                                       + (" (whole range)" if v["whole_range"] else "")
                                                       if v["wavelength_in_diameters"] is not None else "none"))
        out.append(f"    {m:<25} cut-off {o['cutoff_rad_s']:.5g} rad/s ({100 * o['cutoff_relative_error']:.3g} % off); "
                   + "; ".join(parts))
    return out


def write_figure(r: dict, path) -> str | None:
    """:func:`dispersion_figure` of ``r`` saved to ``path`` (PNG, atomically); None without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    from grainmech.atomic import atomic_write

    fig = dispersion_figure(r)
    try:
        atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    finally:
        plt.close(fig)
    return str(path)


def dispersion_figure(r: dict):
    """Discrete branches as points, the models as lines (where real), one panel per direction, the legend
    below the data; a model branch that becomes imaginary or absent is marked and named in the legend."""
    import matplotlib.pyplot as plt
    import numpy as np

    dirs = r["directions"]
    fig, axes = plt.subplots(1, len(dirs), figsize=(5.5 * len(dirs), 5.2), squeeze=False)
    styles = {"cauchy": "-", "gradient": "--", "micromorphic": ":", "inertia_gradient": "-.", "cosserat": (0, (5, 1)),
              "relaxed_micromorphic": (0, (3, 1, 1, 1)), "inertia_gradient_longwave": (0, (1, 1)),
              "inertia_gradient_optical": (0, (5, 2, 1, 2))}
    for ax, e in zip(axes[0], dirs):
        k = np.array(e["k"])
        w = np.array(e["omega"])
        for b in range(w.shape[1]):
            ax.plot(k, w[:, b], "o", ms=3, color="k", label="assembly (Bloch)" if b == 0 else None)
        for m, me in e["models"].items():
            if me.get("omega") is None:
                continue
            colour = f"C{list(styles).index(m)}"
            # a model's branch is drawn only where it is real and positive; where omega^2 < 0 (imaginary
            # omega: the model is unstable there) or the branch does not exist, nothing is drawn along
            # omega = 0, and the legend says from which |k| on
            wm = np.array([[np.nan if x is None else x for x in row] for row in me["omega"]], dtype=float)
            bad = ~(np.isfinite(wm) & (wm > 0))
            for b in range(wm.shape[1]):
                # the style as linestyle=: a dash tuple such as (0, (5, 1)) is not a format string
                ax.plot(k, np.where(bad[:, b], np.nan, wm[:, b]), linestyle=styles.get(m, "-"), lw=1.2, color=colour,
                        label=m if b == 0 else None)
            gone = bad[1:].any(axis=1)                     # k = 0 itself has omega = 0 on every acoustic branch
            if gone.any():
                k0 = k[1:][gone][0]
                ax.plot([k0], [0.0], "v", color=colour, ms=7, clip_on=False,
                        label=f"{m}: a branch imaginary or absent from |k| = {k0:.3g}/mm on")
        top = np.nanmax(w) * 1.1
        ax.set_ylim(0, top)
        ax.set_xlabel("|k| [1/mm]")
        ax.set_ylabel("omega [rad/s]")
        where = (f"direction {e['angle_deg']:g} deg" if "angle_deg" in e else
                 "direction (" + ", ".join(f"{x:g}" for x in e["direction"]) + ")")
        ax.set_title(f"{r['assembly']}\n{where}", fontsize=9)
        # below the axes: a legend inside would cover branches
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    return fig


def _check_sphere_options(args) -> None:
    """The options of the plane that a sphere assembly refuses (before anything is built)."""
    if args.kns != 0:
        raise ValueError("--kns must be 0 for spheres (3-D): a contact isotropic in its tangent plane has no K_ns")
    if args.method == "subspace":
        raise ValueError("--method subspace is for disks (2-D); for spheres use auto, dense or sparse")
    if args.spectral:
        raise ValueError("--spectral is for disks (2-D) on the command line; the spectral functions of sphere cells "
                         "are computed in Python (grainmech.runtime.mechanics.spectral.spectral_functions)")


def check_constants(args) -> None:
    """The grain-pair constants and the density of the command line, each a finite number in its range
    (runtime/bounds.py), before anything is built."""
    from grainmech.runtime.bounds import number

    for opt, v, kw in (("--kn", args.kn, {"positive": True}), ("--ks", args.ks, {"nonnegative": True}),
                       ("--kns", args.kns, {}), ("--G", args.G, {"nonnegative": True}),
                       ("--rho", args.rho, {"positive": True}), ("--Gt", args.G_t, {"nonnegative": True})):
        if v is not None:
            number(opt, v, **kw)


def _unfold(args) -> int:
    """``--unfold``: its options checked before anything is built, then :mod:`.dispersion_unfold`."""
    from grainmech.runtime.bounds import count
    from grainmech.runtime.cli.dispersion_unfold import run_unfold

    if args.path is not None or args.out or args.kmax is not None or args.models is not None:
        raise ValueError("--unfold takes --direction and --nk (the line runs to a wavelength of 2 d and judges "
                         "cauchy and inertia_gradient_longwave), not --path, --out, --kmax or --models")
    dim = spec_dim(args.assembly)
    if dim == 3:
        _check_sphere_options(args)
    elif args.G_t is not None:
        raise ValueError("--Gt is for spheres (3-D): a disk has one rotation and G only")
    count("--nk", args.nk, 2, 4096)
    check_constants(args)
    if args.direction:
        args.direction = list(parse_directions(args.direction, dim or 2))
    return run_unfold(args)


def run(args) -> int:
    from pathlib import Path

    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics.wave_models import study

    from grainmech.runtime.mechanics.dispersion import METHODS

    if args.spectral:
        from grainmech.runtime.cli.dispersion_spectral import run_spectral

        if args.path is not None or args.out:
            raise ValueError("--spectral takes --wavevector or --direction/--kmax/--nk, not --path or --out")
        if spec_dim(args.assembly) == 3:
            _check_sphere_options(args)
        if args.direction:
            args.direction = list(parse_directions(args.direction, 2))   # angles, degrees
        return run_spectral(args)
    if args.wavevector:
        raise ValueError("--wavevector needs --spectral")
    if args.unfold:
        return _unfold(args)
    dim = spec_dim(args.assembly)
    models = _models(args.models, dim or 2, args.assembly) if dim is not None else None
    if args.method not in METHODS:
        raise ValueError(f"--method: unknown method {args.method!r}; expected one of {', '.join(METHODS)}")
    if args.path is not None and args.direction:
        raise ValueError("give either --direction or --path, not both")
    from grainmech.runtime.bounds import count, number
    from grainmech.runtime.mechanics.dispersion import MAX_N_K, MAX_N_K_WHY

    # every number of the command line checked before anything is built (runtime/bounds.py)
    count("--nk", args.nk, 2, MAX_N_K, MAX_N_K_WHY)
    count("--branches", args.branches, 1, 10_000)
    check_constants(args)
    if args.kmax is not None:
        number("--kmax", args.kmax, positive=True)
    directions = parse_directions(args.direction or (), dim) if dim is not None else None
    from grainmech.runtime.cli import plausible

    plausible.warn(args, {"--kn": args.kn, "--ks": args.ks, "--kns": args.kns, "--G": args.G, "--rho": args.rho},
                   directions if dim == 2 else ())
    if args.path is not None and dim is not None:
        parse_path(args.path, dim)   # bad input before heavy work
    if dim == 3:
        _check_sphere_options(args)
    if args.out:                # the rule of every output folder (runtime/scenes/outdir.py), before the work
        from grainmech.runtime.scenes import outdir

        outdir.check_replaceable(args.out, writes=DISPERSION_FILES)
    asm = from_spec(args.assembly)
    if dim is None:             # a file: its dimension is known once read (a cheap load, no mechanics)
        dim = asm.dim
        models = _models(args.models, dim, asm.name)
        directions = parse_directions(args.direction or (), dim)
        if args.path is not None:
            parse_path(args.path, dim)
        if dim == 3:
            _check_sphere_options(args)
    if dim == 2 and args.G_t is not None:
        raise ValueError(f"--Gt (twisting stiffness) is for spheres; {asm.name!r} is a 2-D assembly of disks")
    if args.path is not None:
        r = _path_result(asm, args, models)
    elif dim == 3:
        from grainmech.runtime.mechanics.wave_models_3d import DEFAULT_DIRECTIONS, study_3d

        r = study_3d(asm, k_n=args.kn, k_s=args.ks, G=args.G, G_t=args.G_t, rho=args.rho,
                     directions=directions or DEFAULT_DIRECTIONS, k_max=args.kmax, n_k=args.nk,
                     n_branches=args.branches, models=models, method=args.method)
    else:
        r = study(asm, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, rho=args.rho,
                  directions_deg=tuple(directions or (0.0, 90.0)), k_max=args.kmax, n_k=args.nk,
                  n_branches=args.branches, models=models, A_from=args.A_from, micro_from=args.micro_from,
                  method=args.method)
    for line in r.get("warnings", ()):
        print(f"warning: {line}", file=sys.stderr)
    if args.out:
        out = outdir.prepare_folder(args.out, "dispersion", writes=DISPERSION_FILES)
        atomic_write_text(out / "dispersion.json", strict_json.dumps(r, indent=1))
        written = ["dispersion.json"]
        if args.path is None:
            fig = write_figure(r, out / "dispersion.png")
            written += [Path(fig).name] if fig else []
            r_note = f"wrote {out / 'dispersion.json'}" + (f" and {fig}" if fig else " (no figure: matplotlib missing)")
        else:
            r_note = f"wrote {out / 'dispersion.json'}"
        outdir.write_marker(out, "dispersion", files=written)
    if args.json:
        print(strict_json.dumps(r, indent=1))
    elif args.path is None:
        print("\n".join(_text(r)))
    else:
        print(f"assembly {r['assembly']}: {len(r['wavevectors'])} wave vectors along the path; omega [rad/s]:")
        for kv, w in zip(r["wavevectors"], r["omega"]):
            print(f"  k = ({kv[0]: .4g}, {kv[1]: .4g}) 1/mm: " + " ".join(f"{x:.5g}" for x in w))
    if args.out and not args.json:
        print(r_note)
    return 0
