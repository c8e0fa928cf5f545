"""``grainmech plot-assembly``: draw an assembly as in Figures 3 and 4 of the paper
(the drawing is :mod:`grainmech.runtime.report.drawing`; matplotlib is the optional ``plot`` extra)."""

from __future__ import annotations

import sys
from pathlib import Path

MISSING = "install the 'plot' extra: pip install grainmech[plot]"


def add_arguments(parser) -> None:
    import argparse

    from grainmech.runtime.assembly import SPEC_HELP

    parser.add_argument("spec", help=SPEC_HELP)
    parser.add_argument("--out", default=None, help="PNG file to write (default: <spec name>.png in the current directory)")
    parser.add_argument("--contacts", action=argparse.BooleanOptionalAction, default=True,
                        help="draw the contact network (default: yes)")
    parser.add_argument("--dpi", type=int, default=150, help="resolution of the PNG (default 150)")


def _default_out(name: str) -> Path:
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name).strip("_") or "assembly"
    return Path(f"{safe}.png")


def run(args) -> int:
    from grainmech.runtime.assembly import from_spec

    # the user's input is checked first, so a bad spec is named even without the plot extra
    assembly = from_spec(args.spec)
    out = Path(args.out) if args.out else _default_out(assembly.name)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out {out}: expected a .png file name")
    if not out.parent.exists():
        raise FileNotFoundError(f"--out {out}: directory {out.parent} does not exist")
    try:
        import matplotlib
    except ImportError:
        print(MISSING, file=sys.stderr)
        return 1
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if assembly.dim == 3:
        fig = plt.figure(figsize=(7, 7))
        ax = fig.add_subplot(projection="3d")
    else:
        fig, ax = plt.subplots(figsize=(7, 7))
    from grainmech.runtime.report.drawing import plot_assembly

    plot_assembly(assembly, ax, contacts=args.contacts)
    from grainmech.atomic import atomic_write

    try:
        atomic_write(out, lambda fh: fig.savefig(fh, format="png", dpi=args.dpi, bbox_inches="tight"))
    finally:
        plt.close(fig)
    print(f"wrote {out}")
    return 0
