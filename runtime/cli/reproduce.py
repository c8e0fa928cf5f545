"""``grainmech reproduce``: the paper's Section 4 end to end, written to a report folder.

Writes into ``--out`` (default ``reproduction/``): ``report.md`` (everything),
``table1.md`` ... ``table4.md`` and ``.csv`` (paper, ours, difference per
component), ``findings.md``, ``appendix.md`` (the ``check-appendix``
comparison), ``report.json`` and, with the ``plot`` extra, ``figures/*.png``.
The folder is written next to the target and swapped in at the end, so an
interrupted run leaves the previous report intact and a second run overwrites
cleanly.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--quick", action="store_true", help="fewer tridisperse assemblies (N = 288 only)")
    p.add_argument("--json", action="store_true", help="print one JSON object {tables, findings} on stdout")
    p.add_argument("--seed", type=int, default=None, help="seed of the tridisperse packings (default 2015)")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures even if matplotlib is installed")


def _swap_in(tmp: Path, out: Path) -> None:
    """Replace ``out`` by ``tmp`` with two renames (the old folder is removed only after the swap)."""
    old = None
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"--out {out} exists and is not a folder")
        old = out.with_name(out.name + ".old-" + tmp.name.rsplit("-", 1)[-1])
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def run(args) -> int:
    from grainmech.runtime.report import reproduce as report

    out = Path(args.out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    kw = {} if args.seed is None else {"seed": args.seed}
    rep = report.reproduce(quick=args.quick, **kw)

    try:
        from grainmech.derive.appendix import compare

        appendix = compare()
        appendix_text = appendix.to_table()
        appendix_json = appendix.to_json_dict()
        appendix_findings = list(appendix.findings)
    except ImportError as exc:  # derive needs sympy, a declared dependency; say so rather than fail
        appendix_text = f"appendix comparison unavailable: {exc}\n"
        appendix_json, appendix_findings = None, []

    tmp = Path(tempfile.mkdtemp(prefix=out.name + ".new-", dir=out.parent))
    try:
        parts = ["# grainmech reproduction of Misra & Poorsolhjouy (2015), Section 4", "",
                 f"K_n = 2 K_s = {report.K_N} kN/mm, K_ns = G = 0; tridisperse seed {rep.meta['seed']}, "
                 f"sizes {rep.meta['sizes']}, mean contact overlap {rep.meta['overlap']:g}; "
                 f"run time {rep.meta['seconds']:.1f} s.", "",
                 report.findings_markdown(rep, appendix_findings)]
        for name in ("1", "2", "3", "4"):
            md = report.table_markdown(rep, name)
            (tmp / f"table{name}.md").write_text(md, encoding="utf-8")
            (tmp / f"table{name}.csv").write_text(report.table_csv(rep, name), encoding="utf-8")
            parts.append(md)
        (tmp / "findings.md").write_text(report.findings_markdown(rep, appendix_findings), encoding="utf-8")
        (tmp / "appendix.md").write_text("```\n" + appendix_text + "```\n", encoding="utf-8")
        parts += ["## The appendix matrices, entry by entry", "", "```", appendix_text, "```"]
        payload = rep.to_json_dict()
        if appendix_json is not None:
            payload["appendix"] = appendix_json
        (tmp / "report.json").write_text(json.dumps(payload, indent=1, allow_nan=False, default=_nan_none),
                                         encoding="utf-8")
        if not args.no_figures:
            note = report.write_figures(rep, tmp / "figures")
            if note:
                parts += ["", note]
        (tmp / "report.md").write_text("\n".join(parts) + "\n", encoding="utf-8")
        _swap_in(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"[grainmech reproduce] wrote {out}/report.md and tables 1-4 ({rep.meta['seconds']:.1f} s)",
          file=sys.stderr)
    if args.json:
        print(json.dumps({"tables": payload["tables"], "findings": payload["findings"]}, indent=1,
                         default=_nan_none))
    return 0


def _nan_none(x):
    return None
