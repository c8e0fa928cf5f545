"""grainmech: granular micromechanics after Misra & Poorsolhjouy (MEMOCS 3(3), 2015).

The install namespace.  Its three subpackages are the repository's top-level folders:

* ``grainmech.derive``    (``derive/``)    symbolic: sympy + jinja2, densities, exact averages,
  tensors, the code generator;
* ``grainmech.generated`` (``generated/``) numpy-only modules written by ``grainmech derive``;
* ``grainmech.runtime``   (``runtime/``)   numpy + scipy: assemblies, experiments, identification,
  averaging, inversion, scenes, reports, benchmarks and the command line.

Installed (``pip install .``), setuptools maps those folders into ``grainmech/``.  In a checkout
they sit beside this folder instead, so this package also looks one level up when its own folder
holds no subpackages; that lets ``python -m grainmech`` run from a checkout without installing.
"""

from __future__ import annotations

import os as _os

__version__ = "0.2.0"

_here = _os.path.dirname(_os.path.abspath(__file__))
_root = _os.path.dirname(_here)
if not _os.path.isdir(_os.path.join(_here, "runtime")) and all(
        _os.path.isdir(_os.path.join(_root, sub)) for sub in ("derive", "generated", "runtime")):
    __path__.append(_root)  # a checkout: grainmech.derive is <root>/derive, and so on
