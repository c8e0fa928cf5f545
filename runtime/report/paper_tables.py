"""The paper's Tables 1-4 as printed: :mod:`grainmech.derive.paper_tables` (one file for derive/ and runtime/)."""

from grainmech.derive.paper_tables import PaperValue, UNIT_FACTORS, load, lookup, value  # noqa: F401
