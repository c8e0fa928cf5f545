"""Scene files: one job of the paper's chain, described in TOML, validated, planned, run.

A scene names a density of contact directions xi(t) (eq. 17a), grain-pair constants
(eqs. 19, 33-34), optionally an assembly and its identification experiments (Section 3.2,
eqs. 25-27), and what to do with the tensors: the closed forms (eqs. 29-31, 35-37), the
rotation averages of Section 4.2 and the inversion of Section 4.3.  The schema, with a full
example, is in ``docs/scenes.md``.

Three stages, kept apart so that ``grainmech run --plan`` never does heavy work:

* :func:`load_scene` parses the file (stdlib ``tomllib``) and validates everything before any
  work: unknown sections and keys (with the closest valid key), types, the contact stiffness
  (``K_n > 0``, ``K_s >= 0``, ``G >= 0``, ``K_n K_s >= K_ns^2``), the density (non-negative,
  normalised unless ``normalize = true``; user text goes through
  :func:`grainmech.derive.density.parse_density`, never ``eval``), tensor names, the assembly file, the
  output formats.  Every error is a ValueError (FileNotFoundError for a missing assembly file)
  whose message starts with ``<file>: [section] key:``.
* :func:`plan` lists the :class:`Step` s with ``status`` ``"run"`` or ``"skip"`` and why.
* :func:`run_scene` executes the plan and writes the outputs, each file through a temporary
  file and ``os.replace`` (a failure leaves the previous file intact, never half a file).

Units (conventions): mm, kN; ``k`` in kN/mm, ``G`` in kN mm, ``C`` in GPa, ``A`` in kN.

This module is the public front; the stages live in ``schema`` / ``validate`` (the file),
``cache`` (the harmonics of expression densities, as data), ``plan``, ``execute`` and ``render``
(the outputs).  It imports numpy only at import time; sympy is imported (inside ``derive``) only
to validate an expression density and reduce it to its harmonics, jinja2 never, and scipy's
sparse solvers only when an assembly is identified.
"""

from __future__ import annotations

from grainmech.runtime.scenes.cache import (cache_key, derive_sources, ensure_harmonics,  # noqa: F401
                                          grainmech_version, lookup, package_dir)
from grainmech.runtime.scenes.execute import build_assembly, check_finite, run_scene  # noqa: F401
from grainmech.runtime.scenes.plan import format_plan, plan  # noqa: F401
from grainmech.runtime.scenes.render import render_csv, render_markdown, render_outputs, write_atomic  # noqa: F401
from grainmech.runtime.scenes.schema import *  # noqa: F401,F403
from grainmech.runtime.scenes.schema import Scene, Step, harmonic_names  # noqa: F401
from grainmech.runtime.scenes.validate import (builder_keys, default_cache_dir, fourier_xi, load_scene, parse_scene,  # noqa: F401
                                             section_keys, solver_names, store_assembly)
