"""``grainmech bench``: benchmarks of run time against error (see :mod:`grainmech.runtime.bench.benchmarks`).

Progress with the time left goes to stderr on a terminal (``--quiet`` silences it); a ``--quick``
run's goals read "not judged" in ``summary.md`` (its sizes are not those the goals are stated for).

``grainmech bench [derive|closed-forms|identify|solvers|closed-forms-3d|packing|dispersion|ensemble|all] [--out DIR] [--quick] [--max-grains N]``
writes ``DIR/<name>.json`` (machine, BLAS, medians, repeats, ratios, goals, which optional
paths ran) and ``DIR/<name>.png`` when matplotlib is installed, each file atomically.
"""

from __future__ import annotations

import argparse

from grainmech.runtime.bench.harness import BENCHMARKS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("which", nargs="?", default="all",
                        choices=[*BENCHMARKS, "all"],
                        help="which benchmark to run (default: all)")
    parser.add_argument("--out", metavar="DIR", default="bench-results",
                        help="folder for the JSON and PNG files (default: bench-results/)")
    parser.add_argument("--quick", action="store_true",
                        help="small sizes and few repeats (a smoke run of about a minute; numbers not for quoting)")
    parser.add_argument("--max-grains", metavar="N", type=int, default=None,
                        help="largest assembly of the identify and solvers benchmarks "
                             "(default 1e6 for identify's C^M run and 1e5 otherwise; 2000 with --quick)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--readme", metavar="FILE", default=None,
                        help="run nothing: regenerate FILE's speed table (README.md) from the recorded runs in docs/bench/")


def run(args) -> int:
    from grainmech.runtime import progress
    from grainmech.runtime.bench.summary import run_benchmarks

    if args.readme is not None:
        from grainmech.runtime.bench.summary import RECORDED, update_readme

        changed = update_readme(args.readme)
        print(f"grainmech bench: {'rewrote' if changed else 'up to date:'} the speed table of {args.readme} "
              f"from {RECORDED}")
        return 0
    if args.quiet:
        progress.set_quiet(True)
    paths = run_benchmarks(args.which, args.out, quick=args.quick, max_grains=args.max_grains)
    print(f"grainmech bench: wrote {len(paths)} file(s) to {args.out}"
          + (" (a --quick smoke run: its goals are not judged)" if args.quick else ""))
    return 0
