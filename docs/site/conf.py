"""Sphinx configuration of the grainmech documentation site (build: docs/site/README.md)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# the checkout first: ``import grainmech`` finds derive/, generated/ and runtime/ beside grainmech/
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import grainmech  # noqa: E402

project = "grainmech"
author = "the grainmech authors"
copyright = "the grainmech authors"
release = version = grainmech.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "README.md", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.json", "auto_examples/*.md5"]
html_theme = "alabaster"
html_theme_options = {"description": "granular micromechanics after Misra & Poorsolhjouy (2015)",
                      "page_width": "1100px", "sidebar_width": "230px"}
html_static_path: list[str] = []

# --- API reference: autodoc + autosummary over the three subpackages (api.rst) ---
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
# the docstrings are reST prose with the occasional numpydoc "Parameters / Returns" section
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
#: numpydoc sections whose entries the project writes as ``name : description`` (no type)
DESCRIBED_SECTIONS = {"Parameters", "Other Parameters", "Attributes"}


def descriptions_not_types(app, what, name, obj, options, lines):
    """The docstrings' ``Parameters`` entries are ``name : description`` where numpydoc has
    ``name : type``: move the text after the colon to the description, before napoleon reads it."""
    out, section = [], None
    for i, line in enumerate(lines):
        underline = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if line.strip() and underline and set(underline) == {"-"} and len(underline) >= len(line.strip()):
            section = line.strip()
        elif section in DESCRIBED_SECTIONS and line[:1].strip() and " : " in line:
            head, text = line.split(" : ", 1)
            out += [head, "    " + text]
            continue
        out.append(line)
    lines[:] = out


def setup(app):
    # before napoleon (priority 500), which turns the sections into field lists
    app.connect("autodoc-process-docstring", descriptions_not_types, priority=400)


# cross-references to numpy/scipy types named in signatures are not resolved (no intersphinx:
# the build needs no network); a missing target is plain text, not a warning
nitpicky = False

# --- the existing Markdown pages of docs/ (included by guide/*.md through myst-parser) ---
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
suppress_warnings = [
    # docs/*.md link source files and each other by repository path (read on GitHub as well)
    "myst.xref_missing",
    # the included pages start at their own heading levels
    "myst.header",
    # a short name in a docstring (``identify``, ``derive``, ``dim``) that several modules or classes
    # define: Sphinx links the first of them and says so; the docstrings name the module in prose
    "ref.python",
]

# --- gallery: examples/plot_*.py, executed at every build (sphinx-gallery) ---
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "show_memory": False,
}
