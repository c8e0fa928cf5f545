"""``grainmech check-appendix``: the paper's printed Appendix I (eqs. 35-37) beside the derivation.

Prints a plain-text table (default) or one JSON object (``--json``) with keys
``entries`` (``matrix, row, col, printed, derived, status, note``), ``factors``
and ``findings``.  A status is ``equal``, ``equal up to the common factor`` (the
matrix's factor, printed apart: A^g's 4), ``mismatch``, ``illegible`` or
``missing`` (the paper's text as transcribed garbles or lacks the entry).
Mismatches are findings about the paper, not errors: the command exits 0, or 1
with ``--strict`` when any entry is a mismatch.
"""

from __future__ import annotations

import argparse
import sys

from grainmech import strict_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object {entries, factors, findings} instead of the table")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 if any printed entry mismatches the derivation (after its matrix's common factor)")


def run(args: argparse.Namespace) -> int:
    from grainmech.derive.appendix import compare  # sympy is imported only when the command runs

    report = compare()
    if args.json:
        print(strict_json.dumps(report.to_json_dict(), indent=1))
    else:
        print(report.to_table())
    bad = report.mismatches()
    if args.strict and bad:
        print(f"grainmech check-appendix --strict: {len(bad)} printed entries mismatch the derivation: "
              + ", ".join(f"{e.matrix}({e.row},{e.col})" for e in bad), file=sys.stderr)
        return 1
    return 0
