"""Scenes: one job of the paper's chain described in a TOML file (``docs/scenes.md``).

Owns the schema (``schema``), the validation before any work (``validate``, ``validate_assembly``,
``validate_density``, ``checks``), the derived-density cache (``cache``), the plan (``plan``), the
execution (``execute``), what differs between disks and spheres (``dims``: tables), the rendering of
results (``render``), the output folders swapped in whole (``outdir``) and the shipped example
scenes (``examples/``); ``scene`` is the public front.

May import: ``grainmech`` (errors, atomic), ``grainmech.derive.notation`` and, lazily, the rest of
``grainmech.derive`` (to parse and derive a user's density), and ``grainmech.runtime``'s
``assembly``, ``packing``, ``mechanics``, ``continuum`` and ``progress``.  Never ``ensembles``,
``report``, ``bench`` or ``cli``: those sit on top of it (``docs/architecture.md``).
"""
