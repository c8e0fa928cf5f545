"""``grainmech reproduce``: the paper's Section 4 end to end, written to a report folder.

Writes into ``--out`` (default ``reproduction/`` in the current directory): ``report.md``
(everything), ``table1.md`` ... ``table4.md`` and ``.csv`` (paper, ours, difference per component,
in the paper's units), ``findings.md``, ``claims.md`` (the statements of the paper's text,
checked), ``appendix.md`` (the ``check-appendix`` comparison), ``waves.md`` (the long-wave constants of
the same assemblies beside the A of eq. 27, and where each continuum follows the acoustic branches of the
hexagonal lattice and A, B, C, docs/dispersion.md), ``report.json`` (runtime units)
and, with the ``plot`` extra, ``figures/*.png``.  Progress goes to stderr (a live line with the
time left on a terminal); ``--quiet`` or ``--json`` silence it.
The folder is written next to the target and swapped in at the end, so an
interrupted run leaves the previous report intact and a second run overwrites
cleanly.

Tables 2-4 are computed over ``--seeds`` seeds per size (8; ``--quick``: 2, N = 288 only) as an
ensemble (:mod:`grainmech.runtime.report.seeds`) on an embedded Dask LocalCluster (or
``--scheduler``).  Its results store is ``OUT/store/`` unless ``--store DIR``: a rerun computes only
the members the store lacks (an interrupted run keeps the members it finished), and the store is
carried into each new report folder.  docs/ensembles.md, "The reproduction".
"""

from __future__ import annotations

from pathlib import Path

from grainmech import strict_json


def add_arguments(p) -> None:
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--quick", action="store_true", help="fewer tridisperse assemblies (N = 288 only, 2 seeds)")
    p.add_argument("--json", action="store_true", help="print one JSON object {tables, findings} on stdout")
    p.add_argument("--seed", type=int, default=None, help="seed of the tridisperse packings (default 2015)")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures even if matplotlib is installed")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--seeds", type=int, default=None, metavar="K",
                   help="tridisperse packings per size: seeds SEED, SEED+1, ... (default 8; --quick: 2)")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="results store of the tridisperse members (default OUT/store; a rerun skips what it holds)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the members on an existing Dask cluster (default $GRAINMECH_SCHEDULER, else an "
                        "embedded LocalCluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded cluster (default: one per core)")


def run(args) -> int:
    import time

    t_start = time.perf_counter()
    from grainmech.runtime import progress
    from grainmech.runtime.report import render
    from grainmech.runtime.report import reproduce as report
    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.scenes.outdir import swap_folder
    from grainmech.runtime.report.figures import write_figures

    if args.quiet or args.json:
        progress.set_quiet(True)
    from grainmech.runtime.scenes import outdir

    out = Path(args.out).resolve()
    if args.seeds is not None and args.seeds < 1:
        raise ValueError(f"--seeds: expected an integer >= 1, got {args.seeds}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected an integer >= 1, got {args.workers}")
    from grainmech.runtime.ensembles.ensemble import MAX_MEMBERS, check_workers

    # bounded before anything is planned: the members of one ensemble, the embedded cluster's workers
    if args.seeds is not None and args.seeds > MAX_MEMBERS:
        raise ValueError(f"--seeds = {args.seeds if args.seeds < 10**20 else 'a huge integer'} is more than the "
                         f"{MAX_MEMBERS} members an ensemble may have")
    check_workers(args.workers)
    from grainmech.runtime.ensembles.cluster import scheduler_address

    # the store lives in the report folder unless --store says otherwise; it moves into each new folder
    store = out / "store" if args.store is None else Path(args.store).expanduser().resolve()
    if store != out / "store" and store.is_relative_to(out):
        raise ValueError(f"--store {args.store} is inside --out {args.out}, which each run replaces whole; "
                         f"give {out / 'store'} (the default) or a folder outside it")
    # the report folder is replaced whole at the end: the rule of every output folder, checked before any
    # work; its own store (OUT/store) is listed in its marker, so that a rerun may carry it over
    inputs = {"the store": store if store != out / "store" else None}
    outdir.prepare_folder(out, "reproduction", inputs)
    outdir.write_marker(out, "reproduction", files=["store"])
    kw = {} if args.seed is None else {"seed": args.seed}
    rep = report.reproduce(quick=args.quick, n_seeds=args.seeds, store=store,
                           scheduler=scheduler_address(args.scheduler), n_workers=args.workers, **kw)

    try:
        from grainmech.derive.appendix import compare

        appendix = compare()
        appendix_text = appendix.to_table()
        appendix_json = appendix.to_json_dict()
        appendix_findings = list(appendix.findings)
    except ImportError as exc:  # derive needs sympy, a declared dependency; say so rather than fail
        appendix_text = f"appendix comparison unavailable: {exc}\n"
        appendix_json, appendix_findings = None, []

    payload = rep.to_json_dict()
    if appendix_json is not None:
        payload["appendix"] = appendix_json
    # waves (docs/dispersion.md): the long-wave constants of the same assemblies beside the A of eq. (27)
    from grainmech.runtime.report.waves import waves_section

    seed = rep.meta["seed"]
    with progress.task("waves: long-wave constants of A, B, C and the packings, where each continuum follows them"):
        waves_md, payload["waves"] = waves_section(
            quick=args.quick, sizes=rep.meta["sizes"], seeds=(seed,),
            assemblies={(n, seed): a for n, a in rep.assemblies.items()}, validity=True)

    def fill(tmp: Path) -> None:
        # every file of the report goes into a fresh folder, swapped in whole (runtime/scenes/outdir.py):
        # an interrupted run leaves the previous report, never a mix
        write = lambda name, text: atomic_write_text(tmp / name, text)  # noqa: E731
        findings_md = render.findings_markdown(rep, appendix_findings)
        claims_md = render.claims_markdown(rep)
        parts = [render.header(rep, report.K_N), findings_md, claims_md]
        for name in ("1", "2", "3", "4"):
            md = render.table_markdown(rep, name)
            write(f"table{name}.md", md)
            write(f"table{name}.csv", render.table_csv(rep, name))
            parts.append(md)
        write("findings.md", findings_md)
        write("claims.md", claims_md)
        write("appendix.md", "```\n" + appendix_text + "```\n")
        parts += ["## The appendix matrices, entry by entry", "", "```", appendix_text, "```"]
        write("waves.md", waves_md)
        parts.append(waves_md)
        write("report.json", strict_json.dumps(payload, indent=1))
        if not args.no_figures:
            from grainmech.runtime.report.wave_validity import figure_validity

            note = write_figures(rep, tmp / "figures", extra=(
                ("continua_beside_the_assembly.png", lambda: figure_validity(payload["waves"]["validity"])),))
            if note:
                parts += ["", note]
        write("report.md", "\n".join(parts) + "\n")
        kept = out / "store"
        if kept.is_dir():
            # last, so that an interrupted report keeps the store where the next run looks for it (a
            # store left there by an earlier run is kept too when this one used --store)
            kept.rename(tmp / "store")

    swap_folder(out, fill, kind="reproduction", inputs=inputs)
    # the last line of the run, after every step (the tables, the waves, the figures, the swap)
    progress.message(f"grainmech reproduce: done in {progress.format_seconds(time.perf_counter() - t_start)}: "
                     f"wrote {out}/report.md, tables 1-4, findings, claims, waves"
                     + ("" if args.no_figures else " and figures"))
    if args.json:
        print(strict_json.dumps({"tables": payload["tables"], "findings": payload["findings"], "claims": payload["claims"]},
                         indent=1, allow_nan=False))
    return 0

