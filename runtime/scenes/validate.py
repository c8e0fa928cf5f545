"""Validation of a scene file: everything is checked before any work, nothing is allocated.

:func:`load_scene` parses the file (stdlib ``tomllib``) and validates, from the dataclasses of
:mod:`grainmech.runtime.scenes.schema` (their fields are the keys): unknown sections and keys (with
the closest valid key), types, nesting depth, the contact stiffness (the one rule of
``grainmech.runtime.mechanics.admissibility``), the density (user text goes through
:func:`grainmech.derive.density.parse_density`, never ``eval``), the builder's options (from its
signature), the assembly file (its declared sizes before it is read), tensor names, paths (inside
the scene's folder unless the command line allows otherwise) and output formats.  Every error is
an :class:`~grainmech.errors.InputError` (a ValueError; FileNotFoundError for a missing file)
whose message starts with ``<file>: [section] key:``.

What is valid but cannot run here (an assembly too large for this machine's memory, the CHOLMOD
solver without scikit-sparse) is not an error of the file: it is recorded in
``Scene.refusals``, which ``grainmech run --plan`` prints as REFUSED and ``run_scene`` raises as
:class:`~grainmech.errors.RefusedError` before any work.

``[assembly]`` (builders, assembly files, the scene's paths) is validated in
:mod:`grainmech.runtime.scenes.validate_assembly`, ``[density]`` in
:mod:`grainmech.runtime.scenes.validate_density`; the other sections and the file itself here.
"""

from __future__ import annotations

import importlib.util
import math
import os
import tomllib
from pathlib import Path

from grainmech.errors import InputError, RefusedError
from grainmech.runtime.bounds import MIN_MAGNITUDE, RANGE_TEXT
from grainmech.runtime.scenes.checks import (check_boolean, check_keys, check_choice, check_choices, closest, check_integer, fmt_num,
                                           check_number, check_string, check_table, type_name, Where)
from grainmech.runtime.scenes.schema import (BCS, DISPERSION_METHODS, FORMATS, INVERT_DENSITIES, INVERT_SOURCES,
                                           MAX_N_K, MAX_NESTING, METHODS, SECTIONS, TENSORS, TOP_KEYS, AssemblyConfig, AverageConfig,
                                           ContactsConfig, DispersionConfig, ExperimentConfig, FabricConfig,
                                           InvertConfig, OutputConfig, SPHERE_DIRECTIONS, Scene, TensorsConfig,
                                           section_keys)
from grainmech.runtime.scenes.validate_assembly import assembly_config, scene_path, builder_keys, store_assembly
from grainmech.runtime.scenes.validate_density import density_config, fourier_xi

#: names that the scene front (``grainmech.runtime.scenes.scene``) and the tests import from here
__all__ = ["load_scene", "parse_scene", "section_keys", "solver_names", "default_cache_dir", "builder_keys",
           "store_assembly", "fourier_xi", "read_toml", "MAX_SCENE_BYTES"]


# ----------------------------------------------------------------------------- sections

def _dispersion(w, t: dict | None, has_assembly: bool, dim: int = 2) -> DispersionConfig:
    """[dispersion]: present means enabled unless ``enabled = false``; needs an [assembly].  ``dim = 3`` (spheres):
    the directions are vectors, the eigensolvers and the continua those of spheres (:func:`_sphere_dispersion`)."""
    if t is None:
        return DispersionConfig()
    check_keys(w, "dispersion", t, section_keys("dispersion"))
    enabled = check_boolean(w, "dispersion", "enabled", t.get("enabled", True))
    if enabled and not has_assembly:
        raise w.err("dispersion", next(iter(t), None), "this scene has no [assembly], so there are no Bloch waves; "
                                                       "remove [dispersion] or add [assembly]")
    dirs = t.get("directions", [0.0, 90.0] if dim == 2 else [list(v) for v in SPHERE_DIRECTIONS])
    if not isinstance(dirs, list) or not dirs:
        raise w.err("dispersion", "directions", f"expected a non-empty array of {_DIRECTION_WORDS[dim]}, got "
                                                f"{type_name(dirs)}")
    directions = tuple(_direction(w, v, dim) for v in dirs)
    k_max = check_number(w, "dispersion", "k_max", t.get("k_max", 0.0), " (1/mm)")
    if k_max < 0:
        raise w.err("dispersion", "k_max", f"expected k_max >= 0 in 1/mm (0: the first Brillouin zone of the cell), got {k_max!r}")
    n_k = check_integer(w, "dispersion", "n_k", t.get("n_k", 32), minimum=2)
    if n_k > MAX_N_K:
        raise w.err("dispersion", "n_k", f"at most {MAX_N_K} wave vectors per direction, got {n_k}")
    branches = check_integer(w, "dispersion", "branches", t.get("branches", 6), minimum=1)
    rho = check_number(w, "dispersion", "rho", t.get("rho", 2650.0), " (kg/m^3)")
    if rho <= 0:
        raise w.err("dispersion", "rho", f"expected a positive grain density in kg/m^3, got {rho!r}")
    if rho < MIN_MAGNITUDE:   # it divides (a mass of 1e-300 makes 1/sqrt(m) overflow): the rule of runtime/bounds.py
        raise w.err("dispersion", "rho", f"{rho!r} (kg/m^3) is out of range: expected {RANGE_TEXT}")
    out = DispersionConfig(enabled=enabled, directions=directions, k_max=k_max, n_k=n_k, branches=branches,
                           rho=rho, long_wave=check_boolean(w, "dispersion", "long_wave", t.get("long_wave", True)),
                           method=check_choice(w, "dispersion", "method", t.get("method", "auto"), DISPERSION_METHODS),
                           models=_wave_models(w, t.get("models", [])))
    if dim == 3:
        _sphere_dispersion(w, out)
    return out


_DIRECTION_WORDS = {2: "angles in degrees", 3: "direction vectors of three numbers (spheres)"}


def _direction(w, v, dim: int):
    """One ``[dispersion] directions`` entry: an angle in degrees (disks) or a nonzero vector [3] (spheres); the
    form of the other dimension is an error naming the key, never reinterpreted (as on the command line)."""
    if dim == 2:
        if isinstance(v, list):
            raise w.err("dispersion", "directions", f"{v!r} is a vector, the direction of spheres (3-D); this scene's "
                                                    "assembly is of disks: give angles in degrees from x1")
        return check_number(w, "dispersion", "directions", v, " (degrees)")
    if not isinstance(v, list):
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            raise w.err("dispersion", "directions", f"{v!r} is an angle, the direction of disks (2-D); this scene's "
                                                    "assembly is of spheres: give vectors of three numbers, e.g. "
                                                    "[[1.0, 0.0, 0.0]]")
        raise w.err("dispersion", "directions", f"expected a vector of three numbers, got {type_name(v)}")
    if len(v) != 3:
        raise w.err("dispersion", "directions", f"expected a vector of three numbers, got {len(v)}: {v!r}")
    x = tuple(check_number(w, "dispersion", "directions", c) for c in v)
    if not any(x):
        raise w.err("dispersion", "directions", f"{list(x)} is the zero vector, which has no direction")
    return x


def _sphere_dispersion(w, dp: DispersionConfig) -> None:
    """What a sphere scene's [dispersion] cannot ask for: the folded-wave eigensolver (written for disks) and the
    continua of the plane (``wave_models_3d.PLANE_ONLY``, refused with the reason; the sphere continua are
    ``wave_models_3d.MODELS_3D``, run by ``wave_models_3d.study_3d``)."""
    from grainmech.runtime.mechanics.wave_models_3d import refuse_plane_models

    if dp.method == "subspace":
        raise w.err("dispersion", "method", "'subspace' (Rayleigh-Ritz on folded long waves) is written for disks "
                                            "(2-D); for spheres use 'auto', 'dense' or 'sparse'")
    try:
        refuse_plane_models(dp.models, "this sphere scene")
    except ValueError as e:
        raise w.err("dispersion", "models", str(e)) from None


def _wave_models(w, models) -> tuple[str, ...]:
    """[dispersion] models: an array of distinct names of ``wave_models.MODELS``."""
    from grainmech.runtime.mechanics.wave_models import MODELS

    if not isinstance(models, list) or not all(isinstance(m, str) for m in models):
        raise w.err("dispersion", "models", f"expected an array of model names (some of {', '.join(MODELS)}), got "
                                            f"{type_name(models)}")
    for m in models:
        if m not in MODELS:
            raise w.err("dispersion", "models", f"unknown model {m!r}; expected some of {', '.join(MODELS)}")
    if len(set(models)) != len(models):
        raise w.err("dispersion", "models", f"a model is named twice in {models!r}")
    return tuple(models)


def _contacts(w, t: dict | None, dim: int = 2) -> ContactsConfig:
    from grainmech.runtime.mechanics.admissibility import rules

    if t is None:
        raise w.err("contacts", None, "missing section; a scene needs [contacts] with k_n and k_s (kN/mm)")
    check_keys(w, "contacts", t, section_keys("contacts"))
    for key in ("k_n", "k_s"):
        if key not in t:
            raise w.err("contacts", key, "missing; expected a number in kN/mm")
    k_n = check_number(w, "contacts", "k_n", t["k_n"], " in kN/mm")
    k_s = check_number(w, "contacts", "k_s", t["k_s"], " in kN/mm")
    k_ns = check_number(w, "contacts", "k_ns", t.get("k_ns", 0.0), " in kN/mm")
    G = check_number(w, "contacts", "G", t.get("G", 0.0), " in kN mm")
    G_t = _contacts_3d(w, t, dim, k_ns)
    for key, bad, rule in rules(k_n, k_s, k_ns, G):   # the rule of the mechanics, overflow-safe
        if bool(bad):
            if key == "k_ns":
                raise w.err("contacts", "k_ns", f"K_n K_s = {fmt_num(k_n * k_s)} < K_ns^2 = {fmt_num(k_ns * k_ns)}; the "
                            "contact stiffness must be positive semi-definite (eq. 33)")
            value = {"k_n": k_n, "k_s": k_s, "G": G}[key]
            unit = "kN mm" if key == "G" else "kN/mm"
            raise w.err("contacts", key, f"{key.replace('k_', 'K_')} = {value:g} must satisfy {rule} ({unit})")
    return ContactsConfig(k_n, k_s, k_ns, G, G_t)


def _contacts_3d(w, t: dict, dim: int, k_ns: float) -> float | None:
    """``G_t`` of [contacts] (spheres only), and no ``k_ns`` with spheres (conventions, "Three dimensions")."""
    if dim != 3:
        if "G_t" in t:
            raise w.err("contacts", "G_t", "the twisting stiffness G_t is for sphere (3-D) assemblies; this "
                                           "scene's grains are disks (2-D), whose one rotation is about e3: use G")
        return None
    if k_ns != 0:
        raise w.err("contacts", "k_ns", f"K_ns = {k_ns:g} must be 0 with a sphere (3-D) assembly: a sphere contact "
                                        "is isotropic in its tangent plane and has no K_ns (docs/conventions.md, "
                                        "'Three dimensions'); remove k_ns")
    if "G_t" not in t:
        return None
    G_t = check_number(w, "contacts", "G_t", t["G_t"], " in kN mm")
    if not G_t >= 0:
        raise w.err("contacts", "G_t", f"G_t = {G_t:g} must satisfy G_t >= 0 (kN mm)")
    return G_t


def _fabric(w, t: dict | None, has_assembly: bool) -> FabricConfig | None:
    if has_assembly:
        if t is not None:
            raise w.err("fabric", None, "an assembly scene measures its fabric (l^2 N_p, l^4 N_p, harmonics) "
                                        "from the contacts; remove [fabric] or remove [assembly]")
        return None
    if t is None:
        raise w.err("fabric", None, "missing section; a scene without [assembly] needs [fabric] with l (mm) "
                                    "and N_p (contacts per mm^2), or l2N_p and l4N_p")
    check_keys(w, "fabric", t, section_keys("fabric"))
    given = {k: check_number(w, "fabric", k, v) for k, v in t.items()}
    for k, v in given.items():
        if not v > 0:
            raise w.err("fabric", k, f"must be > 0, got {v:g}")
    if set(given) == {"l", "N_p"}:
        return FabricConfig(given["l"], given["N_p"])
    if set(given) == {"l2N_p", "l4N_p"}:
        l2, l4 = given["l2N_p"], given["l4N_p"]
        fab = FabricConfig(math.sqrt(l4) / math.sqrt(l2), (l2 / l4) * l2)
        if not (math.isfinite(fab.l) and math.isfinite(fab.N_p) and fab.l > 0 and fab.N_p > 0):
            raise w.err("fabric", "l2N_p, l4N_p", f"l = sqrt(l4N_p/l2N_p) = {fab.l:g} and N_p = l2N_p^2/l4N_p = "
                                                  f"{fab.N_p:g} are not finite positive numbers")
        return fab
    raise w.err("fabric", ", ".join(sorted(given)) or None,
                "expected either l (mm) and N_p (1/mm^2), or l2N_p (= l^2 N_p) and l4N_p (= l^4 N_p)")



def _is_packaged(path: Path) -> bool:
    pkg = Path(__file__).resolve().parent
    try:
        path.resolve().relative_to(pkg)
        return True
    except ValueError:
        return False


def default_cache_dir() -> Path:
    """$GRAINMECH_CACHE, else ~/.cache/grainmech."""
    env = os.environ.get("GRAINMECH_CACHE")
    return Path(env).expanduser() if env else Path("~/.cache/grainmech").expanduser()


def _output(w, t: dict | None, path: Path, name: str, out: Path | None, allow_outside: bool) -> OutputConfig:
    t = {} if t is None else t
    check_keys(w, "output", t, section_keys("output"))
    # shipped scenes write under the current directory, never into the installed package
    base = Path.cwd().resolve() if _is_packaged(path) else path.resolve().parent
    if out is not None:
        d = Path(out).expanduser().resolve()          # the command line's --out: any folder
        check_string(w, "output", "dir", t.get("dir", ""))
    else:
        d = scene_path(w, "output", "dir", check_string(w, "output", "dir", t.get("dir", f"out/{name}")), base,
                        allow_outside)
    if d.exists() and not d.is_dir():
        raise w.err("output", "dir", f"{str(d)!r} exists and is not a folder")
    formats = check_choices(w, "output", "formats", t.get("formats", list(FORMATS)), FORMATS)
    if "cache_dir" in t:
        c = scene_path(w, "output", "cache_dir", check_string(w, "output", "cache_dir", t["cache_dir"]),
                        path.resolve().parent, allow_outside)
    else:
        c = default_cache_dir()
    for q in (c, c / "densities"):
        if q.exists() and not q.is_dir():
            raise w.err("output", "cache_dir", f"{str(q)!r} exists and is not a folder (the density cache)")
    return OutputConfig(dir=d, formats=formats, cache_dir=c)


def run_inputs(path: Path, assembly: AssemblyConfig | None, cache_dir: Path | None) -> dict:
    """The inputs of a scene run that its output folder may never be or hold: ``{what: path}``."""
    return {"the scene file": Path(path), "the assembly file": assembly.path if assembly is not None else None,
            "the cache folder": cache_dir}


def scene_inputs(scene) -> dict:
    """:func:`run_inputs` of a validated scene."""
    return run_inputs(scene.path, scene.assembly, scene.output.cache_dir)


def _depth(x, limit: int, level: int = 0) -> int:
    """Nesting depth of tables and arrays, stopping beyond ``limit`` (never recurses deeper)."""
    if level > limit or not isinstance(x, (dict, list)):
        return level
    items = x.values() if isinstance(x, dict) else x
    return max((_depth(v, limit, level + 1) for v in items), default=level + 1)


def _refusals(w, assembly: AssemblyConfig | None, experiment: ExperimentConfig, memory: int | None) -> tuple:
    """What a valid scene cannot do on this machine (see the module docstring)."""
    from grainmech.runtime.assembly import limits

    out = []
    if assembly is not None:
        try:
            limits.check_grains(assembly.n_grains, f"{w.file}: [assembly]", identify=True, memory=memory,
                                dim=assembly.dim, solver=experiment.solver)
        except RefusedError as exc:
            out.append(str(exc))
        if experiment.solver == "cholmod" and importlib.util.find_spec("sksparse") is None:
            out.append(f"{w.file}: [experiment] solver: 'cholmod' needs scikit-sparse (pip install "
                       "'grainmech[fast]'), which is not installed; use 'auto' or 'splu'")
    return tuple(out)


def read_toml(text: str, file: str) -> dict:
    """The TOML document ``text`` of the scene (or ensemble) file named ``file``; InputError if it is not TOML."""
    from grainmech.reading import check_nesting

    check_nesting(text, file, "toml", MAX_NESTING)  # tomllib recurses once per level: bound it before parsing
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{file}: not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{file}: not valid TOML: nested too deeply (a scene nests at most "
                         f"{MAX_NESTING} levels)") from None


def parse_scene(text: str, path: Path, out: Path | None = None, allow_outside: bool = False,
                memory: int | None = None) -> Scene:
    """Validate the TOML ``text`` of the scene file ``path`` (used for messages and relative paths).

    ``out``: the command line's output folder (replaces ``[output] dir``); ``allow_outside``: paths of
    the scene may leave its folder; ``memory``: bytes to check the memory estimate against
    (default: this machine's physical memory).
    """
    path = Path(path)
    w = Where(path)
    doc = read_toml(text, w.file)
    if _depth(doc, MAX_NESTING) > MAX_NESTING:
        raise InputError(f"{w.file}: tables or arrays nested more than {MAX_NESTING} levels deep; a scene "
                         "needs at most [section] key = {{...}}")
    valid = tuple(SECTIONS) + TOP_KEYS
    for key, v in doc.items():
        if key not in valid:
            what = "section" if isinstance(v, dict) else "key"
            raise w.err(None, None if what == "section" else key,
                        f"unknown {what} {('[' + key + ']') if what == 'section' else ''}".rstrip()
                        + f"; {closest(key, valid)}valid sections: "
                        + ", ".join(f"[{s}]" for s in SECTIONS) + f"; top-level keys: {', '.join(TOP_KEYS)}")
        if key in SECTIONS:
            check_table(w, key, v)
    name = check_string(w, None, "name", doc.get("name", path.stem))
    if not name or any(c in name for c in "/\\\0") or name in (".", "..") or len(name) > 100 \
            or not name.isprintable():
        raise w.err(None, "name", f"expected a plain name of at most 100 printable characters (used for the "
                                  f"output folder), got {name!r}")
    description = check_string(w, None, "description", doc.get("description", ""))
    base = path.resolve().parent
    assembly = assembly_config(w, doc.get("assembly"), base, allow_outside)
    has_asm = assembly is not None
    dim = assembly.dim if has_asm else 2
    contacts = _contacts(w, doc.get("contacts"), dim)
    fabric = _fabric(w, doc.get("fabric"), has_asm)
    density = density_config(w, doc.get("density"), has_asm, dim)

    t = doc.get("tensors", {})
    check_keys(w, "tensors", t, section_keys("tensors"))
    tensors = TensorsConfig(check_choices(w, "tensors", "wanted", t.get("wanted", list(TENSORS)), TENSORS))

    t = doc.get("experiment", {})
    check_keys(w, "experiment", t, section_keys("experiment"))
    if t and not has_asm:
        raise w.err("experiment", next(iter(t)), "this scene has no [assembly], so there is no experiment; "
                                                 "remove [experiment] or add [assembly]")
    experiment = ExperimentConfig(
        bc=check_choice(w, "experiment", "bc", t.get("bc", "paper"), BCS),
        method=check_choice(w, "experiment", "method", t.get("method", "condensation"), METHODS),
        solver=check_choice(w, "experiment", "solver", t["solver"], solver_names()) if "solver" in t else "auto")

    t = doc.get("average", {})
    check_keys(w, "average", t, section_keys("average"))
    average = AverageConfig(check_boolean(w, "average", "vrh", t.get("vrh", True)))

    t = doc.get("invert", {})
    check_keys(w, "invert", t, section_keys("invert"))
    invert = InvertConfig(check_boolean(w, "invert", "enabled", t.get("enabled", False)),
                          check_choice(w, "invert", "density", t.get("density", "isotropic"), INVERT_DENSITIES),
                          check_choice(w, "invert", "source", t.get("source", "auto"), INVERT_SOURCES))
    if invert.source == "hill" and not average.vrh:
        raise w.err("invert", "source", "'hill' needs the rotation averages; set [average] vrh = true")

    dispersion = _dispersion(w, doc.get("dispersion"), has_asm, dim)
    output = _output(w, doc.get("output"), path, name, out, allow_outside)
    # the output folder is replaced whole: never the scene's folder, one above it, or one holding an input
    from grainmech.runtime.scenes.outdir import check_replaceable

    check_replaceable(output.dir, run_inputs(path, assembly, output.cache_dir),
                      option="--out" if out is not None else f"{w.file}: [output] dir")
    return Scene(path=path.resolve(), name=name, description=description, density=density, contacts=contacts,
                 tensors=tensors, experiment=experiment, average=average, invert=invert, output=output,
                 assembly=assembly, fabric=fabric, dispersion=dispersion,
                 refusals=_refusals(w, assembly, experiment, memory))


#: Largest scene file read (a scene is a few hundred bytes; this leaves room for long descriptions).
MAX_SCENE_BYTES = 1_000_000


def load_scene(path, out=None, allow_outside: bool = False, memory: int | None = None) -> Scene:
    """Read and validate a scene file; raises InputError / FileNotFoundError before any work
    (see :func:`parse_scene` for the keywords)."""
    from grainmech.reading import read_text

    path = Path(path)
    # a regular file (a FIFO or /dev/zero would block or never end) of at most MAX_SCENE_BYTES
    text = read_text(path, "scene", MAX_SCENE_BYTES)
    return parse_scene(text, path, out=out, allow_outside=allow_outside, memory=memory)


def solver_names() -> tuple[str, ...]:
    """Solver names ``grainmech.runtime.mechanics.identify`` accepts: ``experiments.SOLVERS`` itself.

    Imported only when a scene sets ``[experiment] solver`` (assembly scenes, which import scipy's
    solvers anyway), so validating a closed-form scene never imports scipy.sparse.
    """
    from grainmech.runtime.mechanics.experiments import SOLVERS

    return tuple(SOLVERS)
