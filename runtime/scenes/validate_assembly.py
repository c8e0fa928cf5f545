"""Validation of ``[assembly]``: the builder, its options (from its signature), the assembly file
(its declared sizes before it is read) and the paths of a scene (inside its folder unless the
command line allows otherwise).  Errors are :class:`~grainmech.errors.InputError` s naming
``<file>: [assembly] key:`` (FileNotFoundError for a missing file).
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

from grainmech.runtime.scenes.checks import (check_boolean, check_choice, closest, check_integer, check_number, check_string, type_name,
                                           Where)
from grainmech.runtime.scenes.schema import BUILDERS, CRYSTALS, SEEDED_BUILDERS, SPHERE_BUILDERS, AssemblyConfig


def builder_keys(builder: str) -> dict[str, object]:
    """The keys of ``[assembly]`` with ``builder = NAME`` (besides ``builder``) and their defaults
    (``inspect.Parameter.empty``: required): the parameters of the builder function of
    :data:`~grainmech.runtime.scenes.schema.BUILDERS`, the same source the validation reads."""
    return {n: p.default for n, p in _builder_parameters(builder).items()}


def store_assembly(path: Path, root: Path, file: str = "store") -> AssemblyConfig:
    """``[assembly] builder = "file"`` for an assembly file that a program (an ensemble's results store),
    not a scene file, names: the same checks as a scene's ``path`` with ``root`` as the folder it may
    not leave, and the file's declared sizes checked before it is read.  InputError naming ``file``."""
    w = Where(Path(file))
    p = scene_path(w, "assembly", "path", str(path), Path(root), False)
    if p.suffix != ".npz" or not p.is_file():
        raise w.err("assembly", "path", f"expected an .npz assembly file inside {str(root)!r}, got {p.name!r}")
    try:
        n, dim = _assembly_file_shape(w, p)
    except ValueError as exc:
        raise w.err("assembly", "path", str(exc)) from None
    return AssemblyConfig(builder="file", path=p, n_grains=n, dim=dim)


def _builder_parameters(builder: str) -> dict[str, inspect.Parameter]:
    module, name = BUILDERS[builder]
    fn = getattr(importlib.import_module(module), name)
    return {n: p for n, p in inspect.signature(fn).parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def _option(w, key: str, v, param: inspect.Parameter):
    """A builder option, checked against the parameter's annotation (int, float, bool, str, tuples)."""
    ann = str(param.annotation).replace(" ", "")
    optional = ann.endswith("|None") or ann.startswith("None|")
    ann = ann.replace("|None", "").replace("None|", "")
    if ann == "bool":
        return check_boolean(w, "assembly", key, v)
    if ann == "int":
        return check_integer(w, "assembly", key, v)
    if ann == "float":
        return check_number(w, "assembly", key, v)
    if ann == "str":
        return check_string(w, "assembly", key, v)
    if ann.startswith("tuple[int"):
        n = ann.count("int")
        if not (isinstance(v, list) and len(v) == n):
            raise w.err("assembly", key, f"expected {n} integers, got {type_name(v)}")
        return tuple(check_integer(w, "assembly", key, x) for x in v)
    raise w.err("assembly", key, f"cannot be set from a scene (its type is {param.annotation}"
                                 + (", optional" if optional else "") + ")")


def _grains(builder: str, kw: dict) -> int | None:
    """Grains the builder will make, from its options (None where the options do not say)."""
    if builder == "hexagonal":
        return int(kw.get("nx", 0)) * int(kw.get("ny", 0))
    if builder == "paper":
        from grainmech.runtime.assembly import PAPER_LAYOUTS

        lay = PAPER_LAYOUTS.get(str(kw.get("name", "A")).upper())
        rx, ry = kw.get("repeat", (1, 1))
        return None if lay is None else (lay["cell"][0] * lay["cell"][1] - len(lay["vacancies"])) * rx * ry
    if builder in SEEDED_BUILDERS:
        return int(kw.get("n_grains", 0))
    if builder == "crystal":
        from grainmech.runtime.assembly.lattices import LATTICES

        basis = LATTICES.get(str(kw.get("kind", "")), ((),))[0]
        return int(kw.get("nx", 0)) * int(kw.get("ny", 0)) * int(kw.get("nz", 0)) * len(basis)
    return None


def is_inside(p: Path, base: Path) -> bool:
    """``p`` (resolved, links followed) is ``base`` or below it."""
    try:
        p.resolve().relative_to(base.resolve())
        return True
    except ValueError:
        return False


def scene_path(w, section: str, key: str, text: str, base: Path, allow_outside: bool) -> Path:
    """A path of the scene file: relative to ``base`` (the scene's folder), which it may not leave."""
    p = Path(text).expanduser()
    p = p if p.is_absolute() else base / p
    if not allow_outside and not is_inside(p, base):
        raise w.err(section, key, f"{text!r} leaves the scene's folder {str(base)!r}; paths of a scene stay "
                                  "inside its folder (give --out DIR for the output, or --allow-outside)")
    return p.resolve()


def _assembly_file_shape(w, p: Path) -> tuple[int, int]:
    """``(grains, dimension)`` of an assembly file, its sizes checked (npz headers) before it is read."""
    from grainmech.runtime.assembly import limits, load

    if p.suffix == ".npz":
        members = limits.npz_members(p)     # InputError for foreign, truncated or oversized archives
        shape = members.get("radii", ((0,), None))[0]
        n = int(shape[0]) if shape else 0
        limits.check_grains(n, f"{w.file}: [assembly] path {p.name}", identify=False)
    asm = load(p)                           # sizes are bounded now: read and validate it whole
    return asm.n_grains, asm.dim


def assembly_config(w, t: dict | None, base: Path, allow_outside: bool) -> AssemblyConfig | None:
    if t is None:
        return None
    if "builder" not in t:
        raise w.err("assembly", "builder", f"missing; expected one of {', '.join(map(repr, BUILDERS))}")
    b = check_choice(w, "assembly", "builder", t["builder"], tuple(BUILDERS))
    params = _builder_parameters(b)
    valid = ("builder",) + tuple(params)
    for key in t:
        if key not in valid:
            raise w.err("assembly", key, f"does not apply to builder {b!r}; {closest(key, valid)}"
                                         f"its keys: {', '.join(valid)}")
    if b == "file":
        if "path" not in t:
            raise w.err("assembly", "path", "missing; expected the path of a .npz or .json assembly file, "
                                            "relative to the scene file")
        p = scene_path(w, "assembly", "path", check_string(w, "assembly", "path", t["path"]), base, allow_outside)
        if p.suffix not in (".npz", ".json"):
            raise w.err("assembly", "path", f"expected a .npz or .json assembly file, got {p.name!r}")
        if not p.is_file():
            raise FileNotFoundError(f"{w.file}: [assembly] path: no such file {str(p)!r} "
                                    "(paths are relative to the scene file)")
        try:
            n, dim = _assembly_file_shape(w, p)
        except ValueError as exc:
            raise w.err("assembly", "path", str(exc)) from None
        return AssemblyConfig(builder=b, path=p, n_grains=n, dim=dim)
    kw = {}
    for key, v in t.items():
        if key != "builder":
            kw[key] = _option(w, key, v, params[key])
    missing = [n for n, p in params.items() if p.default is p.empty and n not in kw]
    if missing:
        raise w.err("assembly", missing[0], f"missing; builder {b!r} needs {', '.join(missing)}")
    if b == "paper":
        if str(kw["name"]).upper() not in ("A", "B", "C"):
            raise w.err("assembly", "name", f"unknown paper assembly {kw['name']!r}; expected 'A', 'B' or 'C'")
        kw["name"] = str(kw["name"]).upper()
    for key in ("repeat",):
        if key in kw and any(r < 1 for r in kw[key]):
            raise w.err("assembly", key, f"expected positive integers, got {list(kw[key])}")
    for key in ("nx", "n_grains", "diameter", "max_steps"):
        if key in kw and not kw[key] > 0:
            raise w.err("assembly", key, f"must be > 0, got {kw[key]}")
    if b in SEEDED_BUILDERS and "seed" in kw and not 0 <= kw["seed"] < 2**63:
        raise w.err("assembly", "seed", "expected a non-negative integer below 2**63")
    if b == "spheres":
        _spheres(w, kw, params)
    if b == "hexagonal" and (kw["ny"] < 2 or kw["ny"] % 2):
        raise w.err("assembly", "ny", f"expected an even number of rows >= 2 (rows alternate), got {kw['ny']}")
    if b == "crystal":
        _crystal(w, kw)
    return AssemblyConfig(builder=b, options=kw, n_grains=_grains(b, kw) or 0, dim=3 if b in SPHERE_BUILDERS else 2)


def _spheres(w, kw: dict, params: dict) -> None:
    """Options of builder "spheres" (``packing.spheres``) checked by the packing's own rule
    (``jammed.check_sphere_options``: at least ``MIN_SPHERES`` spheres, an overlap in (0, 0.1), ...) when the scene is
    loaded, so that a bad value is an error naming its key before any member of an ensemble runs, not a failure
    of the packing after the cluster started.  The rule's message starts with the parameter's name."""
    from grainmech.errors import RefusedError
    from grainmech.runtime.packing.jammed import check_sphere_options

    opts = {n: kw.get(n, p.default) for n, p in params.items()}
    try:
        check_sphere_options(opts["n_grains"], opts["seed"], phi_target=opts["phi_target"], overlap=opts["overlap"],
                             tol=opts["tol"], max_steps=opts["max_steps"], solver=opts["solver"],
                             kernel=opts["kernel"], protocol=opts["protocol"], quench_tol=opts["quench_tol"])
    except RefusedError:
        pass                    # too many spheres for this machine: valid, refused by the plan (validate._refusals)
    except ValueError as exc:
        text = str(exc)
        key = text.split()[0] if text.split() and text.split()[0] in params else None
        raise w.err("assembly", key, text) from None


def _crystal(w, kw: dict) -> None:
    """Options of builder "crystal" (``lattices.cubic_crystal``): a lattice of :data:`CRYSTALS`, positive cells."""
    if kw["kind"] not in CRYSTALS:
        raise w.err("assembly", "kind", f"unknown crystal {kw['kind']!r}; {closest(kw['kind'], CRYSTALS)}"
                                        f"expected one of {', '.join(map(repr, CRYSTALS))}")
    for key in ("ny", "nz"):
        if not kw[key] > 0:
            raise w.err("assembly", key, f"must be > 0 (conventional cubic cells), got {kw[key]}")
