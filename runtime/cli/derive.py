"""``grainmech derive``: regenerate ``generated/``, check it, or derive for a user's density.

* ``grainmech derive`` writes ``generated/closed_forms_2d.py`` (isotropic density) and
  ``generated/fourier_2d.py`` (any density, through its harmonics a2..b6), the closed forms
  of eqs. (29)-(31) / (35)-(37), into the directory of the installed ``generated`` package
  (or ``--out DIR``).
* ``grainmech derive --check`` exits 1 with a diff summary when the committed modules differ
  from what derive produces now, 0 otherwise.  It compares the rendered text byte for byte; the
  summary says whether the inputs hash changed too (the derivation, the template or the printer
  settings changed) or not (only the printed text changed, e.g. CSE output of another sympy
  version: regenerate, the numerical tests are the guarantee).  It checks the tree it is run in:
  run inside a checkout (the current directory or a parent holds grainmech's pyproject.toml with
  derive/ and generated/), it runs that checkout's derivation against that checkout's
  generated/, even when another copy of grainmech is installed (it re-runs itself with the
  checkout first on the path); elsewhere it checks the installed package and says so.
* ``grainmech derive --xi EXPR --name NAME --out DIR [--normalize]`` writes an importable
  ``DIR/NAME.py`` for the density ``xi(t) = EXPR`` (parsed safely by ``grainmech.derive.density``);
  its functions take the density's free parameters as keyword-only arguments.
* ``--latex`` / ``--json`` print the closed forms (isotropic, or of ``--xi``) instead.
"""

from __future__ import annotations

import argparse
import keyword
import shlex
import sys
import time
from pathlib import Path

from grainmech import strict_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--check", action="store_true",
                        help="exit 1 with a diff summary if the modules on disk differ from what derive produces now")
    parser.add_argument("--xi", metavar="EXPR",
                        help="density of contact directions xi(t) in the variable t, e.g. '(1 + e*cos(2*(t - t0)))/(2*pi)'")
    parser.add_argument("--name", metavar="NAME", help="with --xi: module name (a Python identifier); writes NAME.py")
    parser.add_argument("--out", metavar="DIR",
                        help="directory to write into, created if missing (required with --xi; default: the "
                             "generated/ package grainmech is imported from)")
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2,
                        help="3: the 3-D closed forms (generated/closed_forms_3d.py, harmonics_3d.py; --xi in theta, phi "
                             "on the sphere, eq. 17b: grainmech.derive.codegen_3d)")
    parser.add_argument("--normalize", action="store_true",
                        help="with --xi: divide xi by its integral over [0, 2 pi) (eq. 17a) instead of requiring 1")
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument("--latex", action="store_true", help="print the closed forms as LaTeX instead of writing modules")
    fmt.add_argument("--json", action="store_true", help="print the closed forms as JSON instead of writing modules")


def generated_dir() -> Path:
    """Directory of the installed ``generated`` package (the modules are written next to its ``__init__``)."""
    import importlib.util

    spec = importlib.util.find_spec("grainmech.generated")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("cannot locate the 'grainmech.generated' package; is grainmech importable from here?")
    return Path(list(spec.submodule_search_locations)[0])


def find_checkout(start: Path | None = None) -> Path | None:
    """The grainmech checkout that holds ``start`` (default: the current directory), or None: the
    nearest folder upwards with a ``pyproject.toml`` naming the project grainmech beside ``derive/``
    and ``generated/``."""
    import tomllib

    here = Path.cwd() if start is None else Path(start)
    for folder in (here.resolve(), *here.resolve().parents):
        pyproject = folder / "pyproject.toml"
        if not (pyproject.is_file() and (folder / "derive").is_dir() and (folder / "generated").is_dir()):
            continue
        try:
            name = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("project", {}).get("name")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
            continue
        if name == "grainmech":
            return folder
    return None


#: set in the environment of the re-run in a checkout, so that it never re-runs itself again
_TREE_ENV = "GRAINMECH_DERIVE_CHECK_TREE"


def _check_in_checkout(root: Path) -> int:
    """``grainmech derive --check`` re-run with ``root`` first on the path (its own derive/ and generated/)."""
    import os
    import subprocess

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    env[_TREE_ENV] = str(root)
    print(f"checking the checkout {root} (grainmech is imported here from {generated_dir().parent})")
    return subprocess.run([sys.executable, "-m", "grainmech", "derive", "--check"], cwd=root, env=env).returncode


def _validate(args) -> None:
    if args.check and (args.latex or args.json):
        raise ValueError("--check compares modules on disk; it cannot be combined with --latex or --json")
    if args.out and not (args.latex or args.json) and Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out} is a file; give a directory (the modules are written into it, "
                         "and it is created if missing)")
    if args.xi is None:
        for flag, value in (("--name", args.name), ("--normalize", args.normalize)):
            if value:
                raise ValueError(f"{flag} needs --xi EXPR")
        _check_out(args)
        return
    if not (args.latex or args.json):
        if not args.name:
            raise ValueError("--xi needs --name NAME (the module to write)")
        if not args.out:
            raise ValueError("--xi needs --out DIR (where to write NAME.py)")
    if args.name is not None and (not args.name.isidentifier() or keyword.iskeyword(args.name)):
        raise ValueError(f"--name {args.name!r} is not a Python identifier (letters, digits, underscores; "
                         "not starting with a digit; not a keyword)")
    _check_out(args)
    if args.name is not None:
        _check_not_shadowing(args.name, Path(args.out) / f"{args.name}.py" if args.out else None)


def _check_out(args) -> None:
    """Before the derivation: --out absent, empty or written by grainmech (runtime/scenes/outdir.py; the
    file names are checked again when written)."""
    if args.out and not (args.check or args.latex or args.json):
        from grainmech.runtime.scenes import outdir

        outdir.check_replaceable(args.out, writes={f"{args.name}.py"} if args.xi and args.name else set())


def _check_not_shadowing(name: str, target: Path | None) -> None:
    """ValueError if ``import NAME`` would find another module than the one written: a standard-library or
    built-in module (``test``, ``math``), or any module importable here (``numpy``, ``grainmech``).  The
    written module is imported by its name, so either it would shadow that module for every script
    beside it or the import would not find it.  A module found at ``target`` itself (an earlier run)
    is this command's own output and passes."""
    import importlib.util
    import sys

    if name in sys.stdlib_module_names or name in sys.builtin_module_names:
        raise ValueError(f"--name {name!r} is the name of a standard-library module; a module of that name would "
                         "shadow it (or be shadowed by it) on import: choose another name")
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        return
    origin = getattr(spec, "origin", None)
    if target is not None and origin and Path(origin).resolve() == target.resolve():
        return
    raise ValueError(f"--name {name!r} is the name of an importable module ({origin or 'a namespace package'}); "
                     "a module of that name would shadow it (or be shadowed by it) on import: choose another name")


def user_command(args) -> str:
    """The exact command that regenerates a user's module, written into its header."""
    parts = ["grainmech", "derive"] + (["--dim", "3"] if getattr(args, "dim", 2) == 3 else []) + [
        "--xi", args.xi, "--name", args.name, "--out", args.out]
    if args.normalize:
        parts.append("--normalize")
    return " ".join(shlex.quote(p) for p in parts)


def _plan(args, report) -> dict[Path, str]:
    """``{path: text}`` of every module this invocation produces."""
    from grainmech.derive import codegen

    if args.dim == 3:
        from grainmech.derive import codegen_3d

        if args.xi is None:
            out = Path(args.out) if args.out else generated_dir()
            return {out / name: text for name, text in codegen_3d.package_modules().items()}
        spec = codegen_3d.density_spec(args.xi, args.name, user_command(args), normalize=args.normalize, report=report)
        return {Path(args.out) / f"{args.name}.py": codegen_3d.render(spec)}
    if args.xi is None:
        out = Path(args.out) if args.out else generated_dir()
        return {out / name: text for name, text in codegen.package_modules().items()}
    spec = codegen.density_spec(args.xi, args.name, user_command(args), normalize=args.normalize, report=report)
    return {Path(args.out) / f"{args.name}.py": codegen.render(spec)}


def _diff_summary(path: Path, old: str, new: str, max_lines: int = 20) -> list[str]:
    import difflib

    import sympy

    from grainmech.derive import codegen

    old_hash, new_hash = codegen.header_hash(old), codegen.header_hash(new)
    diff = list(difflib.unified_diff(old.splitlines(), new.splitlines(), f"{path} (on disk)",
                                     f"{path} (derive now)", lineterm="", n=1))
    changed = sum(1 for d in diff if d[:1] in "+-" and not d.startswith(("+++", "---")))
    if old_hash != new_hash:
        why = f"inputs changed (sha256 {str(old_hash)[:12]} -> {new_hash[:12]})"
    else:
        why = (f"same inputs sha256 {new_hash[:12]} but different printed text: the printer/CSE output "
               f"changed (sympy {sympy.__version__} here); regenerate with `grainmech derive`")
    lines = [f"DIFFERS {path}: {changed} changed lines; {why}"]
    lines += ["    " + d for d in diff[:max_lines]]
    if len(diff) > max_lines:
        lines.append(f"    ... {len(diff) - max_lines} more diff lines")
    return lines


def _forms(args, report):
    """(closed forms, metadata) for --latex / --json."""
    from grainmech.derive import codegen, tensors

    if args.dim == 3:
        from grainmech.derive import codegen_3d

        if args.xi is None:
            return codegen_3d.isotropic_forms(), {"density": "1/(4*pi)", "kind": "isotropic", "params": [], "dim": 3}
        cf, d = codegen_3d.density_forms(args.xi, normalize=args.normalize, report=report)
        return cf, {"density": args.xi, "kind": "expression", "params": list(d.params), "dim": 3,
                    "harmonics": {str(k): str(v) for k, v in d.coeffs_used().items() if v != 0}}
    if args.xi is None:
        return codegen.isotropic_forms(), {"density": "1/(2*pi)", "kind": "isotropic", "params": [],
                                           "harmonics": {}, "method": "exact"}
    return codegen.density_forms(args.xi, normalize=args.normalize, report=report)


def run(args) -> int:
    _validate(args)
    notes: list[str] = []
    report = notes.append
    t0 = time.perf_counter()
    if args.latex or args.json:
        cf, meta = _forms(args, report)
        for n in notes:
            print(f"note: {n}", file=sys.stderr)
        if args.json:
            doc = dict(meta, matrices={k: [[str(e) for e in row] for row in M.tolist()] for k, M in cf.matrices().items()},
                       symbols={"stiffness": ["k_n", "k_s", "k_ns", "G"], "geometry": ["l", "N_p"]},
                       orders={"C_M": "(11, 22, 12), strain (e11, e22, 2 e12)", "C_m": "(11, 22, 12, 21)",
                               "A": "rows (ijk), columns (lmn): 111, 112, 121, 122, 211, 212, 221, 222"})
            if args.dim == 3:
                doc.update(symbols={"stiffness": ["k_n", "k_s", "G", "G_t"], "geometry": ["l", "N_p"]},
                           orders={"C_M": "Voigt (11, 22, 33, 23, 13, 12), strain (e11, e22, e33, 2 e23, 2 e13, 2 e12)",
                                   "C_m": "(11, 22, 33, 23, 13, 12, 32, 31, 21)",
                                   "A": "rows (ijk), columns (lmn): 111, 112, ..., 333 (row-major)"})
            print(strict_json.dumps(doc, indent=2))
        else:
            import sympy as sp

            print(f"% closed forms for xi(t) = {meta['density']} ({meta['kind']}); eqs. (35)-(37)")
            for k, M in cf.matrices().items():
                print(f"{k} = {sp.latex(M)}")
        return 0

    if args.check and args.xi is None and not args.out:
        import os

        root = find_checkout()
        here = generated_dir().resolve()
        if root is not None and here != (root / "generated").resolve() and not os.environ.get(_TREE_ENV):
            return _check_in_checkout(root)
        if root is None:
            print(f"not inside a grainmech checkout: checking the installed package {here.parent}")
        print(f"checking {here} against the derivation in {(here.parent / 'derive').resolve()}")
    plan = _plan(args, report)
    elapsed = time.perf_counter() - t0
    for n in notes:
        print(f"note: {n}")
    if args.check:
        bad: list[str] = []
        for path, text in plan.items():
            if not path.exists():
                bad.append(f"MISSING {path}")
                continue
            old = path.read_text(encoding="utf-8")
            if old != text:
                bad += _diff_summary(path, old, text)
            else:
                print(f"up to date: {path}")
        if bad:
            print("\n".join(bad))
            print(f"grainmech derive --check: {sum(1 for b in bad if not b.startswith('    '))} module(s) differ; "
                  "run `grainmech derive` to regenerate", file=sys.stderr)
            return 1
        return 0

    from grainmech.derive import codegen

    if args.out:
        # --out: the rule of every output folder (runtime/scenes/outdir.py); without it the checkout's generated/
        from grainmech.runtime.scenes import outdir

        out = outdir.prepare_folder(args.out, "derive", writes={p.name for p in plan})
    for path, text in plan.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        codegen.write_atomic(path, text)
        print(f"wrote {path} ({len(text.splitlines())} lines, inputs sha256 {codegen.header_hash(text)[:12]})")
    if args.out:
        outdir.write_marker(out, "derive", files=[p.name for p in plan])
    print(f"derived and rendered in {elapsed:.2f} s")
    return 0
