"""``grainmech check-appendix``: the paper's printed Appendix I (eqs. 35-37) beside the derivation.

Prints a plain-text table (default) or one JSON object (``--json``) with keys
``entries`` (``matrix, row, col, printed, derived, status, note``), ``factors``
and ``findings``.  Mismatches are findings about the paper, not errors: the
command exits 0.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object {entries, factors, findings} instead of the table")


def run(args: argparse.Namespace) -> int:
    import json

    from grainmech.derive.appendix import compare  # sympy is imported only when the command runs

    report = compare()
    if args.json:
        print(json.dumps(report.to_json_dict(), indent=1))
    else:
        print(report.to_table())
    return 0
