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

This module imports numpy only at import time; sympy is imported (inside ``derive``) only to
validate an expression density, jinja2 only when a module must be derived, and scipy's sparse
solvers only when an assembly is identified.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

# ----------------------------------------------------------------------------- schema

TENSORS = ("C_M", "C_m", "A")
DENSITY_KINDS = ("isotropic", "fourier", "expression", "measured")
BUILDERS = ("paper", "hexagonal", "tridisperse", "file")
BCS = ("paper", "periodic", "affine")
METHODS = ("condensation", "energy")
FORMATS = ("json", "md", "csv")
INVERT_DENSITIES = ("isotropic", "measured")
INVERT_SOURCES = ("auto", "unit_cell", "hill")
HARMONIC_NAMES = ("a2", "b2", "a4", "b4", "a6", "b6")
#: xi of a Fourier scene is checked for negativity on this many equally spaced angles
#: (a trigonometric polynomial of degree 6: its minimum is found to ~1e-7 relative)
NONNEG_SAMPLES = 4096

#: Keys of each section, for the "did you mean" suggestions and the docs.
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "density": ("kind", "coefficients", "expr", "params", "normalize"),
    "assembly": ("builder", "name", "repeat", "diameter", "nx", "ny", "n_grains", "seed", "path"),
    "contacts": ("k_n", "k_s", "k_ns", "G"),
    "fabric": ("l", "N_p", "l2N_p", "l4N_p"),
    "tensors": ("wanted",),
    "experiment": ("bc", "method", "solver"),
    "average": ("vrh",),
    "invert": ("enabled", "density", "source"),
    "output": ("dir", "formats", "cache_dir"),
}
TOP_KEYS = ("name", "description")
#: Keys of [assembly] that each builder takes (besides ``builder``).
BUILDER_KEYS = {
    "paper": ("name", "repeat", "diameter"),
    "hexagonal": ("nx", "ny", "diameter"),
    "tridisperse": ("n_grains", "seed"),
    "file": ("path",),
}


@dataclass(frozen=True)
class DensityConfig:
    """[density]: the density of contact directions xi(t) (eq. 17a) used by the closed forms.

    kind: "isotropic" (xi = 1/2pi, ``generated/closed_forms_2d.py``), "fourier" (the even
        Fourier form with ``coefficients``, ``generated/fourier_2d.py``), "expression" (``expr``
        in t with ``params``; a module generated for it and cached), or "measured" (the
        harmonics of the assembly's contact directions; assembly scenes only, the default there).
    coefficients: {a2, b2, a4, b4, a6, b6} of xi = (1/2pi)[1 + sum a_m cos mt + b_m sin mt].
    expr: xi(t) as text, e.g. "exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))".
    params: numeric values of the free parameters of ``expr``.
    normalize: divide xi by its integral instead of requiring it to integrate to 1.
    """

    kind: str = "isotropic"
    coefficients: dict = field(default_factory=dict)
    expr: str | None = None
    params: dict = field(default_factory=dict)
    normalize: bool = False


@dataclass(frozen=True)
class AssemblyConfig:
    """[assembly]: the grains to identify on (absent: a closed-form-only scene).

    builder: "paper" (A, B, C of Section 4.1), "hexagonal", "tridisperse" (Section 4.2), "file".
    name: paper assembly "A" | "B" | "C".   repeat: [rx, ry] copies of the paper's unit cell.
    diameter: disk diameter in mm (paper, hexagonal; default 1).   nx, ny: hexagonal sites.
    n_grains, seed: tridisperse packing.   path: .npz/.json assembly file (resolved, absolute).
    """

    builder: str
    name: str = "A"
    repeat: tuple[int, int] = (1, 1)
    diameter: float = 1.0
    nx: int = 1
    ny: int = 2
    n_grains: int = 288
    seed: int = 2015
    path: Path | None = None


@dataclass(frozen=True)
class ContactsConfig:
    """[contacts]: grain-pair constants of eqs. (19), (33): k_n, k_s, k_ns in kN/mm, G in kN mm.

    Required: ``K_n > 0``, ``K_s >= 0``, ``G >= 0`` and ``K_n K_s >= K_ns^2`` (the 2x2 matrix
    of eq. 33 positive semi-definite).
    """

    k_n: float
    k_s: float
    k_ns: float = 0.0
    G: float = 0.0


@dataclass(frozen=True)
class FabricConfig:
    """[fabric]: the geometry of a closed-form-only scene, ``l`` (mm) and ``N_p`` (1/mm^2).

    Either ``l`` and ``N_p``, or the two moments ``l2N_p = l^2 N_p`` and ``l4N_p = l^4 N_p``
    (then l = sqrt(l4N_p / l2N_p), N_p = l2N_p^2 / l4N_p).  Assembly scenes measure it instead.
    """

    l: float
    N_p: float

    @property
    def l2N_p(self) -> float:
        return self.l**2 * self.N_p

    @property
    def l4N_p(self) -> float:
        return self.l**4 * self.N_p


@dataclass(frozen=True)
class TensorsConfig:
    """[tensors]: wanted = a subset of ["C_M", "C_m", "A"] (default all three)."""

    wanted: tuple[str, ...] = TENSORS


@dataclass(frozen=True)
class ExperimentConfig:
    """[experiment]: the identification of Section 3.2 (``grainmech.runtime.mechanics.identify``).

    bc: "paper" (eqs. 25-27), "periodic" (relaxed homogenisation), "affine" (Voigt bound).
    method: "condensation" or "energy".   solver: passed to identify ("auto" picks one).
    """

    bc: str = "paper"
    method: str = "condensation"
    solver: str = "auto"


@dataclass(frozen=True)
class AverageConfig:
    """[average]: vrh = true computes the Voigt, Reuss, Hill rotation averages (Section 4.2)."""

    vrh: bool = True


@dataclass(frozen=True)
class InvertConfig:
    """[invert]: least-squares grain-pair constants from the tensors (Section 4.3).

    enabled: run it.  density: "isotropic" or "measured": the design matrix uses the harmonics of
        the assembly's contact directions, or in a closed-form-only scene those of [density].
    source: "unit_cell" (the identified tensors, as Table 4 does for A, B, C), "hill" (their Hill
        averages, as for the tridisperse RVEs), or "auto" (Hill when [average] vrh ran, else the
        unit cell).  Closed-form-only scenes invert the closed forms.
    """

    enabled: bool = False
    density: str = "isotropic"
    source: str = "auto"


@dataclass(frozen=True)
class OutputConfig:
    """[output]: where and what to write.

    dir: output folder (resolved, absolute).  A relative ``dir`` is relative to the scene
        file's folder, except for scenes shipped inside the grainmech package
        (``runtime/jobs/scenes``), whose relative paths resolve against the current working
        directory so nothing is written into the installed package.  Default ``out/<scene>``.
    formats: subset of ["json", "md", "csv"].
    cache_dir: cache of derived density modules (default $GRAINMECH_CACHE or ~/.cache/grainmech).
    """

    dir: Path
    formats: tuple[str, ...] = FORMATS
    cache_dir: Path = Path("~/.cache/grainmech")


@dataclass(frozen=True)
class Scene:
    """One validated scene: every section's config, the file it came from, its name."""

    path: Path
    name: str
    description: str
    density: DensityConfig
    contacts: ContactsConfig
    tensors: TensorsConfig
    experiment: ExperimentConfig
    average: AverageConfig
    invert: InvertConfig
    output: OutputConfig
    assembly: AssemblyConfig | None = None
    fabric: FabricConfig | None = None

    @property
    def closed_form_only(self) -> bool:
        return self.assembly is None


@dataclass
class Step:
    """One step of a plan: ``status`` is "run" or "skip"; ``reason`` says why; ``seconds`` once run."""

    name: str
    status: str
    reason: str
    seconds: float | None = None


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


def package_dir() -> Path:
    """The folder of the ``grainmech.derive`` package, against which :data:`DERIVE_SOURCES` are read
    (located without importing it, so a plan never imports sympy)."""
    import importlib.util

    spec = importlib.util.find_spec("grainmech.derive")
    return Path(list(spec.submodule_search_locations)[0])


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


# ----------------------------------------------------------------------------- the derived-module cache

#: Files whose text determines a derived density module (hashed into the cache key).
DERIVE_SOURCES = ("templates/module.tmpl.py", "codegen.py", "density.py", "tensors.py", "average.py",
                  "notation.py")


def grainmech_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("grainmech")
    except metadata.PackageNotFoundError:
        return "source"


def cache_key(density: DensityConfig) -> str:
    """sha256 over what a derived module depends on: density text, normalize flag, grainmech
    version and the text of the template and of the derive modules (read, not imported)."""
    h = hashlib.sha256()
    h.update(json.dumps({"expr": density.expr, "normalize": density.normalize,
                         "version": grainmech_version()}, sort_keys=True).encode())
    root = package_dir()
    for rel in DERIVE_SOURCES:
        p = root / rel
        h.update(rel.encode() + b"\0" + (p.read_bytes() if p.is_file() else b"<missing>") + b"\0")
    return h.hexdigest()


def module_name(density: DensityConfig) -> str:
    return "xi_" + cache_key(density)[:20]


def cached_module_path(scene: Scene) -> Path:
    return scene.output.cache_dir / "densities" / f"{module_name(scene.density)}.py"


def derive_module(scene: Scene) -> Path:
    """Derive, render and write (atomically) the module of an expression density; returns its path."""
    from grainmech.derive import codegen

    path = cached_module_path(scene)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = scene.density
    cmd = f"grainmech run {scene.path.name}  (= grainmech derive --xi {d.expr!r} --name {path.stem}" \
          + (" --normalize" if d.normalize else "") + f" --out {path.parent})"
    spec = codegen.density_spec(d.expr, path.stem, cmd, normalize=d.normalize)
    codegen.write_atomic(path, codegen.render(spec))
    return path


def import_module_file(path: Path):
    """Import a generated module from its file (no sys.path change; numpy/scipy.special only)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"grainmech_cache_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# ----------------------------------------------------------------------------- plan

def _fmt_k(c: ContactsConfig) -> str:
    return f"K_n = {c.k_n:g}, K_s = {c.k_s:g}, K_ns = {c.k_ns:g} kN/mm, G = {c.G:g} kN mm"


def _rotations_dropped(c: ContactsConfig) -> bool:
    return c.k_s == 0 and c.k_ns == 0 and c.G == 0


def _module_label(scene: Scene) -> str:
    k = scene.density.kind
    if k == "isotropic":
        return "generated/closed_forms_2d.py"
    if k in ("fourier", "measured"):
        return "generated/fourier_2d.py"
    return str(cached_module_path(scene))


def _pruned_names(scene: Scene, wanted_fns) -> dict[str, str] | None:
    """Pruned (k_ns-free) kernels a generated module offers, ``{fn: fn_no_kns}``; None if not all exist.

    Every generated module has them (``grainmech.derive.codegen`` prints ``C_M_no_kns``, ``C_m_no_kns``,
    ``A_g_no_kns`` with k_ns = 0 substituted); only the committed modules are inspected here (a
    cached user module is not imported by the plan), and ``_closed_forms`` calls them whenever
    k_ns = 0 and the module has them.
    """
    k = scene.density.kind
    if k == "expression":
        return None
    import importlib

    mod = importlib.import_module("grainmech.generated.closed_forms_2d" if k == "isotropic" else "grainmech.generated.fourier_2d")
    names = {f: f"{f}_no_kns" for f in wanted_fns}
    return names if all(hasattr(mod, n) for n in names.values()) else None


def plan(scene: Scene) -> list[Step]:
    """What :func:`run_scene` will do, step by step, and what it skips and why (no heavy work)."""
    s: list[Step] = []
    c, d, wanted = scene.contacts, scene.density, scene.tensors.wanted
    asm = scene.assembly

    # -- density -> closed-form module
    if d.kind == "isotropic":
        s.append(Step("derive density module", "skip", "isotropic density: the committed "
                      "generated/closed_forms_2d.py (eqs. 35-37) is used; nothing to derive"))
    elif d.kind == "fourier":
        coeffs = ", ".join(f"{k} = {v:g}" for k, v in d.coefficients.items()) or "all zero"
        s.append(Step("derive density module", "skip", f"Fourier density ({coeffs}): the committed "
                      "generated/fourier_2d.py (exact in a2..b6) is used; nothing to derive"))
    elif d.kind == "measured":
        s.append(Step("derive density module", "skip", "measured density: the harmonics of the assembly's "
                      "contact directions go into the committed generated/fourier_2d.py; nothing to derive"))
    else:
        p = cached_module_path(scene)
        if p.is_file():
            s.append(Step("derive density module", "skip", f"cached: {p} (key = sha256 of the density text, "
                          "normalize flag, grainmech version, template and derive sources) is imported"))
        else:
            s.append(Step("derive density module", "run", f"derive: no cached module for xi = {d.expr!r}; "
                          f"derive (sympy) + render (jinja2) + write atomically to {p}"))

    # -- assembly and experiments
    if asm is None:
        for name in ("build assembly", "contacts and fabric", "identification experiments"):
            s.append(Step(name, "skip", "closed-form-only scene (no [assembly]): no assembly is built and "
                          "scipy.sparse / the solvers are never imported"))
    else:
        what = {"paper": f"paper assembly {asm.name}, repeat {list(asm.repeat)}, d = {asm.diameter:g} mm",
                "hexagonal": f"hexagonal {asm.nx} x {asm.ny} sites, d = {asm.diameter:g} mm",
                "tridisperse": f"tridisperse jammed packing, N = {asm.n_grains}, seed {asm.seed}",
                "file": f"assembly file {asm.path}"}[asm.builder]
        s.append(Step("build assembly", "run", what))
        s.append(Step("contacts and fabric", "run", "periodic neighbour search; N_p, l^2 N_p, l^4 N_p, harmonics"))
        if _rotations_dropped(c):
            s.append(Step("rotational DOFs", "skip", "K_s = 0 and G = 0 (so K_ns = 0): no energy depends on a "
                          "rotation; identify drops the w DOFs (2 DOFs per grain instead of 3)"))
        else:
            s.append(Step("rotational DOFs", "run", f"kept (K_s = {c.k_s:g}, K_ns = {c.k_ns:g}, G = {c.G:g}): "
                          "3 DOFs per grain (u1, u2, w)"))
        bc = scene.experiment.bc
        eq = {"C_M": "eq. 25", "C_m": "eq. 26", "A": "eq. 27"}
        for t in TENSORS:
            if t in wanted:
                s.append(Step(f"experiment {t} ({eq[t]})", "run", f"bc = {bc}, method = {scene.experiment.method}"
                              + ("; where the assembly carries no anchor branches identify also runs the "
                                 "'longest' anchor rule (same partition) for the sensitivity report"
                                 if bc == "paper" and t != "C_M" and asm.builder != "paper" else "")))
            else:
                s.append(Step(f"experiment {t} ({eq[t]})", "skip", f"{t} is not in [tensors] wanted: its load "
                              "cases are not run"))
        share = ", ".join(wanted)
        if bc == "affine":
            s.append(Step("factorisation", "skip", "bc = affine: every DOF is prescribed; nothing to factor"))
        else:
            part = ("boundary grains and their immediate neighbours prescribed, the rest free" if bc == "paper"
                    else "one grain's translations pinned, every other DOF free")
            s.append(Step("factorisation", "run", f"solver = {scene.experiment.solver}; one factorisation of "
                          f"K_ff per DOF partition ({part}): shared by {share}"
                          + (" (one partition)" if len(wanted) > 1 else "")))

    # -- closed forms (eqs. 29-31)
    geom = ("l, N_p of [fabric]" if asm is None else
            "the measured fabric (l^2 N_p, l^4 N_p" + (", harmonics" if d.kind == "measured" else "") + ")")
    names = {"C_M": "closed form C_M (eqs. 29, 35)", "C_m": "closed form C_m (eqs. 30, 36)"}
    for t in ("C_M", "C_m"):
        if t in wanted:
            s.append(Step(names[t], "run", f"{_module_label(scene)} at {_fmt_k(c)}, {geom}"))
        else:
            s.append(Step(names[t], "skip", f"{t} is not in [tensors] wanted = {list(wanted)}"))
    if "A" in wanted:
        s.append(Step("closed form A^g (eqs. 31a, 37)", "run", f"{_module_label(scene)}, {geom}"))
        if c.G == 0:
            s.append(Step("closed form A^u (eqs. 31b, 37)", "skip",
                          "G = 0: A^u is linear in G and vanishes identically; not evaluated (A = A^g)"))
        else:
            s.append(Step("closed form A^u (eqs. 31b, 37)", "run", f"G = {c.G:g} kN mm: A = A^g + A^u"))
    else:
        s.append(Step("closed form A (eq. 31)", "skip", f"A is not in [tensors] wanted = {list(wanted)}"))
    fns = [f for t in wanted for f in {"C_M": ["C_M"], "C_m": ["C_m"], "A": ["A_g"]}[t]]
    if c.k_ns == 0:
        pruned = _pruned_names(scene, fns)
        if pruned:
            s.append(Step("prune k_ns terms", "run", "k_ns = 0: the pruned kernels "
                          + ", ".join(pruned.values()) + " are evaluated"))
        else:
            s.append(Step("prune k_ns terms", "skip", "k_ns = 0, but no pruned kernel exists in "
                          f"{_module_label(scene)} (codegen generates none): the full generated functions are "
                          "evaluated with k_ns = 0; nothing is pruned"))
    else:
        s.append(Step("prune k_ns terms", "skip", f"k_ns = {c.k_ns:g} != 0: the k_ns terms are needed"))

    # -- averaging, inversion, outputs
    subject = "identified unit-cell tensors" if asm is not None else "closed-form tensors"
    if not scene.average.vrh:
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "[average] vrh = false"))
    elif asm is None and d.kind == "isotropic":
        s.append(Step("VRH rotation average (Section 4.2)", "skip", "isotropic density: the closed forms are "
                      "rotation invariant, so Voigt = Reuss = Hill = the tensor itself; not computed"))
    else:
        s.append(Step("VRH rotation average (Section 4.2)", "run", f"Voigt, Reuss, Hill of the {subject}: "
                      + ", ".join(wanted)))
    if not scene.invert.enabled:
        s.append(Step("invert to grain-pair constants (Section 4.3)", "skip", "[invert] enabled = false"))
    else:
        src = ("closed-form tensors" if asm is None else "Hill averages" if _invert_hill(scene)
               else "identified unit-cell tensors")
        s.append(Step("invert to grain-pair constants (Section 4.3)", "run",
                      f"least squares on the {src}, density = {scene.invert.density}: " + ", ".join(wanted)))
    s.append(Step("write outputs", "run", f"{', '.join(scene.output.formats)} into {scene.output.dir} "
                  "(each file via a temporary file + rename)"))
    return s


def format_plan(scene: Scene, steps: list[Step]) -> str:
    lines = [f"scene {scene.name} ({scene.path})"]
    w = max(len(st.name) for st in steps)
    for st in steps:
        t = "" if st.seconds is None else f"  [{st.seconds:.3f} s]"
        lines.append(f"  {st.status.upper():4}  {st.name:<{w}}  {st.reason}{t}")
    n_run = sum(st.status == "run" for st in steps)
    lines.append(f"{n_run} steps run, {len(steps) - n_run} skipped")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- run

def _closed_form_module(scene: Scene, module_path: Path | None):
    k = scene.density.kind
    if k == "isotropic":
        from grainmech.generated import closed_forms_2d as mod
    elif k in ("fourier", "measured"):
        from grainmech.generated import fourier_2d as mod
    else:
        mod = import_module_file(module_path)
    return mod


def _density_harmonics(scene: Scene) -> dict:
    """a2..b6 of the scene's own density (closed-form scenes: for the inversion's 'measured' design)."""
    d = scene.density
    if d.kind == "isotropic":
        return {k: 0.0 for k in HARMONIC_NAMES}
    if d.kind == "fourier":
        return {k: float(d.coefficients.get(k, 0.0)) for k in HARMONIC_NAMES}
    from grainmech.derive import density as dens

    a, b, _ = dens.parse_density(d.expr).harmonics_numeric(d.params or None, order=6)
    a0 = a[0] if d.normalize else 1.0
    return {f"{ab}{m}": float((a if ab == "a" else b)[m] / a0) for m in (2, 4, 6) for ab in ("a", "b")}


def _closed_forms(scene: Scene, mod, fabric) -> dict[str, np.ndarray]:
    """Eqs. (29)-(31) for the wanted tensors; A = A^g (+ A^u only when G != 0).

    Geometry: closed-form scenes use [fabric] ``l, N_p``; assembly scenes the measured fabric with
    ``l = 1``, ``N_p = l^2 N_p`` (C^M, C^m, A^u) and ``N_p = l^4 N_p`` (A^g), and for the measured
    density the harmonics weighted by ``|l|^2`` and ``|l|^4`` (``grainmech.runtime.continuum.invert``'s convention).
    """
    c, d = scene.contacts, scene.density
    extra = dict(d.coefficients) if d.kind == "fourier" else dict(d.params) if d.kind == "expression" else {}
    if scene.assembly is None:
        lC, nC, lA, nA = scene.fabric.l, scene.fabric.N_p, scene.fabric.l, scene.fabric.N_p
        kwC = kwA = extra
    else:
        lC, nC, lA, nA = 1.0, fabric.l2N_p, 1.0, fabric.l4N_p
        kwC, kwA = (dict(fabric.harmonics_l2), dict(fabric.harmonics_l4)) if d.kind == "measured" else (extra, extra)
    def kernel(name):
        # k_ns = 0: call the pruned kernel <name>_no_kns (no k_ns terms computed) where the module has it
        pruned = getattr(mod, f"{name}_no_kns", None) if c.k_ns == 0 else None
        if pruned is not None:
            return lambda kn, ks, kns, l, N_p, **kw: pruned(kn, ks, l, N_p, **kw)
        return getattr(mod, name)

    out = {}
    if "C_M" in scene.tensors.wanted:
        out["C_M"] = np.asarray(kernel("C_M")(c.k_n, c.k_s, c.k_ns, lC, nC, **kwC))
    if "C_m" in scene.tensors.wanted:
        out["C_m"] = np.asarray(kernel("C_m")(c.k_n, c.k_s, c.k_ns, lC, nC, **kwC))
    if "A" in scene.tensors.wanted:
        A = np.asarray(kernel("A_g")(c.k_n, c.k_s, c.k_ns, lA, nA, **kwA))
        if c.G != 0:
            A = A + np.asarray(mod.A_u(c.G, lC, nC, **kwC))
        out["A"] = A
    return out


def _build_assembly(a: AssemblyConfig):
    from grainmech.runtime import assembly as am

    if a.builder == "paper":
        return am.paper_assembly(a.name, tuple(a.repeat), a.diameter)
    if a.builder == "hexagonal":
        return am.hexagonal(a.nx, a.ny, a.diameter)
    if a.builder == "tridisperse":
        from grainmech.runtime.packing import tridisperse

        return tridisperse(a.n_grains, a.seed)
    return am.load(a.path)


class _Clock:
    """Runs the steps of a plan in order, timing each, reporting progress."""

    def __init__(self, steps: list[Step], progress):
        self.by_name = {st.name: st for st in steps}
        self.progress = progress

    def start(self, name: str) -> Step:
        st = self.by_name[name]
        if self.progress:
            self.progress(f"{st.name}: {st.reason}")
        st._t0 = time.perf_counter()
        return st

    def stop(self, st: Step, extra: float = 0.0) -> None:
        st.seconds = time.perf_counter() - st._t0 + extra
        del st._t0

    def find(self, prefix: str) -> Step | None:
        return next((st for n, st in self.by_name.items() if n.startswith(prefix)), None)


def run_scene(scene: Scene, progress=None) -> dict:
    """Execute :func:`plan` and write the outputs; returns the results (the JSON document).

    ``progress(message)`` (e.g. ``print`` to stderr) is called before each step that runs.
    """
    t_start = time.perf_counter()
    steps = plan(scene)
    clock = _Clock(steps, progress)
    wanted = scene.tensors.wanted
    result: dict = {"scene": scene.name, "description": scene.description, "file": str(scene.path),
                    "grainmech_version": grainmech_version(),
                    "units": {"lengths": "mm", "k_n, k_s, k_ns": "kN/mm", "G": "kN mm", "C_M": "GPa",
                              "C_m": "GPa", "A": "kN"},
                    "orders": {"C_M": "(11, 22, 12) acting on (e11, e22, 2 e12)", "C_m": "(11, 22, 12, 21)",
                               "A": "rows (ijk), columns (lmn): 111, 112, 121, 122, 211, 212, 221, 222"},
                    "contacts": asdict(scene.contacts), "density": _density_doc(scene)}

    module_path = None
    st = clock.by_name["derive density module"]
    if scene.density.kind == "expression":
        module_path = cached_module_path(scene)
        if st.status == "run":
            st = clock.start(st.name)
            module_path = derive_module(scene)
            clock.stop(st)
    mod = _closed_form_module(scene, module_path)
    result["density"]["module"] = str(module_path) if module_path else _module_label(scene)

    fabric = None
    ident = None
    if scene.assembly is not None:
        from grainmech.runtime.mechanics.contacts import find_contacts
        from grainmech.runtime.mechanics.identify import identify

        st = clock.start("build assembly")
        asm = _build_assembly(scene.assembly)
        clock.stop(st)
        st = clock.start("contacts and fabric")
        contacts = find_contacts(asm.centres, asm.radii, asm.cell)
        clock.stop(st)
        for t in wanted:
            clock.start(clock.find(f"experiment {t}").name)
        fac = clock.by_name.get("factorisation")
        c = scene.contacts
        t0 = time.perf_counter()
        ident = identify(asm, k_n=c.k_n, k_s=c.k_s, k_ns=c.k_ns, G=c.G, tensors=wanted, bc=scene.experiment.bc,
                         method=scene.experiment.method, solver=scene.experiment.solver, contacts=contacts)
        wall = time.perf_counter() - t0
        diag = ident.diagnostics
        for t in wanted:
            est = clock.find(f"experiment {t}")
            del est._t0
            est.seconds = float(diag["tensors"][t].get("solve_seconds", 0.0))
        if fac is not None:
            factors = [f for f in diag.get("factors", []) if f["n"]]
            fac.seconds = float(diag.get("factor_seconds", 0.0))
            fac.reason += (f"; executed: {len(factors)} factorisation(s) ("
                           + ", ".join(f"{f['solver']}, n = {f['n']}" for f in factors)
                           + f") for {len(wanted)} experiment(s)") if factors else "; executed: no free DOFs"
        rot = clock.by_name["rotational DOFs"]
        if bool(diag.get("rotations")) != (rot.status == "run"):  # never let the plan claim what did not happen
            rot.status = "run" if diag.get("rotations") else "skip"
            rot.reason += f"; identify reported rotations = {diag.get('rotations')}"
        fabric = ident.fabric
        result["assembly"] = {"config": _jsonable(asdict(scene.assembly)), "name": asm.name,
                              "n_grains": asm.n_grains, "area_mm2": asm.area,
                              "packing_fraction": asm.packing_fraction, "identify_seconds": wall}
        result["identified"] = {t: _matrix_doc(t, getattr(ident, t)) for t in wanted}
        result["identify_diagnostics"] = diag
        result["fabric"] = fabric.to_dict()
    else:
        result["fabric"] = {"l": scene.fabric.l, "N_p": scene.fabric.N_p, "l2N_p": scene.fabric.l2N_p,
                            "l4N_p": scene.fabric.l4N_p, "source": "[fabric]"}

    cf_steps = [clock.find(f"closed form {t}") for t in ("C_M", "C_m", "A^g", "A^u")]
    cf_steps = [x for x in cf_steps if x is not None and x.status == "run"]
    t0 = time.perf_counter()
    if progress:
        for x in cf_steps:
            progress(f"{x.name}: {x.reason}")
    closed = _closed_forms(scene, mod, fabric)
    dt = (time.perf_counter() - t0) / max(len(cf_steps), 1)
    for x in cf_steps:
        x.seconds = dt
    result["closed_form"] = {t: _matrix_doc(t, M) for t, M in closed.items()}

    primary = {t: getattr(ident, t) for t in wanted} if ident is not None else closed
    st = clock.by_name["VRH rotation average (Section 4.2)"]
    hill = None
    if st.status == "run":
        from grainmech.runtime.continuum.averaging import vrh

        st = clock.start(st.name)
        avg = {t: vrh(M, t) for t, M in primary.items()}
        clock.stop(st)
        hill = {t: a.hill for t, a in avg.items()}
        result["average"] = {t: {"voigt": _matrix_doc(t, a.voigt), "reuss": _matrix_doc(t, a.reuss),
                                 "hill": _matrix_doc(t, a.hill), "rank": a.rank, "note": a.note}
                             for t, a in avg.items()}
    st = clock.by_name["invert to grain-pair constants (Section 4.3)"]
    if st.status == "run":
        from grainmech.runtime.continuum import invert as inv

        st = clock.start(st.name)
        fab = fabric if fabric is not None else _closed_fabric(scene)
        source = hill if (ident is not None and _invert_hill(scene)) else primary
        res = inv.invert_all(source, fab, scene.invert.density)
        model = inv.model_tensors(res, fab)
        clock.stop(st)
        result["inversion"] = {t: dict(r.to_dict(), model=_matrix_doc(t, model[t])) for t, r in res.items()}
        result["inversion_source"] = ("hill" if source is hill else "identified" if ident is not None
                                      else "closed_form")

    st = clock.start("write outputs")
    result["seconds"] = time.perf_counter() - t_start
    result["plan"] = [asdict(x) for x in steps]
    texts = render_outputs(result, scene.output.formats)   # everything rendered before anything is written
    scene.output.dir.mkdir(parents=True, exist_ok=True)
    for fname, text in texts.items():
        write_atomic(scene.output.dir / fname, text)
    clock.stop(st)
    result["plan"] = [asdict(x) for x in steps]
    result["outputs"] = [str(scene.output.dir / f) for f in texts]
    return result


def _invert_hill(scene: Scene) -> bool:
    return scene.invert.source == "hill" or (scene.invert.source == "auto" and scene.average.vrh)


def _closed_fabric(scene: Scene):
    from grainmech.runtime.mechanics.contacts import Fabric

    f = scene.fabric
    h = _density_harmonics(scene)
    return Fabric(N_p=f.N_p, l2N_p=f.l2N_p, l4N_p=f.l4N_p, harmonics=h, harmonics_l2=h, harmonics_l4=h)


def _density_doc(scene: Scene) -> dict:
    d = scene.density
    out = {"kind": d.kind}
    if d.kind == "fourier":
        out["coefficients"] = dict(d.coefficients)
    if d.kind == "expression":
        out.update(expr=d.expr, params=dict(d.params), normalize=d.normalize)
    return out


def _labels(kind: str) -> tuple[tuple[str, ...], str]:
    from grainmech.derive import notation

    return {"C_M": (notation.LABELS_M, "GPa"), "C_m": (notation.LABELS_m, "GPa"), "A": (notation.LABELS_A, "kN")}[kind]


def _matrix_doc(kind: str, M) -> dict:
    labels, unit = _labels(kind)
    return {"matrix": np.asarray(M, dtype=float).tolist(), "labels": list(labels), "unit": unit}


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


# ----------------------------------------------------------------------------- outputs

def _tables(result: dict):
    """Rows (source, tensor, component, value, unit) of every matrix in the results."""
    rows = []

    def add(source, kind, doc):
        M = np.asarray(doc["matrix"])
        for i, a in enumerate(doc["labels"]):
            for j, b in enumerate(doc["labels"]):
                if j >= i:
                    comp = f"{kind}_{a}{b}" if kind == "A" else f"{kind}_{i + 1}{j + 1}"
                    rows.append((source, kind, comp, float(M[i, j]), doc["unit"]))

    for kind, doc in result.get("closed_form", {}).items():
        add("closed_form", kind, doc)
    for kind, doc in result.get("identified", {}).items():
        add("identified", kind, doc)
    for kind, avg in result.get("average", {}).items():
        for which in ("voigt", "reuss", "hill"):
            add(which, kind, avg[which])
    for kind, inv in result.get("inversion", {}).items():
        add("model", kind, inv["model"])
    return rows


def render_csv(result: dict) -> str:
    import csv
    import io

    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["source", "tensor", "component", "value", "unit"])
    for r in _tables(result):
        wr.writerow([r[0], r[1], r[2], repr(r[3]), r[4]])
    for kind, inv in result.get("inversion", {}).items():
        for name, v in inv["constants"].items():
            unit = "kN mm" if name == "G" else "kN/mm"
            wr.writerow(["inversion", kind, name, "" if v is None else repr(float(v)), unit])
    return buf.getvalue()


def _md_matrix(doc: dict) -> list[str]:
    labels = doc["labels"]
    lines = ["| | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for lab, row in zip(labels, doc["matrix"]):
        lines.append(f"| **{lab}** | " + " | ".join(f"{v:.6g}" for v in row) + " |")
    return lines


def render_markdown(result: dict) -> str:
    out = [f"# Scene {result['scene']}", ""]
    if result.get("description"):
        out += [result["description"], ""]
    c = result["contacts"]
    out += [f"- file: `{result['file']}`", f"- contacts: K_n = {c['k_n']:g}, K_s = {c['k_s']:g}, "
            f"K_ns = {c['k_ns']:g} kN/mm, G = {c['G']:g} kN mm",
            f"- density: {result['density']['kind']} ({result['density'].get('module', '')})",
            f"- fabric: l^2 N_p = {result['fabric']['l2N_p']:.6g}, l^4 N_p = {result['fabric']['l4N_p']:.6g}",
            f"- run time {result['seconds']:.3f} s; grainmech {result['grainmech_version']}", "",
            "Units: C in GPa, A in kN; orders of the conventions (C^M over (11, 22, 12) with strain "
            "(e11, e22, 2 e12); C^m over (11, 22, 12, 21); A rows (ijk), columns (lmn)).", ""]
    for title, key in (("Closed forms (eqs. 29-31)", "closed_form"), ("Identified (Section 3.2)", "identified")):
        for kind, doc in result.get(key, {}).items():
            out += [f"## {title}: {kind} [{doc['unit']}]", ""] + _md_matrix(doc) + [""]
    for kind, avg in result.get("average", {}).items():
        out += [f"## Hill average (Section 4.2): {kind} [{avg['hill']['unit']}]", ""] + _md_matrix(avg["hill"])
        out += ["", f"Voigt and Reuss in the JSON and CSV. {avg['note']}", ""]
    if result.get("inversion"):
        out += [f"## Grain-pair constants (Section 4.3), from the {result['inversion_source']} tensors", "",
                "| tensor | constants | rel. residual | cond | undetermined |", "|---|---|---|---|---|"]
        for kind, inv in result["inversion"].items():
            cs = ", ".join(f"{k} = {'n/a' if v is None else f'{v:.6g}'}" for k, v in inv["constants"].items())
            out.append(f"| {kind} | {cs} | {inv['rel_residual']:.2e} | {inv['cond']} | "
                       f"{', '.join(inv['undetermined']) or '-'} |")
        out.append("")
    out += ["## Plan as executed", "", "| step | status | reason | seconds |", "|---|---|---|---|"]
    for st in result["plan"]:
        sec = "" if st["seconds"] is None else f"{st['seconds']:.4f}"
        out.append(f"| {st['name']} | {st['status']} | {st['reason']} | {sec} |")
    return "\n".join(out) + "\n"


def render_outputs(result: dict, formats) -> dict[str, str]:
    """``{file name: text}`` of the requested formats (results.json, results.md, results.csv)."""
    texts = {}
    if "json" in formats:
        texts["results.json"] = json.dumps(_jsonable(result), indent=1, allow_nan=False) + "\n"
    if "md" in formats:
        texts["results.md"] = render_markdown(result)
    if "csv" in formats:
        texts["results.csv"] = render_csv(result)
    return texts


def _write_text(fh, text: str) -> None:
    """Write ``text`` in chunks (a seam for tests that simulate a failure mid-write)."""
    for i in range(0, len(text), 65536):
        fh.write(text[i:i + 65536])


def write_atomic(path: Path, text: str) -> None:
    """Write through a temporary file in the same folder, then ``os.replace`` (never half a file)."""
    from grainmech.atomic import atomic_write

    # _write_text is looked up at call time: tests replace it to simulate a failure mid-write
    atomic_write(path, lambda fh: _write_text(fh, text), "w", encoding="utf-8", newline="\n")
