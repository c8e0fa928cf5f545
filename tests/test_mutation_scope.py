"""Every module of derive/ and runtime/ is accounted for by tools/mutation.py (issue #27, item 6).

A module is a mutation target (``TARGETS``), or computes no number and no key of its own (``NOT_TARGETED``, with
the reason), or is named as not yet measured (``NOT_YET_TARGETED``, listed in docs/testing.md). A new module in
none of them fails here, so what computes a number cannot land without a place in the mutation record.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _tool():
    spec = importlib.util.spec_from_file_location("_mutation_scope_tool", ROOT / "tools" / "mutation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _modules() -> set[str]:
    return {p.relative_to(ROOT).as_posix() for top in ("derive", "runtime") for p in (ROOT / top).rglob("*.py")}


def _targeted(tool) -> set[str]:
    out = set()
    for files, _tests in tool.TARGETS.values():
        for f in files:
            assert f.startswith("src/grainmech/"), f
            out.add(f.removeprefix("src/grainmech/"))
    return out


def test_every_module_is_a_target_or_named_with_a_reason():
    tool = _tool()
    targeted, exempt, pending = _targeted(tool), set(tool.NOT_TARGETED), set(tool.NOT_YET_TARGETED)
    missing = sorted(_modules() - targeted - exempt - pending)
    assert not missing, "modules in no list of tools/mutation.py: " + ", ".join(missing)
    assert all(isinstance(why, str) and why.strip() for why in {**tool.NOT_TARGETED, **tool.NOT_YET_TARGETED}.values())


def test_the_lists_name_existing_modules_once():
    tool = _tool()
    targeted, exempt, pending = _targeted(tool), set(tool.NOT_TARGETED), set(tool.NOT_YET_TARGETED)
    for a, b, what in ((targeted, exempt, "a target and not targeted"), (targeted, pending, "a target and not yet "
                       "targeted"), (exempt, pending, "not targeted and not yet targeted")):
        assert not (a & b), f"{what}: " + ", ".join(sorted(a & b))
    assert (targeted | exempt | pending) <= _modules(), sorted((targeted | exempt | pending) - _modules())


def test_the_modules_not_yet_measured_are_listed_in_the_testing_page():
    tool = _tool()
    text = (ROOT / "docs" / "testing.md").read_text(encoding="utf-8")
    section = text.split("### Not yet measured", 1)[1].split("\n### ", 1)[0]
    for module in tool.NOT_YET_TARGETED:
        assert f"`{module}`" in section, module
    # and no more: a module listed as a line of the section (`` - `path`: ``) is still in the list
    listed = set(re.findall(r"^- `((?:derive|runtime)/[^`]+\.py)`", section, flags=re.MULTILINE))
    assert listed <= set(tool.NOT_YET_TARGETED), sorted(listed - set(tool.NOT_YET_TARGETED))
