"""Validation of a scene file: everything is checked before any work.

:func:`load_scene` parses the file (stdlib ``tomllib``) and validates unknown sections and keys
(with the closest valid key), types, the contact stiffness, the density (user text goes through
:func:`grainmech.derive.density.parse_density`, never ``eval``), tensor names, the assembly file
and the output formats.  Every error is a ValueError (FileNotFoundError for a missing assembly
file) whose message starts with ``<file>: [section] key:``.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from pathlib import Path

import numpy as np

from grainmech.runtime.jobs.schema import *  # noqa: F401,F403  (the section dataclasses and constants)
from grainmech.runtime.jobs.schema import (AssemblyConfig, AverageConfig, ContactsConfig, DensityConfig,
                                           ExperimentConfig, FabricConfig, InvertConfig, OutputConfig, Scene,
                                           TensorsConfig)

# ----------------------------------------------------------------------------- validation helpers

class _Where:
    """Formats ``<file>: [section] key: message`` for every validation error."""

    def __init__(self, path: Path):
        self.file = path.name

    def err(self, section: str | None, key: str | None, msg: str) -> ValueError:
        where = self.file + ":"
        if section is not None:
            where += f" [{section}]"
        if key is not None:
            where += f" {key}"
        return ValueError(f"{where}: {msg}")


def _closest(word: str, valid) -> str:
    hit = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.5)
    if not hit:
        lower = {v.lower(): v for v in valid}
        hit = [lower[word.lower()]] if word.lower() in lower else []
    return f"did you mean {hit[0]!r}? " if hit else ""


def _type_name(v) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "an array",
            dict: "a table"}.get(type(v), type(v).__name__) + f" ({v!r})"


def _check_keys(w: _Where, section: str, table: dict, valid) -> None:
    for key in table:
        if key not in valid:
            raise w.err(section, key, f"unknown key; {_closest(key, valid)}valid keys: {', '.join(valid)}")


def _number(w, section, key, v, unit: str = "") -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise w.err(section, key, f"expected a number{unit}, got {_type_name(v)}")
    x = float(v)
    if not math.isfinite(x):
        raise w.err(section, key, f"expected a finite number{unit}, got {x!r}")
    return x


def _integer(w, section, key, v, minimum: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise w.err(section, key, f"expected an integer, got {_type_name(v)}")
    if minimum is not None and v < minimum:
        raise w.err(section, key, f"expected an integer >= {minimum}, got {v}")
    return int(v)


def _boolean(w, section, key, v) -> bool:
    if not isinstance(v, bool):
        raise w.err(section, key, f"expected true or false, got {_type_name(v)}")
    return v


def _string(w, section, key, v) -> str:
    if not isinstance(v, str):
        raise w.err(section, key, f"expected a string, got {_type_name(v)}")
    return v


def _choice(w, section, key, v, choices) -> str:
    s = _string(w, section, key, v)
    if s not in choices:
        raise w.err(section, key, f"unknown value {s!r}; {_closest(s, choices)}expected one of "
                                  f"{', '.join(repr(c) for c in choices)}")
    return s


def _choices(w, section, key, v, choices) -> tuple[str, ...]:
    if not isinstance(v, list):
        raise w.err(section, key, f"expected an array of strings from {list(choices)}, got {_type_name(v)}")
    out = []
    for item in v:
        if not isinstance(item, str):
            raise w.err(section, key, f"expected strings from {list(choices)}, got {_type_name(item)}")
        if item not in choices:
            raise w.err(section, key, f"unknown name {item!r}; {_closest(item, choices)}expected names from "
                                      f"{', '.join(repr(c) for c in choices)}")
        if item in out:
            raise w.err(section, key, f"{item!r} is listed twice")
        out.append(item)
    if not out:
        raise w.err(section, key, f"expected at least one of {list(choices)}, got an empty array")
    return tuple(out)


def _table(w, section, v) -> dict:
    if not isinstance(v, dict):
        raise w.err(section, None, f"expected a table [{section}], got {_type_name(v)}")
    return v


# ----------------------------------------------------------------------------- sections

def _num(x: float) -> str:
    """6 significant digits, always with a decimal point (1.0, 153.125, 2.5e-07)."""
    s = f"{x:.6g}"
    return s + ".0" if s.lstrip("-").isdigit() else s


def _contacts(w, t: dict | None) -> ContactsConfig:
    if t is None:
        raise w.err("contacts", None, "missing section; a scene needs [contacts] with k_n and k_s (kN/mm)")
    _check_keys(w, "contacts", t, SECTION_KEYS["contacts"])
    for key in ("k_n", "k_s"):
        if key not in t:
            raise w.err("contacts", key, "missing; expected a number in kN/mm")
    k_n = _number(w, "contacts", "k_n", t["k_n"], " in kN/mm")
    k_s = _number(w, "contacts", "k_s", t["k_s"], " in kN/mm")
    k_ns = _number(w, "contacts", "k_ns", t.get("k_ns", 0.0), " in kN/mm")
    G = _number(w, "contacts", "G", t.get("G", 0.0), " in kN mm")
    if not k_n > 0:
        raise w.err("contacts", "k_n", f"K_n = {k_n:g} must be > 0 (kN/mm)")
    if k_s < 0:
        raise w.err("contacts", "k_s", f"K_s = {k_s:g} must be >= 0 (kN/mm)")
    if G < 0:
        raise w.err("contacts", "G", f"G = {G:g} must be >= 0 (kN mm)")
    if k_n * k_s < k_ns**2:
        raise w.err("contacts", "k_ns", f"K_n K_s = {_num(k_n * k_s)} < K_ns^2 = {_num(k_ns**2)}; the contact stiffness "
                                        "must be positive semi-definite (eq. 33)")
    return ContactsConfig(k_n, k_s, k_ns, G)


def _fabric(w, t: dict | None, has_assembly: bool) -> FabricConfig | None:
    if has_assembly:
        if t is not None:
            raise w.err("fabric", None, "an assembly scene measures its fabric (l^2 N_p, l^4 N_p, harmonics) "
                                        "from the contacts; remove [fabric] or remove [assembly]")
        return None
    if t is None:
        raise w.err("fabric", None, "missing section; a scene without [assembly] needs [fabric] with l (mm) "
                                    "and N_p (contacts per mm^2), or l2N_p and l4N_p")
    _check_keys(w, "fabric", t, SECTION_KEYS["fabric"])
    given = {k: _number(w, "fabric", k, v) for k, v in t.items()}
    for k, v in given.items():
        if not v > 0:
            raise w.err("fabric", k, f"must be > 0, got {v:g}")
    if set(given) == {"l", "N_p"}:
        return FabricConfig(given["l"], given["N_p"])
    if set(given) == {"l2N_p", "l4N_p"}:
        l2, l4 = given["l2N_p"], given["l4N_p"]
        return FabricConfig(math.sqrt(l4 / l2), l2 * l2 / l4)
    raise w.err("fabric", ", ".join(sorted(given)) or None,
                "expected either l (mm) and N_p (1/mm^2), or l2N_p (= l^2 N_p) and l4N_p (= l^4 N_p)")


def _assembly(w, t: dict | None, base: Path) -> AssemblyConfig | None:
    if t is None:
        return None
    _check_keys(w, "assembly", t, SECTION_KEYS["assembly"])
    if "builder" not in t:
        raise w.err("assembly", "builder", f"missing; expected one of {', '.join(map(repr, BUILDERS))}")
    b = _choice(w, "assembly", "builder", t["builder"], BUILDERS)
    for key in t:
        if key != "builder" and key not in BUILDER_KEYS[b]:
            raise w.err("assembly", key, f"does not apply to builder {b!r} (its keys: {', '.join(BUILDER_KEYS[b])})")
    kw: dict = {"builder": b}
    if "diameter" in t:
        kw["diameter"] = _number(w, "assembly", "diameter", t["diameter"], " in mm")
        if not kw["diameter"] > 0:
            raise w.err("assembly", "diameter", f"must be > 0 mm, got {kw['diameter']:g}")
    if b == "paper":
        name = _string(w, "assembly", "name", t.get("name", "A"))
        if name.upper() not in ("A", "B", "C"):
            raise w.err("assembly", "name", f"unknown paper assembly {name!r}; expected 'A', 'B' or 'C'")
        kw["name"] = name.upper()
        rep = t.get("repeat", [1, 1])
        if not (isinstance(rep, list) and len(rep) == 2):
            raise w.err("assembly", "repeat", f"expected two positive integers [rx, ry], got {_type_name(rep)}")
        kw["repeat"] = tuple(_integer(w, "assembly", "repeat", r, 1) for r in rep)
    elif b == "hexagonal":
        kw["nx"] = _integer(w, "assembly", "nx", t.get("nx", 1), 1)
        kw["ny"] = _integer(w, "assembly", "ny", t.get("ny", 2), 2)
        if kw["ny"] % 2:
            raise w.err("assembly", "ny", f"expected an even number of rows (rows alternate), got {kw['ny']}")
    elif b == "tridisperse":
        kw["n_grains"] = _integer(w, "assembly", "n_grains", t.get("n_grains", 288), 32)
        kw["seed"] = _integer(w, "assembly", "seed", t.get("seed", 2015), 0)
    else:
        if "path" not in t:
            raise w.err("assembly", "path", "missing; expected the path of a .npz or .json assembly file, "
                                            "relative to the scene file")
        p = Path(_string(w, "assembly", "path", t["path"])).expanduser()
        p = p if p.is_absolute() else (base / p)
        if p.suffix not in (".npz", ".json"):
            raise w.err("assembly", "path", f"expected a .npz or .json assembly file, got {p.name!r}")
        if not p.is_file():
            raise FileNotFoundError(f"{w.file}: [assembly] path: no such file {str(p)!r} "
                                    "(paths are relative to the scene file)")
        kw["path"] = p.resolve()
    return AssemblyConfig(**kw)


def _density(w, t: dict | None, has_assembly: bool) -> DensityConfig:
    if t is None:
        return DensityConfig(kind="measured" if has_assembly else "isotropic")
    _check_keys(w, "density", t, SECTION_KEYS["density"])
    kind = _choice(w, "density", "kind", t.get("kind", "isotropic"), DENSITY_KINDS)
    allowed = {"isotropic": ("kind",), "measured": ("kind",), "fourier": ("kind", "coefficients"),
               "expression": ("kind", "expr", "params", "normalize")}[kind]
    for key in t:
        if key not in allowed:
            raise w.err("density", key, f"does not apply to kind = {kind!r} (its keys: {', '.join(allowed)})")
    if kind == "measured":
        if not has_assembly:
            raise w.err("density", "kind", "'measured' takes the harmonics of an assembly's contacts; "
                                           "this scene has no [assembly]")
        return DensityConfig(kind="measured")
    if kind == "isotropic":
        return DensityConfig(kind="isotropic")
    if kind == "fourier":
        coeffs = _table(w, "density.coefficients", t.get("coefficients", {}))
        _check_keys(w, "density", coeffs, HARMONIC_NAMES)
        c = {k: _number(w, "density", f"coefficients.{k}", v) for k, v in coeffs.items()}
        _check_fourier_nonnegative(w, c)
        return DensityConfig(kind="fourier", coefficients=c)
    if "expr" not in t:
        raise w.err("density", "expr", "missing; expected xi(t) as a string, e.g. \"(1 + 0.3*cos(2*t))/(2*pi)\"")
    expr = _string(w, "density", "expr", t["expr"]).strip()
    params = _table(w, "density.params", t.get("params", {}))
    p = {k: _number(w, "density", f"params.{k}", v) for k, v in params.items()}
    normalize = _boolean(w, "density", "normalize", t.get("normalize", False))
    _check_expression(w, expr, p, normalize)
    return DensityConfig(kind="expression", expr=expr, params=p, normalize=normalize)


def fourier_xi(coefficients: dict, t: np.ndarray) -> np.ndarray:
    """xi(t) = (1/2pi)[1 + sum_m a_m cos mt + b_m sin mt] (even Fourier form, conventions), [n]."""
    xi = np.ones_like(t)
    for m in (2, 4, 6):
        xi = xi + coefficients.get(f"a{m}", 0.0) * np.cos(m * t) + coefficients.get(f"b{m}", 0.0) * np.sin(m * t)
    return xi / (2 * np.pi)


def _check_fourier_nonnegative(w, c: dict) -> None:
    t = np.linspace(0.0, 2 * np.pi, NONNEG_SAMPLES, endpoint=False)
    xi = fourier_xi(c, t)
    k = int(np.argmin(xi))
    if xi[k] < -1e-12:
        raise w.err("density", "coefficients", f"xi(t) is negative: xi({t[k]:.4f}) = {xi[k]:.4g} < 0; a density of "
                                               "contact directions must be >= 0 everywhere (eq. 17a)")


def _check_expression(w, expr: str, params: dict, normalize: bool) -> None:
    """Parse safely (grainmech.derive.density), check parameters, non-negativity and normalisation."""
    from grainmech.derive import density as dens

    try:
        d = dens.parse_density(expr)
    except ValueError as exc:
        raise w.err("density", "expr", f"cannot use {expr!r}: {exc}") from None
    free = [str(s) for s in d.params]
    missing = [s for s in free if s not in params]
    if missing:
        raise w.err("density", "params", f"missing value(s) for {', '.join(missing)} (free parameters of expr "
                                          f"{expr!r}); expected params = {{{', '.join(f'{s} = ...' for s in free)}}}")
    for k in params:
        if k not in free:
            raise w.err("density", f"params.{k}", f"not a parameter of expr {expr!r}; "
                                                  f"{_closest(k, free)}its free parameters: {', '.join(free) or 'none'}")
    try:
        dens.check_nonnegative(d, params, n_samples=NONNEG_SAMPLES)
    except ValueError as exc:
        raise w.err("density", "expr", str(exc)) from None
    if not normalize:
        try:
            dens.check_normalisation(d, params)
        except ValueError as exc:
            raise w.err("density", "expr", f"{exc}; xi must integrate to 1 over [0, 2 pi) (eq. 17a), or set "
                                           "normalize = true") from None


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


def _output(w, t: dict | None, path: Path, name: str) -> OutputConfig:
    t = {} if t is None else t
    _check_keys(w, "output", t, SECTION_KEYS["output"])
    base = Path.cwd() if _is_packaged(path) else path.parent
    d = Path(_string(w, "output", "dir", t.get("dir", f"out/{name}"))).expanduser()
    d = d if d.is_absolute() else base / d
    if d.exists() and not d.is_dir():
        raise w.err("output", "dir", f"{str(d)!r} exists and is not a folder")
    formats = _choices(w, "output", "formats", t.get("formats", list(FORMATS)), FORMATS)
    if "cache_dir" in t:
        c = Path(_string(w, "output", "cache_dir", t["cache_dir"])).expanduser()
        c = c if c.is_absolute() else path.parent / c
    else:
        c = default_cache_dir()
    return OutputConfig(dir=d.resolve(), formats=formats, cache_dir=c)


def parse_scene(text: str, path: Path) -> Scene:
    """Validate the TOML ``text`` of the scene file ``path`` (used for messages and relative paths)."""
    path = Path(path)
    w = _Where(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{w.file}: not valid TOML: {exc}") from None
    valid = tuple(SECTION_KEYS) + TOP_KEYS
    for key, v in doc.items():
        if key not in valid:
            what = "section" if isinstance(v, dict) else "key"
            raise w.err(None, None if what == "section" else key,
                        f"unknown {what} {('[' + key + ']') if what == 'section' else ''}".rstrip()
                        + f"; {_closest(key, valid)}valid sections: "
                        + ", ".join(f"[{s}]" for s in SECTION_KEYS) + f"; top-level keys: {', '.join(TOP_KEYS)}")
        if key in SECTION_KEYS:
            _table(w, key, v)
    name = _string(w, None, "name", doc.get("name", path.stem))
    if not name or any(c in name for c in "/\\") or name in (".", ".."):
        raise w.err(None, "name", f"expected a plain name (used for the output folder), got {name!r}")
    description = _string(w, None, "description", doc.get("description", ""))
    base = path.resolve().parent
    assembly = _assembly(w, doc.get("assembly"), base)
    has_asm = assembly is not None
    contacts = _contacts(w, doc.get("contacts"))
    fabric = _fabric(w, doc.get("fabric"), has_asm)
    density = _density(w, doc.get("density"), has_asm)

    t = doc.get("tensors", {})
    _check_keys(w, "tensors", t, SECTION_KEYS["tensors"])
    tensors = TensorsConfig(_choices(w, "tensors", "wanted", t.get("wanted", list(TENSORS)), TENSORS))

    t = doc.get("experiment", {})
    _check_keys(w, "experiment", t, SECTION_KEYS["experiment"])
    if t and not has_asm:
        raise w.err("experiment", next(iter(t)), "this scene has no [assembly], so there is no experiment; "
                                                 "remove [experiment] or add [assembly]")
    experiment = ExperimentConfig(
        bc=_choice(w, "experiment", "bc", t.get("bc", "paper"), BCS),
        method=_choice(w, "experiment", "method", t.get("method", "condensation"), METHODS),
        solver=_choice(w, "experiment", "solver", t.get("solver", "auto"), solver_names()))

    t = doc.get("average", {})
    _check_keys(w, "average", t, SECTION_KEYS["average"])
    average = AverageConfig(_boolean(w, "average", "vrh", t.get("vrh", True)))

    t = doc.get("invert", {})
    _check_keys(w, "invert", t, SECTION_KEYS["invert"])
    invert = InvertConfig(_boolean(w, "invert", "enabled", t.get("enabled", False)),
                          _choice(w, "invert", "density", t.get("density", "isotropic"), INVERT_DENSITIES),
                          _choice(w, "invert", "source", t.get("source", "auto"), INVERT_SOURCES))
    if invert.source == "hill" and not average.vrh:
        raise w.err("invert", "source", "'hill' needs the rotation averages; set [average] vrh = true")

    output = _output(w, doc.get("output"), path, name)
    return Scene(path=path.resolve(), name=name, description=description, density=density, contacts=contacts,
                 tensors=tensors, experiment=experiment, average=average, invert=invert, output=output,
                 assembly=assembly, fabric=fabric)


def load_scene(path) -> Scene:
    """Read and validate a scene file; raises ValueError / FileNotFoundError before any work."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scene file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path.name}: not UTF-8 text: {exc}") from None
    return parse_scene(text, path)


def solver_names() -> tuple[str, ...]:
    """Solver names ``grainmech.runtime.mechanics.identify`` accepts (``grainmech.runtime.mechanics.experiments.SOLVERS``).

    Kept here as a copy so that validating a closed-form-only scene never imports
    ``grainmech.runtime.mechanics.experiments`` (and with it scipy.sparse); ``tests/test_scene.py`` pins the copy.
    """
    return ("auto", "splu", "cholmod")
