"""The fitted laws of a disorder-scaling ensemble, recorded from its ``ensemble.json`` (docs/dispersion.md,
"Gradient constant against the cell size").

    grainmech run docs/bench/disorder_scaling_reduced.toml --store STORE      # writes ensemble.json
    python tools/disorder_scaling.py ENSEMBLE.json [--out docs/bench/disorder_scaling.json]
                                     [--figure docs/bench/disorder_scaling.png]
    python tools/disorder_scaling.py --refit docs/bench/disorder_scaling.json --out docs/bench/disorder_scaling.json

Reads the ensemble document (strict JSON), fits the laws of every long-wave ``c``, ``d`` over the sizes and
of the damping ``Gamma(k)`` at each size (``grainmech.runtime.ensembles.run.laws_table``, the same function
the ensemble report calls) and writes them with the members' counts, whether every member is done, the
seeds done per point and the summed member seconds (through
``grainmech.atomic``); prints the verdicts.  ``--refit RECORD`` fits the laws again from a record's own
points (the per-size statistics are the laws' whole input), keeping the rest of the record: after a change of
the laws, without rerunning the members.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))   # the checkout's grainmech


def record(doc: dict, dim: int = 2) -> dict:
    """The recorded document: the ensemble's name, version, counts, member seconds, points' statistics of the
    long waves and spectra, and the laws."""
    from grainmech.runtime.ensembles.run import laws_table

    keep = ("long_wave:", "spectral:")
    c = doc["counts"]
    seeds: dict[str, list] = {}
    for m in doc["members"]:
        if m["status"] == "done":
            seeds.setdefault("@".join(str(v) for v in m["point"].values()), []).append(m["seed"])
    status = (f"complete: all {c['members']} members done" if c["done"] == c["members"] else
              f"partial: {c['done']} of the {c['members']} members done (the seeds per point below); "
              "rerunning the scene with the same store runs the rest")
    return {"ensemble": doc["ensemble"], "version": doc["version"], "counts": c, "status": status,
            "seeds": {k: sorted(v) for k, v in seeds.items()},
            "member_seconds_sum": sum(m["seconds"] or 0.0 for m in doc["members"]),
            "points": [{"values": p["values"], "n": p["n"],
                        "statistics": {q: s for q, s in p["statistics"].items() if q.startswith(keep)}}
                       for p in doc["points"]],
            "laws": laws_table(doc["points"], dim)}


def main(argv=None) -> int:
    from grainmech import strict_json
    from grainmech.atomic import atomic_write_text
    from grainmech.reading import read_text

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ensemble_json", nargs="?")
    ap.add_argument("--refit", metavar="RECORD", default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--figure", metavar="PNG", default=None,
                    help="also write the laws' figure (d against L with bands, Gamma against k) of the record")
    args = ap.parse_args(argv)
    if (args.ensemble_json is None) == (args.refit is None):
        ap.error("give either an ensemble.json or --refit RECORD")
    if args.refit:
        from grainmech.runtime.ensembles.run import laws_table

        rec = strict_json.loads(read_text(args.refit, "record", 1 << 30), args.refit)
        rec["laws"] = laws_table(rec["points"], 2)
    else:
        doc = strict_json.loads(read_text(args.ensemble_json, "ensemble.json", 1 << 30), args.ensemble_json)
        rec = record(doc)
    for grp in rec["laws"]:
        for q, r in grp["d"].items():
            print(grp["values"], q, r.get("verdict", r.get("skipped")), r.get("reason", ""))
    if args.out:
        atomic_write_text(Path(args.out), strict_json.dumps(rec, indent=1) + "\n")
    if args.figure:
        from grainmech.atomic import atomic_write
        from grainmech.runtime.ensembles.report import render_laws_figure

        png = render_laws_figure(rec)
        if png is None:
            raise SystemExit("no figure: the record has no fitted law, or matplotlib is missing")
        atomic_write(Path(args.figure), lambda fh: fh.write(png))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
