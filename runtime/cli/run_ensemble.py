"""``grainmech run ENSEMBLE.toml``: the part of ``grainmech run`` for scenes with an ``[ensemble]`` section.

``--plan`` lists the members, what each computes and what the store already holds; without it the
members the store lacks run on Dask (an embedded LocalCluster with one worker process per core,
or the cluster at ``--scheduler`` / ``$GRAINMECH_SCHEDULER``), with a progress line on stderr, and
``ensemble.json``, ``ensemble.md``, ``ensemble.csv`` (+ ``convergence.png``) are written into the
scene's ``[output] dir``.  ``--json`` prints the summary document on stdout and no progress.
Schema: ``docs/ensembles.md``.
"""

from __future__ import annotations

from grainmech import strict_json


def add_arguments(p) -> None:
    g = p.add_argument_group("ensembles (scenes with an [ensemble] section; docs/ensembles.md)")
    g.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster (e.g. tcp://host:8786); default $GRAINMECH_SCHEDULER, "
                        "else an embedded LocalCluster started and stopped by the command")
    g.add_argument("--workers", metavar="N", type=int, default=None,
                   help="worker processes of the embedded cluster (default: one per core)")
    g.add_argument("--store", metavar="DIR", default=None,
                   help="results store folder (overrides [ensemble] store and $GRAINMECH_STORE)")
    g.add_argument("--json", action="store_true", help="print the summary as JSON on stdout; no progress line")


def run(args) -> int:
    from grainmech.runtime import progress
    from grainmech.runtime.ensembles import ensemble as en
    from grainmech.runtime.ensembles.store import Store

    en.check_workers(args.workers)  # before the members are planned or a cluster is started
    ens = en.load_ensemble(args.scene, store=args.store, out=args.out,
                           allow_outside=getattr(args, "allow_outside", False))
    rows = en.member_status(ens, Store(ens.store))
    if args.plan:
        print(strict_json.dumps(rows, indent=1) if args.json else en.format_plan(ens, rows))
        return 0
    from grainmech.runtime.ensembles.run import run_ensemble

    progress.set_quiet(bool(args.quiet or args.json))   # the one progress mechanism (runtime/progress.py)
    doc = run_ensemble(ens, scheduler=args.scheduler, n_workers=args.workers, progress=True)
    c = doc["counts"]
    if args.json:
        print(strict_json.dumps({k: doc[k] for k in ("ensemble", "store", "counts", "members", "outputs", "seconds")},
                         indent=1, default=str))
    else:
        progress.message(f"[grainmech run {ens.name}] wrote {', '.join(doc['outputs'])} ({doc['seconds']:.1f} s)")
        print(f"ensemble {ens.name}: {c['members']} members, {c['done']} done ({c['ran']} computed now, "
              f"{c['skipped']} from the store), {c['failed']} failed")
        for m in doc["members"]:
            if m["status"] == "failed":
                print(f"  FAILED {m['label']}: {m['error']}")
    return 0 if c["failed"] == 0 else 3
