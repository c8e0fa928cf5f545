"""Symbolic half of grainmech (sympy + jinja2).

Nothing in this package is imported by ``runtime/`` at run time except
``grainmech.derive.notation``, which is pure numpy and is the single place where the
index orders of the conventions live, and ``grainmech.derive.paper_tables`` (standard
library), the paper's printed tables in ``data/`` that derive/ and runtime/ both compare with.
"""
