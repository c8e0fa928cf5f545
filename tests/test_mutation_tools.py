"""tools/mutation.py's staging: cached functions become mutable and keep their cache (docs/testing.md)."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import sympy as sp

ROOT = Path(__file__).resolve().parent.parent


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_undecorate_caches_keeps_the_function_and_its_cache(tmp_path):
    tool = _load(ROOT / "tools" / "mutation.py", "_mutation_tool")
    text = tool.undecorate_caches((ROOT / "derive" / "average.py").read_text())
    tree = ast.parse(text)
    # no top-level function keeps a decorator (mutmut skips decorated functions) ...
    assert not [f.name for f in tree.body if isinstance(f, ast.FunctionDef) and f.decorator_list]
    path = tmp_path / "average_staged.py"
    path.write_text(text)
    staged = _load(path, "_average_staged")
    # ... and each is still cached: (p-1)!!(q-1)!!/(p+q)!! = 3 * 1 / 48 for p, q = 4, 2
    for name in ("moment", "_trig_poly", "monomial_average"):
        assert hasattr(getattr(staged, name), "cache_info"), name
    assert staged.moment(4, 2) == sp.Rational(1, 16)
    assert staged.moment.cache_info().currsize == 1
    compile(tool.FRESH_CACHES, "conftest", "exec")
