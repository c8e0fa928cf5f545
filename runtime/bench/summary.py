"""Running the benchmarks and the summary: ``run_benchmarks`` writes each benchmark's JSON (and PNG)
and ``summary.md``, the digest of every goal of every benchmark JSON in the folder.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from grainmech.runtime import progress
from grainmech.runtime.bench.closed_forms import bench_closed_forms, plot_closed_forms
from grainmech.runtime.bench.derive import bench_derive, plot_derive
from grainmech.runtime.bench.harness import BENCHMARKS, SCHEMA, machine_line, pyplot, machine_info, write_json
from grainmech.runtime.bench.identify import bench_identify, plot_identify
from grainmech.runtime.bench.solvers import bench_solvers, plot_solvers

#: the verdict of a goal in a --quick run: its sizes are not those the goal is stated for
NOT_JUDGED = "not judged (--quick)"
#: relative run time of each benchmark in a full run (docs/benchmarks.md), for the time left of `bench all`
WEIGHTS = {"derive": 3.0, "closed-forms": 25.0, "identify": 20.0, "solvers": 10.0, "closed-forms-3d": 30.0,
           "packing": 20.0, "dispersion": 40.0, "ensemble": 10.0, "identify-3d": 30.0,
           "spectral": 15.0, "models": 15.0}
WEIGHTS_QUICK = {"derive": 2.0, "closed-forms": 1.0, "identify": 0.5, "solvers": 0.5, "closed-forms-3d": 1.0,
                 "packing": 1.0, "dispersion": 2.0, "ensemble": 1.0, "identify-3d": 1.0,
                 "spectral": 1.0, "models": 1.0}


def _measure_other(name: str, out: Path, quick: bool, log):
    """``(result, plot)`` of the benchmarks that live in a module of their own, each called through its
    measuring entry (the harness below adds the machine, the date and the command, and writes the JSON)."""
    if name == "closed-forms-3d":
        from grainmech.runtime.bench import closed_forms_3d as m

        return m.run(out=None, quick=quick, log=log), None
    if name == "identify-3d":
        from grainmech.runtime.bench import identify_3d as m

        return m.run(out=None, quick=quick, log=log), None
    if name == "packing":
        from grainmech.runtime.bench import packing as m

        return m.bench_packing(quick=quick, log=log), None
    if name == "dispersion":
        from grainmech.runtime.bench import dispersion as m

        return m.run(quick=quick, out_dir=out, log=log), m.plot
    if name == "spectral":
        from grainmech.runtime.bench import spectral as m

        return m.run(out_dir=None, cache_dir=out / "cache", quick=quick, log=log), None
    if name == "models":
        from grainmech.runtime.bench import models as m

        return m.run(out_dir=None, cache_dir=out / "cache", quick=quick, log=log), None
    from grainmech.runtime.bench import ensemble as m   # writes its own store under out/

    return (m.run(out, n_members=4, n_grains=64) if quick else m.run(out)), None


def _verdict(v, quick: bool = False) -> str:
    if quick:
        return NOT_JUDGED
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
            lines += [f"Machine: {machine_line(d)}; {m.get('memory_gb')} GB; Python {m.get('python')}, "
                      f"numpy {m.get('numpy')}, scipy {m.get('scipy')}; OPENBLAS_CORETYPE set: "
                      f"{m.get('openblas_coretype_set')}; optional packages: "
                      + ", ".join(f"{k} {v or 'not installed'}" for k, v in m.get("optional", {}).items()) + ".", ""]
    lines += ["| benchmark | finished (load at start), wall | goal | measured | verdict |", "|---|---|---|---|---|"]
    if any(d.get("quick") for d in docs.values()):
        lines[-2:-2] = [f"Runs marked QUICK are smoke runs at small sizes: their goals read '{NOT_JUDGED}'.", ""]
    for name, d in docs.items():
        la = d.get("machine", {}).get("load_average_at_start")
        when = f"{d.get('created', '?')} ({la[0] if la else '?'}), {d.get('wall_s', 0):.0f} s" + (
            ", QUICK" if d.get("quick") else "")
        # goals as written by the harness ({name: {...}}) or as some modules list them ([{"goal": ...}])
        for goal, g in goals_by_name(d.get("goals", {})).items():
            parts = {k: v for k, v in g.items() if isinstance(v, dict) and "pass" in v} if isinstance(g, dict) else {}
            if parts:  # one row per compared baseline
                for sub, gv in parts.items():
                    lines.append(f"| {name} | {when} | {goal} vs {sub} | {_fmt({k: v for k, v in gv.items() if k not in ('pass', 'judged')})} "
                                 f"| {_verdict(gv.get('pass'), d.get('quick'))} |")
            else:
                lines.append(f"| {name} | {when} | {goal} | {_fmt({k: v for k, v in g.items() if k not in ('pass', 'judged')})} "
                             f"| {_verdict(g.get('pass'), d.get('quick'))} |")
    return "\n".join(lines) + "\n"


def run_benchmarks(which: str = "all", out: Path | str = "bench-results", quick: bool = False,
                   max_grains: int | None = None, log=progress.message) -> list[Path]:
    """Run the chosen benchmark(s); write ``<name>.json`` (+ ``.png``) and ``summary.md`` into ``out``;
    return the paths.  Progress (with the time left on a terminal) through :mod:`grainmech.runtime.progress`."""
    if which != "all" and which not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {which!r}; choose from {', '.join(BENCHMARKS)} or all")
    if max_grains is not None and max_grains < 100:
        raise ValueError(f"--max-grains must be at least 100, got {max_grains}")
    from grainmech.runtime.scenes import outdir

    names = BENCHMARKS if which == "all" else (which,)
    # the rule of every output folder (runtime/scenes/outdir.py): absent, empty or one grainmech wrote
    writes = {"summary.md", "cache"} | {f"{n.replace('-', '_')}.{x}" for n in names for x in ("json", "png")}
    out = outdir.prepare_folder(out, "bench", writes=writes)
    plt = pyplot()
    paths: list[Path] = []
    weights = WEIGHTS_QUICK if quick else WEIGHTS
    with progress.task("grainmech bench " + which + (" --quick" if quick else ""),
                       total=sum(weights[nm] for nm in names)) as job:
        for name in names:
            paths += _run_one(name, out, quick, max_grains, plt, log)
            outdir.write_marker(out, "bench", files=[p.name for p in paths] + [c.name for c in [out / "cache"]
                                                                           if c.is_dir()])
            job.advance(weights[name], note=f"bench {name} done")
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
    outdir.write_marker(out, "bench", files=["summary.md"])
    log(f"wrote {out / 'summary.md'}")
    return paths


def goals_by_name(goals) -> dict:
    """Goals as ``{name: {..., "pass": bool | None}}`` (the summary's form) from a module that lists them
    as ``[{"goal" | "what": text, "verdict": "pass" | "fail" | ..., ...}]``."""
    if isinstance(goals, dict):
        return goals
    out = {}
    for i, g in enumerate(goals):
        name = g.get("goal") or g.get("what") or f"goal {i + 1}"
        rest = {k: v for k, v in g.items() if k not in ("goal", "what", "verdict")}
        if "pass" not in rest:
            rest["pass"] = rest.pop("met") if "met" in rest else {"pass": True, "fail": False}.get(
                str(g.get("verdict")).lower())
        out[name] = rest
    return out


def harness_record(name: str, res: dict, machine: dict, wall_s: float, command: str) -> dict:
    """A benchmark's result ``res`` as the record ``grainmech bench`` writes and :func:`summary_markdown` reads:
    the harness's ``machine``, the module's own machine description (BLAS threads, load) as
    ``machine_detail``, the goals by name (:func:`goals_by_name`); ``created`` is now unless ``res`` has it."""
    res = dict(res)
    if "machine" in res:
        res["machine_detail"] = res.pop("machine")
    res.pop("schema", None)
    res["goals"] = goals_by_name(res.get("goals", {}))
    doc = {"schema": SCHEMA, "benchmark": name, "machine": machine, "wall_s": wall_s,
           "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command, "plot": None}
    doc.update(res)
    return doc


def _run_one(name: str, out: Path, quick: bool, max_grains, plt, log) -> list[Path]:
    """One benchmark: measure, then write its JSON (and PNG); returns the paths written, JSON first."""
    machine = machine_info()
    tic = time.perf_counter()
    if name == "derive":
        res, plot = bench_derive(quick, log), plot_derive
    elif name == "closed-forms":
        res, plot = bench_closed_forms(quick, log), plot_closed_forms
    elif name == "identify":
        res, plot = bench_identify(quick, max_grains, out, log), plot_identify
    elif name == "solvers":
        res, plot = bench_solvers(quick, max_grains, out, log), plot_solvers
    else:
        res, plot = _measure_other(name, out, quick, log)
    doc = harness_record(name, res, machine, time.perf_counter() - tic,
                         "grainmech bench " + name + (" --quick" if quick else "")
                         + (f" --max-grains {max_grains}" if max_grains else ""))
    if quick:  # small sizes and few repeats: the numbers are not those the goals are stated for
        for g in doc.get("goals", {}).values():
            if isinstance(g, dict):
                g["judged"] = False
    stem = name.replace("-", "_")
    png = None
    if plt is not None and plot is not None:
        try:
            png = plot(doc, out / f"{stem}.png", plt)
            doc["plot"] = f"{stem}.png"
        except Exception as exc:  # a plot must never lose the measurements
            doc["plot"] = f"failed: {exc}"
    elif plot is not None:
        doc["plot"] = "matplotlib not installed: JSON only (pip install matplotlib)"
    paths = [write_json(out / f"{stem}.json", doc)] + ([png] if png is not None else [])
    log(f"wrote {out / (stem + '.json')}" + (f" and {stem}.png" if png is not None else ""))
    return paths


#: the recorded benchmark runs that the README's speed table is generated from
RECORDED = Path(__file__).resolve().parents[2] / "docs" / "bench"
#: the README's generated block: everything between these two lines is :func:`readme_table`'s output
README_BEGIN = "<!-- speed table: generated by `grainmech bench --readme README.md` from docs/bench/*.json -->"
README_END = "<!-- end of speed table -->"
#: keys of a goal that are prose or bookkeeping, not a measurement
_PROSE = ("what", "note", "why", "comparison", "baseline", "pass", "judged", "method", "source", "range")


def recorded_docs(folder: Path | str = RECORDED) -> dict:
    """The benchmark documents ``{name: doc}`` of the JSON files in ``folder`` (the recorded runs)."""
    docs = {}
    for f in sorted(Path(folder).glob("*.json")):
        try:
            d = json.loads(f.read_text(encoding="utf-8"))
        except ValueError:
            continue
        if isinstance(d, dict) and "goals" in d and not d.get("quick"):   # every benchmark's record has its goals
            docs[f.stem] = d
    return docs


def readme_table(docs: dict) -> str:
    """One row per goal of the recorded runs: what was measured, the numbers, the verdict, the date."""
    lines = ["| benchmark (run) | goal | measured | verdict |", "|---|---|---|---|"]
    for name, d in docs.items():
        when = str(d.get("created") or "")[:10]
        for goal, g in goals_by_name(d.get("goals", {})).items():
            if not isinstance(g, dict):
                continue
            parts = {k: v for k, v in g.items() if isinstance(v, dict) and "pass" in v}
            for sub, gv in (parts.items() if parts else [(None, g)]):
                shown = {k: v for k, v in gv.items() if k not in _PROSE and not isinstance(v, (dict, list, str))}
                label = f"{goal} vs {sub}" if sub else goal
                lines.append(f"| {name}{f' ({when})' if when else ''} | {label} | {_fmt(shown)} "
                             f"| {_verdict(gv.get('pass'))} |")
    return "\n".join(lines)


def update_readme(readme: Path | str, folder: Path | str = RECORDED) -> bool:
    """Rewrite the generated speed table of ``readme`` from the recorded runs; True when it changed."""
    from grainmech.atomic import atomic_write_text

    path = Path(readme)
    text = path.read_text(encoding="utf-8")
    if README_BEGIN not in text or README_END not in text:
        raise ValueError(f"{path}: no generated speed table (the lines {README_BEGIN!r} ... {README_END!r})")
    head, rest = text.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    new = head + README_BEGIN + "\n" + readme_table(recorded_docs(folder)) + "\n" + README_END + tail
    if new != text:
        atomic_write_text(path, new)
    return new != text
