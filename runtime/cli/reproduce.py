"""``grainmech reproduce``: the paper's Section 4 end to end, written to a report folder.

Writes into ``--out`` (default ``reproduction/`` in the current directory): ``report.md``
(everything), ``table1.md`` ... ``table4.md`` and ``.csv`` (paper, ours, difference per component,
in the paper's units), ``findings.md``, ``claims.md`` (the statements of the paper's text,
checked), ``appendix.md`` (the ``check-appendix`` comparison), ``report.json`` (runtime units)
and, with the ``plot`` extra, ``figures/*.png``.  Progress goes to stderr (a live line with the
time left on a terminal); ``--quiet`` or ``--json`` silence it.
The folder is written next to the target and swapped in at the end, so an
interrupted run leaves the previous report intact and a second run overwrites
cleanly.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--quick", action="store_true", help="fewer tridisperse assemblies (N = 288 only)")
    p.add_argument("--json", action="store_true", help="print one JSON object {tables, findings} on stdout")
    p.add_argument("--seed", type=int, default=None, help="seed of the tridisperse packings (default 2015)")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures even if matplotlib is installed")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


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
    from grainmech.runtime import progress
    from grainmech.runtime.report import render
    from grainmech.runtime.report import reproduce as report
    from grainmech.runtime.report.figures import write_figures

    if args.quiet or args.json:
        progress.set_quiet(True)
    out = Path(args.out).resolve()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {args.out} exists and is not a folder")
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
    from grainmech.atomic import umask

    os.chmod(tmp, 0o777 & ~umask())  # mkdtemp makes it 0700; the report is an ordinary folder
    try:
        findings_md = render.findings_markdown(rep, appendix_findings)
        claims_md = render.claims_markdown(rep)
        parts = [render.header(rep, report.K_N), findings_md, claims_md]
        for name in ("1", "2", "3", "4"):
            md = render.table_markdown(rep, name)
            (tmp / f"table{name}.md").write_text(md, encoding="utf-8")
            (tmp / f"table{name}.csv").write_text(render.table_csv(rep, name), encoding="utf-8")
            parts.append(md)
        (tmp / "findings.md").write_text(findings_md, encoding="utf-8")
        (tmp / "claims.md").write_text(claims_md, encoding="utf-8")
        (tmp / "appendix.md").write_text("```\n" + appendix_text + "```\n", encoding="utf-8")
        parts += ["## The appendix matrices, entry by entry", "", "```", appendix_text, "```"]
        payload = rep.to_json_dict()
        if appendix_json is not None:
            payload["appendix"] = appendix_json
        (tmp / "report.json").write_text(json.dumps(payload, indent=1, allow_nan=False), encoding="utf-8")
        if not args.no_figures:
            note = write_figures(rep, tmp / "figures")
            if note:
                parts += ["", note]
        (tmp / "report.md").write_text("\n".join(parts) + "\n", encoding="utf-8")
        _swap_in(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    progress.message(f"[grainmech reproduce] wrote {out}/report.md and tables 1-4 ({rep.meta['seconds']:.1f} s)")
    if args.json:
        print(json.dumps({"tables": payload["tables"], "findings": payload["findings"], "claims": payload["claims"]},
                         indent=1, allow_nan=False))
    return 0

