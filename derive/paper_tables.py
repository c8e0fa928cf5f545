"""The paper's Tables 1-4 as printed, from the package's own copy (``derive/data/paper_tables.csv``).

Standard library only: ``derive/appendix.py`` (the k_ns signs and the prefactor of eq. 37 against
Tables 3-4) and ``runtime/report`` read the same file.  The CSV's first line says where the
numbers came from.  Units are as printed:
GPa (C^M, C^m), N (Table 1's A), 1e-5 kN (Table 3), kN/mm (Table 4).  Table 1's
"otherwise 0.0" row is not expanded; :func:`table1_listed_A` says which A
components Table 1 lists.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

#: Factor from the runtime's units (GPa, kN, kN/mm) to each printed unit.
UNIT_FACTORS = {"GPa": 1.0, "N": 1e3, "1e-5 kN": 1e5, "kN/mm": 1.0}


@dataclass(frozen=True)
class PaperValue:
    table: int
    component: str
    assembly: str
    column: str
    value: float
    unit: str


def load() -> list[PaperValue]:
    """Every printed value, one per row of the CSV (comment lines skipped)."""
    text = resources.files("grainmech.derive").joinpath("data/paper_tables.csv").read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    need = {"table", "component", "assembly", "column", "value", "unit"}
    if not rows or not need <= set(rows[0]):
        raise ValueError(f"paper_tables.csv: expected columns {sorted(need)}")
    return [PaperValue(int(r["table"]), r["component"], r["assembly"], r["column"], float(r["value"]), r["unit"])
            for r in rows]


def value(values: list[PaperValue], table: int, component: str, assembly: str, column: str) -> float:
    """One printed number (KeyError naming it when the table has no such entry)."""
    for v in values:
        if (v.table, v.component, v.assembly, v.column) == (table, component, assembly, column):
            return v.value
    raise KeyError(f"Table {table} prints no {component} for {assembly} ({column})")


def lookup(values: list[PaperValue], table: int, assembly: str, column: str | None = None) -> dict[str, PaperValue]:
    """``{component: value}`` of one table, assembly and (optionally) column."""
    return {v.component: v for v in values
            if v.table == table and v.assembly == assembly and (column is None or v.column == column)}
