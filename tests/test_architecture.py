"""The import rules of docs/architecture.md, checked from the source with ``ast`` (nothing is imported).

Each module's ``grainmech`` imports are read from its syntax tree, split into those at import time
(module level, class bodies) and those inside a function (lazy).  The expected values are the table
of docs/architecture.md, written here by hand; the test fails on any import the table does not allow,
on a private name (``_x``) taken from another module, and on a table row that names a layer the tree
does not have.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"derive": "derive", "generated": "generated", "runtime": "runtime"}

#: numpy-only (or standard-library-only) modules of derive/ that the runtime may import at import time
NOTATION = {"derive.notation", "derive.notation_3d", "derive.paper_tables"}
#: the base of every runtime layer: the root (errors, atomic writes, strict JSON, the size-limited reader) and
#: the one rule of input ranges and finite results
BASE = {"grainmech", "runtime.bounds"}
BELOW_SCENES = BASE | {"runtime.progress", "runtime.assembly", "runtime.mechanics", "runtime.packing",
                       "runtime.continuum", "generated"} | NOTATION

#: layer -> the layers it may import at import time (its own layer always)
TOP = {
    "grainmech": {"runtime.cli"},                       # __main__ runs the command line
    "derive": {"grainmech", "derive.notation", "derive.notation_3d", "derive.numerics", "derive.paper_tables"},
    "derive.notation": set(), "derive.notation_3d": {"derive.notation"}, "derive.paper_tables": set(),
    "derive.numerics": set(),
    "generated": set(),
    "runtime": set(), "runtime.progress": set(), "runtime.bounds": {"grainmech"},
    "runtime.assembly": BASE | NOTATION,
    "runtime.mechanics": BASE | {"runtime.assembly", "generated"} | NOTATION,
    "runtime.packing": BASE | {"runtime.assembly", "runtime.mechanics"} | NOTATION,
    "runtime.continuum": BASE | {"runtime.mechanics", "generated"} | NOTATION,
    "runtime.scenes": BELOW_SCENES,
    "runtime.ensembles": BELOW_SCENES | {"runtime.scenes"},
    "runtime.report": BELOW_SCENES | {"runtime.scenes", "runtime.ensembles"},
    "runtime.bench": BELOW_SCENES | {"runtime.scenes", "runtime.ensembles", "runtime.report"},
    "runtime.cli": BELOW_SCENES | {"runtime.scenes", "runtime.ensembles", "runtime.report", "runtime.bench"},
}
#: what a layer may import inside a function besides TOP: derive/ (sympy) only where a user's density is
#: parsed or derived, or a derivation is benchmarked or checked
LAZY = {
    "derive": {"grainmech"},
    "runtime.assembly": {"runtime.packing"},          # spec.py: the text 'tridisperse:N:SEED' names a packing
    "runtime.scenes": {"derive"},
    "runtime.report": {"derive"},
    "runtime.bench": {"derive"},
    "runtime.cli": {"derive"},
}


def layer(module: str) -> str | None:
    """The layer of a dotted ``grainmech`` module name (None for another package)."""
    parts = module.split(".")
    if parts[0] != "grainmech":
        return None
    if len(parts) == 1 or parts[1] not in FOLDERS:
        return "grainmech"
    if parts[1] == "runtime":
        return "runtime." + parts[2] if len(parts) > 2 else "runtime"
    if parts[1] == "derive" and len(parts) > 2 and f"derive.{parts[2]}" in TOP:
        return f"derive.{parts[2]}"
    return parts[1]


def source_file(module: str) -> Path | None:
    parts = module.split(".")
    if parts[0] != "grainmech":
        return None
    if len(parts) > 1 and parts[1] in FOLDERS:
        p = ROOT / FOLDERS[parts[1]] / Path(*parts[2:]) if len(parts) > 2 else ROOT / FOLDERS[parts[1]]
    else:
        p = ROOT / "grainmech" / Path(*parts[1:]) if len(parts) > 1 else ROOT / "grainmech"
    for cand in (p.with_suffix(".py"), p / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def module_of(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    parts = (["grainmech"] + parts) if parts[0] in FOLDERS else parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def sources() -> list[Path]:
    out = []
    for folder in ("grainmech", *FOLDERS.values()):
        out += [p for p in (ROOT / folder).rglob("*.py") if "templates" not in p.parts]
    return sorted(out)


def imports(path: Path):
    """(imported module, lazy, line, names taken from it) for each ``grainmech`` import of ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []

    def visit(node, lazy):
        for ch in ast.iter_child_nodes(node):
            lz = lazy or isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(ch, ast.Import):
                found.extend((a.name, lz, ch.lineno, ()) for a in ch.names if a.name.startswith("grainmech"))
            elif isinstance(ch, ast.ImportFrom) and ch.level == 0 and (ch.module or "").startswith("grainmech"):
                names = []
                for a in ch.names:
                    sub = f"{ch.module}.{a.name}"
                    if source_file(sub) is not None:          # a submodule: the import is of that module
                        found.append((sub, lz, ch.lineno, ()))
                    else:
                        names.append(a.name)
                if names:
                    found.append((ch.module, lz, ch.lineno, tuple(names)))
            visit(ch, lz)

    visit(tree, False)
    return found


def test_every_layer_of_the_tree_has_a_row_and_every_row_a_layer():
    layers = {layer(module_of(p)) for p in sources()}
    assert layers == set(TOP)


def test_each_layer_imports_only_what_the_table_allows():
    bad = []
    for p in sources():
        me = layer(module_of(p))
        for mod, lazy, line, _ in imports(p):
            other = layer(mod)
            allowed = TOP[me] | (LAZY.get(me, set()) if lazy else set()) | {me}
            if other not in allowed:
                bad.append(f"{p.relative_to(ROOT)}:{line} ({me}) imports {mod} ({other}){' lazily' if lazy else ''}")
    assert bad == []


def test_runtime_imports_no_sympy_layer_at_import_time():
    # docs/architecture.md: runtime/ never imports derive/ at import time except the numpy-only notation
    bad = [f"{p.relative_to(ROOT)}:{line} imports {mod}"
           for p in sources() if module_of(p).startswith("grainmech.runtime")
           for mod, lazy, line, _ in imports(p)
           if not lazy and layer(mod) == "derive"]
    assert bad == []


def _module_aliases(tree) -> dict[str, str]:
    """name -> grainmech module it is bound to by an import (``import a.b as m``, ``from a import b``)."""
    out = {}
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            for a in n.names:
                if a.name.startswith("grainmech") and a.asname:
                    out[a.asname] = a.name
        elif isinstance(n, ast.ImportFrom) and n.level == 0 and (n.module or "").startswith("grainmech"):
            for a in n.names:
                if source_file(f"{n.module}.{a.name}") is not None:
                    out[a.asname or a.name] = f"{n.module}.{a.name}"
    return out


@pytest.mark.parametrize("folder", ["grainmech", "derive", "generated", "runtime", "tests", "tools"])
def test_no_private_name_is_taken_from_another_module(folder):
    bad = []
    for p in sorted((ROOT / folder).rglob("*.py")):
        if "templates" in p.parts:
            continue
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom) and n.level == 0 and (n.module or "").startswith("grainmech"):
                bad += [f"{p.relative_to(ROOT)}:{n.lineno} from {n.module} import {a.name}"
                        for a in n.names if a.name.startswith("_") and not a.name.startswith("__")]
        aliases = _module_aliases(tree)
        for n in ast.walk(tree):
            if (isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in aliases
                    and n.attr.startswith("_") and not n.attr.startswith("__")):
                bad.append(f"{p.relative_to(ROOT)}:{n.lineno} {aliases[n.value.id]}.{n.attr}")
    assert bad == []


def test_the_ensembles_reach_scenes_through_public_names():
    # the stronger form of the rule above for the one seam named in docs/architecture.md
    for p in (ROOT / "runtime" / "ensembles").glob("*.py"):
        for mod, _, line, names in imports(p):
            if layer(mod) == "runtime.scenes":
                assert not any(x.startswith("_") for x in names), f"{p.name}:{line}"


def test_a_layer_row_that_allows_nothing_new_fails_on_a_planted_import(tmp_path):
    # the checker itself: a module of mechanics/ that imports scenes/ is refused (a hand-made source)
    src = tmp_path / "bad.py"
    src.write_text("from grainmech.runtime.scenes import plan\n\ndef f():\n    import grainmech.derive.codegen\n")
    found = imports(src)
    assert [(layer(m), lz) for m, lz, _, _ in found] == [("runtime.scenes", False), ("derive", True)]
    assert "runtime.scenes" not in TOP["runtime.mechanics"] and "derive" not in LAZY.get("runtime.mechanics", set())
