"""``grainmech run SCENE.toml``: run a scene file; ``--plan`` prints what would run and what is skipped.

The scene is validated completely before anything runs (``grainmech.runtime.scenes.scene.load_scene``); with
``--plan`` nothing heavy happens (no assembly, no derivation, no solver import), and a scene that
cannot run on this machine (too large for its memory, a missing solver) is printed as REFUSED with
the reason and exit status 1, exactly as the run would refuse it.  Progress goes to stderr; the
outputs (``results.json``, ``results.md``, ``results.csv``) go to the scene's ``[output] dir`` (or
``--out``), swapped in as a whole folder.  Paths of a scene stay inside its folder unless
``--out`` (for the output) or ``--allow-outside`` (for every path) is given.  The schema is in
``docs/scenes.md``.
"""

from __future__ import annotations



def add_arguments(p) -> None:
    p.add_argument("scene", help="scene file (TOML); see docs/scenes.md. Shipped examples: runtime/scenes/examples/*.toml")
    p.add_argument("--plan", action="store_true", help="print the steps it will run and the ones it skips, "
                                                       "and why, without running anything heavy")
    p.add_argument("--out", metavar="DIR", help="output folder (overrides [output] dir; may be anywhere)")
    p.add_argument("--allow-outside", action="store_true",
                   help="let the scene's own paths (output dir, cache_dir, assembly path) leave its folder")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    from grainmech.runtime.cli import run_ensemble  # options of scenes with an [ensemble] section

    run_ensemble.add_arguments(p)


def run(args) -> int:
    from grainmech.runtime.scenes import scene as sc
    from grainmech.runtime.ensembles.ensemble import is_ensemble

    if is_ensemble(args.scene):  # many members on Dask: docs/ensembles.md
        from grainmech.runtime.cli import run_ensemble

        return run_ensemble.run(args)
    s = sc.load_scene(args.scene, out=args.out, allow_outside=args.allow_outside)
    steps = sc.plan(s)
    if args.plan:
        print(sc.format_plan(s, steps))
        return 1 if s.refusals else 0
    from grainmech.runtime import progress  # the one progress mechanism (stderr; nothing with --quiet)

    progress.set_quiet(args.quiet)
    with progress.task(f"grainmech run {s.name}"):
        result = sc.run_scene(s, progress=lambda msg: progress.message(f"[grainmech run {s.name}] {msg}"))
    progress.message(f"[grainmech run {s.name}] wrote {', '.join(result['outputs'])} ({result['seconds']:.2f} s)")
    print(sc.format_plan(s, [sc.Step(**st) for st in result["plan"]]))
    return 0
