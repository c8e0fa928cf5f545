"""The schema of a scene file: one frozen dataclass per section, each field documented.

The sections and their keys are described with a full example in ``docs/scenes.md``; the
validation that builds these objects from TOML is :mod:`grainmech.runtime.scenes.validate`.
Units (conventions): mm, kN; ``k`` in kN/mm, ``G`` in kN mm, ``C`` in GPa, ``A`` in kN.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from grainmech.derive import notation

# ----------------------------------------------------------------------------- schema

TENSORS = notation.TENSORS
DENSITY_KINDS = ("isotropic", "fourier", "expression", "measured")
BCS = ("paper", "periodic", "affine")
METHODS = ("condensation", "energy")
FORMATS = ("json", "md", "csv")
INVERT_DENSITIES = ("isotropic", "measured")
INVERT_SOURCES = ("auto", "unit_cell", "hill")
#: xi of a Fourier scene is checked for negativity on this many equally spaced angles
#: (a trigonometric polynomial of degree 6: its minimum is found to ~1e-7 relative)
NONNEG_SAMPLES = 4096
#: Assembly builders of [assembly] builder: (module, function).  Their keys are the function's
#: own parameters (``inspect.signature``), passed through unchanged, so a new builder option is a
#: scene key without a change here; ``file`` takes ``path`` (resolved against the scene's folder).
BUILDERS: dict[str, tuple[str, str]] = {
    "paper": ("grainmech.runtime.assembly", "paper_assembly"),
    "hexagonal": ("grainmech.runtime.assembly", "hexagonal"),
    "tridisperse": ("grainmech.runtime.packing", "tridisperse"),
    "file": ("grainmech.runtime.assembly", "load"),
    "crystal": ("grainmech.runtime.assembly.lattices", "cubic_crystal"),
    "spheres": ("grainmech.runtime.packing", "spheres"),
}
#: Builders that draw their assembly from ``seed`` (the seeds an ``[ensemble]`` sweeps): the jammed packings.
SEEDED_BUILDERS = ("tridisperse", "spheres")
#: Builders whose assemblies are of spheres (3-D); a ``file`` is 3-D when its centres are [n, 3].
SPHERE_BUILDERS = ("crystal", "spheres")
#: Lattices of builder "crystal" (``kind``): sphere crystals, 3-D (``runtime/assembly/lattices.py``).
CRYSTALS = ("sc", "bcc", "fcc")
#: Density kinds of a 3-D (sphere) assembly scene: the 2-D Fourier and expression forms are in t.
DENSITY_KINDS_3D = ("isotropic", "measured")
#: Deepest nesting of tables and arrays a scene needs ([density] params = {...}: 2); deeper is refused.
MAX_NESTING = 4


def harmonic_names() -> tuple[str, ...]:
    """The Fourier harmonics a scene may give, in order: the keyword-only arguments of the committed
    ``generated/fourier_2d.py`` (printed from ``grainmech.derive.average.HARMONIC_SYMBOLS``), read from
    its signature so the names exist once (numpy only; sympy is not imported)."""
    import inspect

    from grainmech.generated import fourier_2d

    return tuple(n for n, p in inspect.signature(fourier_2d.C_M).parameters.items() if p.kind is p.KEYWORD_ONLY)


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

    builder: a key of :data:`BUILDERS`: "paper" (A, B, C of Section 4.1), "hexagonal",
        "tridisperse" (Section 4.2; every option of ``grainmech.runtime.packing.tridisperse``,
        e.g. ``overlap``), "file", "crystal" (spheres: ``kind`` one of :data:`CRYSTALS`, ``nx, ny, nz``
        conventional cubic cells, ``diameter``; ``grainmech.runtime.assembly.lattices.cubic_crystal``),
        "spheres" (jammed tridisperse spheres in a cubic cell, ``grainmech.runtime.packing.spheres``: ``n_grains``
        >= 64, ``seed``, ``overlap`` and every other option of that function; the 3-D ``tridisperse``).

    options: the keyword arguments of the builder (validated against its signature).

    path: .npz/.json assembly file of builder "file" (resolved, absolute).

    n_grains: grains the builder will make (from the options or the file's declared shapes),
        checked against the size limits before anything is built.

    dim: 2 (disks) or 3 (spheres: builder "crystal" or "spheres", or a file whose centres are [n, 3]).
    """

    builder: str
    options: dict = field(default_factory=dict)
    path: Path | None = None
    n_grains: int = 0
    dim: int = 2


@dataclass(frozen=True)
class ContactsConfig:
    """[contacts]: grain-pair constants of eqs. (19), (33): k_n, k_s, k_ns in kN/mm, G in kN mm.

    Required: ``K_n > 0``, ``K_s >= 0``, ``G >= 0`` and ``K_n K_s >= K_ns^2`` (the 2x2 matrix
    of eq. 33 positive semi-definite).  Spheres (a 3-D assembly; conventions "Three dimensions"):
    ``k_ns`` must be 0 (a tangent-plane isotropic contact has none) and ``G_t`` (kN mm, >= 0) is the
    twisting stiffness about ``n``, default ``G``; ``G_t`` is refused with disks.
    """

    k_n: float
    k_s: float
    k_ns: float = 0.0
    G: float = 0.0
    G_t: float | None = None


@dataclass(frozen=True)
class FabricConfig:
    """[fabric]: the geometry of a closed-form-only scene, ``l`` (mm) and ``N_p`` (1/mm^2).

    Either ``l`` and ``N_p``, or the two moments ``l2N_p = l^2 N_p`` and ``l4N_p = l^4 N_p``
    (then l = sqrt(l4N_p / l2N_p), N_p = l2N_p^2 / l4N_p).  Assembly scenes measure it instead.
    """

    l: float
    N_p: float

    #: keys accepted instead of ``l`` and ``N_p``
    MOMENT_KEYS = ("l2N_p", "l4N_p")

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
class DispersionConfig:
    """[dispersion]: Bloch waves of the assembly (``grainmech.runtime.mechanics.dispersion``, docs/dispersion.md).

    enabled: run it (the section present means true unless it says ``enabled = false``).

    directions: wave directions, disks in degrees from x1 (floats), spheres as vectors of three numbers (tuples of
        any nonzero length; default the three axes).  k_max: largest ``|k|`` in 1/mm (0: along each direction the
        boundary of the cell's first Brillouin zone).  n_k: wave vectors per direction, from ``k = 0``.

    branches: lowest branches computed.  rho: grain density in kg/m^3.

    long_wave: also the exact ``c k^2 + d k^4`` of the acoustic branches along each direction
        (``grainmech.runtime.mechanics.longwave``; spheres: the longitudinal branch by its polarisation and the mean
        of the transverse pair, ``grainmech.runtime.mechanics.longwave_labels``).

    method: eigensolver of the branches, one of ``DISPERSION_METHODS`` (``dispersion(..., method=)``):
        auto, dense, sparse (shift-invert) or subspace (folded long waves, for large cells).

    models: continua set beside the branches along ``directions`` (``wave_models.study``: each model's
        ``stable`` and its 1 % and 5 % validity ranges, the acoustic branches followed by their modes); empty:
        none, and the plan has no step for them.
    """

    enabled: bool = False
    directions: tuple = (0.0, 90.0)
    k_max: float = 0.0
    n_k: int = 32
    branches: int = 6
    rho: float = 2650.0
    long_wave: bool = True
    method: str = "auto"
    models: tuple[str, ...] = ()


#: default [dispersion] directions of a sphere scene: the three axes (disks: 0 and 90 degrees, the two axes)
SPHERE_DIRECTIONS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
#: the methods of ``grainmech.runtime.mechanics.dispersion.dispersion`` (its METHODS; a test keeps them equal)
DISPERSION_METHODS = ("auto", "dense", "sparse", "subspace")
#: Most wave vectors of one [dispersion] direction (each costs one eigenproblem).
MAX_N_K = 10_000


@dataclass(frozen=True)
class OutputConfig:
    """[output]: where and what to write.

    dir: output folder (resolved, absolute).  A relative ``dir`` is relative to the scene
        file's folder and may not leave it (unless ``--out`` or ``--allow-outside``), except for
        scenes shipped inside the grainmech package (``runtime/scenes/examples``), whose outputs go
        under the current working directory, never into the installed package.  Default ``out/<scene>``.

    formats: subset of ["json", "md", "csv"].

    cache_dir: the density cache, the harmonics of expression densities as JSON (default
        $GRAINMECH_CACHE or ~/.cache/grainmech); a scene's own ``cache_dir`` is relative to its
        folder and may not leave it either.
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
    dispersion: DispersionConfig = DispersionConfig()
    #: why this scene cannot run here although it is valid (memory, a missing solver); run_scene
    #: raises RefusedError with them before any work, ``--plan`` prints them as REFUSED
    refusals: tuple[str, ...] = ()

    @property
    def closed_form_only(self) -> bool:
        return self.assembly is None

    @property
    def dim(self) -> int:
        """3 for a sphere assembly, else 2 (closed-form-only scenes are 2-D)."""
        return 2 if self.assembly is None else self.assembly.dim


#: [section] -> its dataclass; the keys of a section are the dataclass's fields.
SECTIONS = {"density": DensityConfig, "assembly": AssemblyConfig, "contacts": ContactsConfig,
            "fabric": FabricConfig, "tensors": TensorsConfig, "experiment": ExperimentConfig,
            "average": AverageConfig, "invert": InvertConfig, "dispersion": DispersionConfig,
            "output": OutputConfig}
#: Top-level keys of a scene file.
TOP_KEYS = ("name", "description")


def section_keys(section: str) -> tuple[str, ...]:
    """The keys of ``[section]``: the fields of its dataclass (and [fabric]'s moment keys)."""
    cls = SECTIONS[section]
    if section == "assembly":
        return ("builder",)  # + the builder's own parameters, see _assembly
    keys = tuple(f.name for f in fields(cls))
    return keys + (FabricConfig.MOMENT_KEYS if section == "fabric" else ())


@dataclass
class Step:
    """One step of a plan: ``status`` is "run", "skip" or "refused"; ``reason`` says why; ``seconds`` once run."""

    name: str
    status: str
    reason: str
    seconds: float | None = None
