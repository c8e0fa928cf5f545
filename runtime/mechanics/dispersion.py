"""Bloch dispersion of a periodic grain assembly: ``K(k) U = omega^2 M U`` with the contact model of Section 3.1.

Degrees of freedom and contact kinematics are those of :mod:`grainmech.runtime.mechanics.stiffness`
(``q_c = (delta.n, delta.s, theta)``, ``delta = (u_b - u_a) - (R_a w_a + R_b w_b) s``,
``theta = w_b - w_a``, eq. 19 for ``D_c``).  A Bloch wave ``u_g(x) = U_g exp(i k.x_g)`` over
every periodic image: factoring ``exp(i k.x_a)`` out of contact ``c`` leaves the phase
``exp(i k.l_c)`` on every entry of its ``b`` end, so

    B(k) = B_a + Phi(k) B_b,    Phi(k) = diag(exp(i k.l_c)) (each contact's three rows),
    K(k) = B(k)^H D B(k)                                     (Hermitian, eq. 23 at k = 0),

with ``B_a + B_b = B`` the kinematic matrix.  ``K(k)`` is assembled as this one sparse product
(no loop over contacts).  This is the gauge in which ``K(k)`` is analytic in ``k`` and a
uniform ``U`` is a long plane wave (:mod:`grainmech.runtime.mechanics.longwave` expands it).

Inertia (``M`` diagonal): a disk of radius ``R`` and thickness ``t = 1 mm`` (conventions) has
the mass ``m = rho pi R^2 t`` and the rotational inertia ``I = m R^2 / 2``.

Units.  Lengths mm, forces kN (conventions), so ``K`` is in kN/mm (translations), kN (coupling)
and kN mm (rotations).  The consistent mass unit is kN s^2/mm = 10^6 kg, so with
``rho`` in kg/m^3::

    m = rho * 1e-15 * pi R^2 t      [kN s^2/mm]      (1 kg/m^3 = 1e-15 kN s^2/mm^4)

and ``omega`` comes out in rad/s with no further factor.  Wave vectors are in 1/mm.

Rattlers (grains with fewer than 2 contacts) are removed exactly as in ``identify``
(:func:`grainmech.runtime.mechanics.experiments.build_system`), with their mass; when no contact
has ``K_s``, ``K_ns`` or ``G`` the rotations carry no stiffness and their DOFs are dropped.

Eigenproblem: with ``M^-1/2`` the problem is the standard Hermitian ``Kt = M^-1/2 K M^-1/2``.
Small cells (``n_dofs <= dense_limit``) use ``numpy.linalg.eigh``; large ones shift-invert
Arnoldi (``scipy.sparse.linalg.eigs``) with one complex factorisation of ``Kt - sigma I`` per
wave vector, ``sigma < 0`` just below the spectrum (``Kt`` is positive semi-definite, so
``Kt - sigma I`` is positive definite and needs no pivoting): SuperLU, or CHOLMOD's complex
supernodal Cholesky whose ordering and symbolic analysis are made once for all wave vectors
(the pattern of ``K(k)`` does not depend on ``k``).  ``method='subspace'``
(:mod:`grainmech.runtime.mechanics.bloch_subspace`) solves large cells by Rayleigh-Ritz on folded long
waves with one real factorisation for all wave vectors, an error estimate per wave vector and this
shift-invert path as fallback.  The eigensolvers are in :mod:`grainmech.runtime.mechanics.bloch_eigen`.

Spheres (3-D; docs/dispersion.md, "3-D: sphere assemblies").  Six DOFs per sphere and six rows
``q_c = (delta.n, delta.t1, delta.t2, theta.n, theta.t1, theta.t2)`` per contact
(:func:`grainmech.runtime.mechanics.stiffness.kinematic_matrix_3d`); the phase ``exp(i k.l_c)`` sits on
the six rows of the ``b`` end.  A sphere has ``m = rho 4/3 pi R^3`` and ``I = 2/5 m R^2`` on each
rotation; rattlers have fewer than 3 contacts; the acoustic branches are the three translations (six
when rotations are kept but no contact has ``K_s``: a uniform rotation is then free too).  Wave
vectors are [m, 3].  ``method='subspace'`` is refused: its folded long waves are the disks' two
translations per grain.  Everything that differs between disks and spheres is in the per-dimension
tables below.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.bloch_eigen import ShiftInvertFactor, dense_eigen, shift_invert
from grainmech.runtime.mechanics.contacts import Contacts, find_contacts
from grainmech.runtime.mechanics.stiffness import Q_PER_CONTACT, contact_stiffness, kinematic_ends_3d

#: Out-of-plane thickness of every disk, mm (conventions, "Units").
THICKNESS = 1.0
#: 1 kg/m^3 in the consistent mass-density unit kN s^2/mm^4 (kN s^2/mm = 1e6 kg, 1 m^3 = 1e9 mm^3).
KG_PER_M3 = 1e-15
#: Default grain density, kg/m^3 (quartz).
RHO_DEFAULT = 2650.0
#: Largest number of DOFs solved densely.
DENSE_LIMIT = 1500
#: mode vectors are kept by default while ``m * n_dofs`` entries (complex, 16 bytes each) stay at or below this
MODES_LIMIT = 2_000_000
#: Shift of the sparse solver: ``sigma = -SHIFT * mean(diag(Kt))``.
SHIFT = 1e-7
#: DOFs from which method='auto' takes the subspace path; None: never (docs/dispersion.md, "Performance":
#: it is accepted within its tolerance only on the tiled 1e5 cell, not measured on a packing of that size)
SUBSPACE_MIN_DOFS = None
#: the eigensolvers of :func:`dispersion` (its ``method``; the CLI's ``--method``, the scene's [dispersion] method)
METHODS = ("auto", "dense", "sparse", "subspace")
#: the grains of each dimension: what the wave vectors are and what a grain is
GRAINS = {2: "disks (2-D: u1, u2 and the rotation per grain)", 3: "spheres (3-D: u1, u2, u3, w1, w2, w3 per grain)"}


def grain_mass(rho_kg_m3: float, R: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """``(m, I)`` [kN s^2/mm, kN s^2 mm] of grains of radii ``R`` (mm): a disk of thickness ``THICKNESS``
    (``m = rho pi R^2 t``, ``I = m R^2/2``) or a sphere (``m = rho 4/3 pi R^3``, ``I = 2/5 m R^2`` about any
    axis through its centre)."""
    R = np.asarray(R, dtype=float)
    if dim == 2:
        m = rho_kg_m3 * KG_PER_M3 * np.pi * R**2 * THICKNESS
        return m, m * R**2 / 2.0
    m = rho_kg_m3 * KG_PER_M3 * 4.0 / 3.0 * np.pi * R**3
    return m, 2.0 / 5.0 * m * R**2


@dataclass(frozen=True)
class BlochSystem:
    """Everything the dispersion of one assembly needs, built once.

    Attributes
    ----------
    system : the load-bearing :class:`~grainmech.runtime.mechanics.experiments.System` (rattlers removed).
    B_a, B_b : [3 nc, nd] csr (spheres [6 nc, nd]), the kinematic matrix split by contact end
        (``B_a + B_b = B`` restricted to the active DOFs ``system.dofs``).
    l : [nc, dim] mm, branch vectors.
    mass : [nd] kN s^2/mm (translations) and kN s^2 mm (rotations), the diagonal of ``M``.
    kind : [nd] int, the DOF within its grain: 0 = u1, 1 = u2, 2 = w (disks); 0, 1, 2 = u1, u2, u3 and
        3, 4, 5 = w1, w2, w3 (spheres).  ``kind < dim`` are the translations.
    rho : grain density, kg/m^3.  volume : cell area x 1 mm (disks) or cell volume (spheres), mm^3.
    cell : [dim, dim] mm, the period (columns the cell vectors), or None (needed by method='subspace').

    :meth:`factor_cache` keeps one factorisation of the periodic ``K_ff`` per solver, so that the long waves,
    the Cosserat condensation and the periodic C^M of one system (:func:`.identify.periodic_C_M`) factor it once.
    """

    system: ex.System
    B_a: sp.csr_matrix
    B_b: sp.csr_matrix
    l: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    rho: float
    volume: float
    cell: np.ndarray | None = None
    _factor_caches: dict = field(default_factory=dict, repr=False, compare=False)

    def factor_cache(self, solver: str = "auto") -> ex.FactorCache:
        """The :class:`~grainmech.runtime.mechanics.experiments.FactorCache` of ``system`` for ``solver``, made
        on first use and kept (a factor is read only by its solves, so the users of one system can share it)."""
        if solver not in self._factor_caches:
            self._factor_caches[solver] = ex.FactorCache(self.system, solver)
        return self._factor_caches[solver]

    @property
    def n_dofs(self) -> int:
        return int(self.mass.shape[0])

    @property
    def dim(self) -> int:
        """2 (disks) or 3 (spheres)."""
        return int(self.l.shape[1])

    @property
    def rotation(self) -> np.ndarray:
        """[nd] bool: the rotation DOFs."""
        return self.kind >= self.dim

    @property
    def mean_density(self) -> float:
        """``rho_bar``: mass of the load-bearing grains per cell volume, kN s^2/mm^4 (x 1e15 for kg/m^3)."""
        return float(self.mass[self.kind == 0].sum() / self.volume)

    @property
    def n_acoustic(self) -> int:
        """Branches with ``omega -> 0`` as ``k -> 0``: the rigid modes of ``K(0)`` (the ``dim`` translations;
        the uniform rotations too, one for disks and three for spheres, when rotations are kept but no
        contact has ``K_s``)."""
        s = self.system
        extra = bool(s.rotations and not np.any(s.stiffness.k_s != 0))
        return self.dim + int(extra) * (1 if self.dim == 2 else 3)

    def K(self, k: np.ndarray) -> sp.csr_matrix:
        """``K(k) = B(k)^H D B(k)`` [nd, nd] complex Hermitian for one wave vector ``k`` [dim] (1/mm)."""
        phase = np.exp(1j * (self.l @ np.asarray(k, dtype=float)))
        Bk = self.B_a + sp.diags(np.repeat(phase, Q_PER_CONTACT[self.dim])) @ self.B_b
        return (Bk.conj().T @ (self.system.D @ Bk)).tocsr()


def split_kinematic_matrix(contacts: Contacts, radii: np.ndarray, n_grains: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(B_a, B_b)`` [3 nc, 3 ng]: the entries of the kinematic matrix (stiffness.kinematic_matrix) on the
    ``a`` end and on the ``b`` end of each contact, so that ``B_a + B_b = B``::

        3c   : -n.u_a          |  +n.u_b
        3c+1 : -s.u_a - R_a w_a |  +s.u_b - R_b w_b
        3c+2 : -w_a            |  +w_b
    """
    radii = np.asarray(radii, dtype=float)
    a = np.asarray(contacts.a, dtype=np.int64)
    b = np.asarray(contacts.b, dtype=np.int64)
    nc = a.shape[0]
    n, s = contacts.normal, contacts.tangent
    c3 = 3 * np.arange(nc, dtype=np.int64)
    rows = np.concatenate([c3, c3, c3 + 1, c3 + 1, c3 + 1, c3 + 2])
    shape = (3 * nc, 3 * n_grains)

    def end(g, sign):
        cols = np.concatenate([3 * g, 3 * g + 1, 3 * g, 3 * g + 1, 3 * g + 2, 3 * g + 2])
        vals = np.concatenate([sign * n[:, 0], sign * n[:, 1], sign * s[:, 0], sign * s[:, 1],
                               -radii[g], sign * np.ones(nc)])
        return sp.coo_matrix((vals, (rows, cols)), shape=shape).tocsr()

    return end(a, -1.0), end(b, 1.0)


#: Most wave vectors per direction or path segment (the scenes' ``[dispersion] n_k`` limit): one eigenproblem each,
#: and 1e4 samples resolve a branch far below plotting resolution; 1e5 on a 1e3-grain cell is hours.
MAX_N_K = 10_000
MAX_N_K_WHY = "one eigenproblem per wave vector; 1e4 resolve a branch far below plotting resolution"
#: Most wave vectors of one :func:`dispersion` call (ten directions or path segments at MAX_N_K).
MAX_WAVEVECTORS = 10 * MAX_N_K


def _check_rho(rho) -> float:
    from grainmech.runtime.bounds import number

    if isinstance(rho, (bool, np.bool_)):  # True is not a density (float(True) would be 1.0)
        raise ValueError(f"rho must be a grain density in kg/m^3, got {rho!r}")
    try:
        r = float(rho)   # a number written as text ("2650") is a number
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"rho must be a grain density in kg/m^3, got {rho!r}") from None
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"rho must be a positive finite grain density in kg/m^3, got {rho!r}")
    return number("rho", r, positive=True, unit=" kg/m^3")   # within the range of runtime/bounds.py


def bloch_system(assembly, *, k_n, k_s, k_ns=0.0, G=0.0, rho=RHO_DEFAULT,
                 contacts: Contacts | None = None, G_t=None) -> BlochSystem:
    """Build the :class:`BlochSystem` of a periodic assembly (contacts, rattlers removed, B_a, B_b, M).

    ``k_n, k_s, k_ns, G`` as in ``identify`` (eq. 19; scalars or one value per contact found); ``G_t``
    the twisting stiffness of spheres (kN mm, default ``G``; refused for disks); ``rho`` grain density
    in kg/m^3.  Disks and spheres alike (the dimension is the assembly's).  Raises ValueError for a
    non-positive density or an assembly without contacts (an assembly is always periodic: its cell is
    the period).
    """
    dim = int(getattr(assembly, "dim", 2))
    if dim not in GRAINS:
        raise ValueError(f"Bloch dispersion models disks (2-D) and spheres (3-D); "
                         f"{getattr(assembly, 'name', 'the assembly')!r} is {dim}-D")
    if dim == 2 and G_t is not None:
        raise ValueError(f"G_t (twisting stiffness about the normal) exists for spheres only; "
                         f"{getattr(assembly, 'name', 'the assembly')!r} is 2-D")
    rho = _check_rho(rho)
    if contacts is None:
        contacts = find_contacts(assembly.centres, assembly.radii, assembly.cell)
    if contacts.n_contacts == 0:
        raise ValueError(f"assembly {getattr(assembly, 'name', '')!r} has no contacts: no wave propagates")
    if dim == 2:
        stiff = contact_stiffness(contacts.n_contacts, k_n, k_s, k_ns, G)
        system = ex.build_system(assembly.centres, assembly.radii, assembly.area * THICKNESS, contacts, stiff)
        Ba, Bb = split_kinematic_matrix(system.contacts, system.radii, system.n_grains)
    else:
        stiff = contact_stiffness(contacts.n_contacts, k_n, k_s, k_ns, G, G_t=G_t, dim=3)
        system = ex.build_system(assembly.centres, assembly.radii, assembly.volume, contacts, stiff)
        Ba, Bb = kinematic_ends_3d(system.contacts, system.radii, system.n_grains)
    dofs = system.dofs
    grain, kind = np.divmod(dofs, 3 if dim == 2 else 6)
    m, inertia = grain_mass(rho, system.radii[grain], dim)
    mass = np.where(kind >= dim, inertia, m)
    return BlochSystem(system=system, B_a=Ba[:, dofs].tocsr(), B_b=Bb[:, dofs].tocsr(), l=system.contacts.l,
                       mass=mass, kind=kind, rho=rho, volume=system.volume,
                       cell=np.array(assembly.cell, dtype=float))


def micro_inertia(bs: BlochSystem) -> float:
    """``ell2`` [mm^2]: the micro-inertia per unit mass of the micromorphic continuum, from the grains.

    ``rho_bar ell2 = (1/V) sum_g m_g R_g^2 / 4``: the second moment ``int x'_j x'_k dm = m R^2/4 delta_jk``
    of each disk's own mass about its centre, so that ``1/2 rho_bar ell2 |psi_t|^2`` of a micro-rotation
    ``psi = w (e2 e1 - e1 e2)`` (``|psi|^2 = 2 w^2``) is the grains' rotational kinetic energy
    ``sum I w_t^2 / 2`` per volume with ``I = m R^2 / 2`` (derive/continuum.py, docs/dispersion.md).
    """
    s = bs.system
    if bs.dim != 2:
        raise ValueError(f"micro_inertia: the micromorphic continuum is 2-D only (a disk's micro-rotation); the "
                         f"assembly is {bs.dim}-D")
    alive = s.load_bearing
    m = bs.rho * KG_PER_M3 * np.pi * s.radii[alive] ** 2 * THICKNESS
    return float(np.sum(m * s.radii[alive] ** 2 / 4.0) / np.sum(m))


@dataclass(frozen=True)
class Dispersion:
    """Result of :func:`dispersion`.

    Attributes
    ----------
    wavevectors : [m, dim] 1/mm.
    omega : [m, nb] rad/s, ascending at each wave vector (branches sorted, crossings not tracked).
    shares : [m, nb, 3] kinetic-energy shares of each mode: longitudinal (translation along k),
        transverse (translation across k), rotational (``I |w|^2``); NaN for L, T at ``k = 0``.
    labels : [nb] 'acoustic' for the ``n_acoustic`` lowest sorted branches (those with
        ``omega -> 0`` as ``k -> 0``), 'optical' for the others.
    modes : [m, nd, nb] complex or None: ``U`` with ``U^H M U = 1`` over the active DOFs ``dofs``.
    dofs : [nd] int, the DOF index ``3 g + {0, 1, 2}`` (spheres ``6 g + {0 .. 5}``) of each mode row.
    diagnostics : method (dense / shift-invert), seconds, sizes, rho_bar.
    """

    wavevectors: np.ndarray
    omega: np.ndarray
    shares: np.ndarray
    labels: tuple[str, ...]
    modes: np.ndarray | None
    dofs: np.ndarray
    diagnostics: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"units": {"wavevectors": "1/mm", "omega": "rad/s"},
                "wavevectors": self.wavevectors.tolist(), "omega": self.omega.tolist(),
                "shares": shares_doc(self.shares),
                "labels": list(self.labels), "diagnostics": self.diagnostics}


#: Why a share is null in the JSON document (docs/conventions.md, "JSON"): the only legitimately absent share.
SHARES_NULL_REASON = ("at k = 0 a mode has no propagation direction, so its longitudinal and transverse shares are "
                      "undefined (null); the rotational share is defined")


def shares_doc(shares: np.ndarray) -> dict:
    """The shares as JSON: NaN (longitudinal and transverse at k = 0) written as null with its reason; any other
    non-finite share is an error."""
    vals = np.asarray(shares, dtype=float)
    absent = np.isnan(vals)
    allowed = np.zeros_like(absent)
    allowed[..., :2] = True
    # an infinite share is refused whether or not a NaN is present (an inf alone would reach the JSON writer)
    if np.any(absent & ~allowed) or np.any(np.isinf(vals)):
        from grainmech.errors import NonFiniteResultError

        raise NonFiniteResultError("dispersion shares hold non-finite values other than the undefined "
                                   "directions at k = 0")
    rows = [[None if np.isnan(x) else float(x) for x in row] for row in vals.reshape(-1, 3)]
    rows = [rows[i:i + vals.shape[1]] for i in range(0, len(rows), vals.shape[1])] if vals.ndim == 3 else rows
    doc = {"order": ["longitudinal", "transverse", "rotational"], "values": rows}
    if absent.any():
        doc["null"] = SHARES_NULL_REASON
    return doc


def check_wavevectors(wavevectors, dim: int = 2) -> np.ndarray:
    try:
        k = np.asarray(wavevectors, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"wavevectors must be a numeric array [m, {dim}] in 1/mm, got {wavevectors!r}") from None
    if k.ndim == 1 and k.shape == (dim,):
        k = k[None, :]
    if k.ndim == 2 and k.shape[0] >= 1 and k.shape[1] in GRAINS and k.shape[1] != dim:
        raise ValueError(f"wavevectors are {k.shape[1]}-D ([m, {k.shape[1]}]) but the assembly has {GRAINS[dim]}: "
                         f"give wave vectors [m, {dim}] in 1/mm")
    if k.ndim != 2 or k.shape[1] != dim or k.shape[0] < 1:
        raise ValueError(f"wavevectors must have shape [m, {dim}] (1/mm), got {list(k.shape)}")
    if k.shape[0] > MAX_WAVEVECTORS:
        raise ValueError(f"{k.shape[0]} wave vectors are more than the {MAX_WAVEVECTORS} of one dispersion call "
                         f"(one eigenproblem each)")
    if not np.all(np.isfinite(k)):
        raise ValueError("wavevectors must be finite")
    from grainmech.runtime.bounds import magnitudes

    magnitudes("wavevectors (1/mm)", k, "wave vector")
    return k


def mode_shares(bs: BlochSystem, U: np.ndarray, k: np.ndarray) -> np.ndarray:
    """[nb, 3] kinetic-energy shares (L, T, R) of the modes ``U`` [nd, nb] at wave vector ``k`` [dim]; the
    transverse share of spheres is that of both directions across ``k`` (``|u|^2 - |n.u|^2``)."""
    e = bs.mass[:, None] * np.abs(U) ** 2
    total = e.sum(axis=0)
    rot = e[bs.rotation].sum(axis=0)
    kk = float(np.linalg.norm(k))
    if kk == 0.0:
        return np.stack([np.full_like(total, np.nan), np.full_like(total, np.nan), rot / total], axis=1)
    n = k / kk
    u = [U[bs.kind == i] for i in range(bs.dim)]
    m = bs.mass[bs.kind == 0][:, None]
    long_ = (m * np.abs(sum(n[i] * u[i] for i in range(bs.dim))) ** 2).sum(axis=0)
    if bs.dim == 2:
        trans = (m * np.abs(-n[1] * u[0] + n[0] * u[1]) ** 2).sum(axis=0)
    else:
        trans = e[bs.kind < 3].sum(axis=0) - long_
    return np.stack([long_ / total, trans / total, rot / total], axis=1)


def dispersion(assembly, wavevectors, *, k_n, k_s, k_ns=0.0, G=0.0, rho=RHO_DEFAULT, n_branches=6,
               return_modes: bool | None = None, method: str = "auto", dense_limit: int = DENSE_LIMIT,
               bloch: BlochSystem | None = None, solver: str = "auto", tol: float | None = None,
               subspace_min_dofs: int | None = None, G_t=None) -> Dispersion:
    """The ``n_branches`` lowest branches ``omega(k)`` of a periodic assembly (Bloch waves, Section 3.1 model).

    Parameters
    ----------
    assembly : :class:`grainmech.runtime.assembly.Assembly` (its cell is the period), disks or spheres.
    wavevectors : [m, 2] wave vectors in 1/mm ([m, 3] for spheres).
    k_n, k_s, k_ns, G : grain-pair constants of eq. (19) (kN/mm; G in kN mm), as in ``identify``.
    G_t : spheres only, the twisting stiffness about the normal (kN mm, default ``G``).
    rho : grain density in kg/m^3 (default 2650).
    n_branches : number of branches (at most the number of active DOFs).
    return_modes : keep the mode vectors (default: only when ``m * n_dofs <= 2e6``).
    method : 'auto' (dense up to ``dense_limit`` DOFs, else 'sparse'; 'subspace' from ``subspace_min_dofs``
        DOFs when that is given and the cell has exactly two acoustic branches), 'dense', 'sparse' (shift-invert, one
        complex factorisation per wave vector) or 'subspace' (Rayleigh-Ritz on folded long waves with one
        real factorisation for all wave vectors, :mod:`grainmech.runtime.mechanics.bloch_subspace`, disks only; a wave
        vector whose error estimate exceeds ``tol`` is solved by shift-invert; ``diagnostics['paths']``
        says which path each wave vector took).
    tol : accepted estimate of the relative error of omega of method 'subspace' (default ``SUBSPACE_TOL``).
    subspace_min_dofs : DOFs from which 'auto' chooses 'subspace' (default ``SUBSPACE_MIN_DOFS``, None: never).
    bloch : a prebuilt :func:`bloch_system` (then ``assembly`` and the constants are not used).
    solver : factorisation of the sparse path: 'splu' (SuperLU, one full complex factorisation per wave
        vector), 'cholmod' (CHOLMOD complex Cholesky, ordering and symbolic analysis made once for every
        wave vector; needs scikit-sparse) or 'auto' (cholmod when importable).

    Returns
    -------
    Dispersion
        ``omega`` [m, n_branches] rad/s ascending, mode shares and labels, and the modes.
    """
    t0 = time.perf_counter()
    dim = bloch.dim if bloch is not None else int(getattr(assembly, "dim", 2))
    k = check_wavevectors(wavevectors, dim if dim in GRAINS else 2)
    if isinstance(n_branches, bool) or int(n_branches) != n_branches or n_branches < 1:
        raise ValueError(f"n_branches must be a positive integer, got {n_branches!r}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected {', '.join(repr(m) for m in METHODS[:-1])} or "
                         f"{METHODS[-1]!r}")
    from grainmech.runtime.mechanics import bloch_subspace as bsub

    tol = bsub.SUBSPACE_TOL if tol is None else tol
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite relative error of omega, got {tol!r}")
    min_dofs = SUBSPACE_MIN_DOFS if subspace_min_dofs is None else subspace_min_dofs
    if method == "subspace" and dim == 3:
        raise ValueError("method='subspace' is for disks (2-D): its folded long waves and their zone reduction are "
                         "built on the disks' two translations and one rotation per grain; for spheres use "
                         "method='dense', 'sparse' or 'auto'")
    bs = bloch if bloch is not None else bloch_system(assembly, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=rho, G_t=G_t)
    nd = bs.n_dofs
    nb = int(n_branches)
    if nb > nd:
        raise ValueError(f"n_branches = {nb} exceeds the {nd} degrees of freedom of the load-bearing assembly")
    use_dense = method == "dense" or (method == "auto" and nd <= dense_limit)
    use_subspace = method == "subspace" or (method == "auto" and not use_dense and min_dofs is not None
                                            and nd >= min_dofs and bs.dim == 2 and bs.n_acoustic == 2
                                            and bs.cell is not None)
    factor = None if use_dense else ShiftInvertFactor(solver)
    # ARPACK (eigs) needs nb + 1 < ncv <= n - 1 (``shift_invert``), so at most nd - 3 branches
    if not use_dense and nb >= nd - 2:
        raise ValueError(f"n_branches = {nb} needs the dense solver for {nd} DOFs (method='dense')")
    if return_modes is None:
        return_modes = k.shape[0] * nd <= MODES_LIMIT
    s = 1.0 / np.sqrt(bs.mass)
    Sm = sp.diags(s)
    lam = np.empty((k.shape[0], nb))
    shares = np.empty((k.shape[0], nb, 3))
    modes = np.empty((k.shape[0], nd, nb), dtype=complex) if return_modes else None
    sigma = None
    fw = bsub.FoldedWaves(bs, solver=solver) if use_subspace else None
    paths, estimates, n_G, stages = [], [], [], []
    for i, kv in enumerate(k):
        if fw is not None:
            G0, k_r = bsub.reduce_to_zone(kv, fw.b)
            w, Ur, est, info = fw.solve(k_r, nb, tol=tol)
            err = float(np.max(est)) / 2.0
            stages.append(info["stages"])
            if np.all(np.isfinite(w)) and err <= tol:
                lam[i] = w
                # U(k) = D_G0^H U(k_r), U^H M U = 1: a phase per grain, which leaves the shares unchanged
                # (|u|^2 per DOF and |n.u| per grain), so it is applied only to the modes that are kept
                shares[i] = mode_shares(bs, Ur, kv)
                if modes is not None:
                    modes[i] = np.exp(-1j * (fw.pos @ G0))[:, None] * Ur
                paths.append("subspace")
                estimates.append(err)
                n_G.append(info["n_G"])
                continue
            paths.append("shift-invert (estimate %.1e > tol)" % err)
            estimates.append(None)
            n_G.append(info["n_G"])
        Kt = (Sm @ bs.K(kv) @ Sm).tocsr()
        if use_dense:
            w, V = dense_eigen(Kt, nb)
        else:
            if sigma is None:
                sigma = -SHIFT * float(np.mean(Kt.diagonal().real))
            w, V = shift_invert(Kt, nb, sigma, factor)
        U = s[:, None] * V      # U^H M U = V^H V = 1
        lam[i] = w
        shares[i] = mode_shares(bs, U, kv)
        if modes is not None:
            modes[i] = U
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    from grainmech.runtime.bounds import describe, finite_result

    finite_result("dispersion omega^2", lam, describe(
        assembly=getattr(assembly, "name", None), k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=bs.rho,
        wavevectors=k, **({} if G_t is None else {"G_t": G_t})))
    # omega^2 >= 0 (K PSD): round-off negatives of the zero modes at k = 0 are clipped, larger ones are errors
    if np.any(lam < -1e-9 * scale):
        raise FloatingPointError(f"negative omega^2 = {lam.min():.3e} (relative {lam.min() / scale:.2e}): "
                                 "the stiffness matrix is not positive semi-definite")
    omega = np.sqrt(np.clip(lam, 0.0, None))
    na = min(bs.n_acoustic, nb)
    labels = tuple(["acoustic"] * na + ["optical"] * (nb - na))
    diag = {"assembly": getattr(assembly, "name", "assembly") if assembly is not None else "assembly",
            "n_grains": int(bs.system.n_grains), "n_rattlers": int(bs.system.rattlers.size),
            "n_contacts": int(bs.system.contacts.n_contacts), "n_dofs": nd, "rotations": bool(bs.system.rotations),
            **({} if bs.dim == 2 else {"dim": 3}),
            "method": "dense (numpy.linalg.eigh)" if use_dense else (
                "subspace: Rayleigh-Ritz on folded long waves, one real factorisation, shift-invert fallback"
                if use_subspace else
                "shift-invert Arnoldi, one complex SuperLU per k" if factor.solver == "splu" else
                "shift-invert Arnoldi, CHOLMOD complex Cholesky per k (one symbolic analysis)"),
            "solver": None if use_dense else factor.solver,
            "symbolic_analyses": None if factor is None or factor.solver == "splu" else factor.n_analyses,
            "sigma": sigma, "rho": bs.rho, "rho_bar_kg_m3": bs.mean_density / KG_PER_M3,
            "n_acoustic": int(bs.n_acoustic), "seconds": time.perf_counter() - t0}
    if fw is not None:
        diag.update({"paths": paths, "omega_error_estimate": estimates, "n_G": n_G, "stages": stages,
                     "tol": float(tol),
                     "n_subspace": paths.count("subspace"), "setup_seconds": fw.setup_seconds,
                     "setup_real_solves": fw.n_setup_solves, "margin": fw.margin})
    return Dispersion(wavevectors=k, omega=omega, shares=shares, labels=labels, modes=modes,
                      dofs=bs.system.dofs.copy(), diagnostics=diag)


def path(points, n_per_segment: int, dim: int = 2) -> np.ndarray:
    """Wave vectors [m, dim] along the polyline through ``points`` [p, dim] (1/mm; ``dim = 3`` for spheres),
    ``n_per_segment`` per segment, the last point included."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != dim or p.shape[0] < 2:
        raise ValueError(f"a path needs at least two points [p, {dim}], got shape {list(p.shape)}")
    from grainmech.runtime.bounds import count

    count("n_per_segment", n_per_segment, 1, MAX_N_K, MAX_N_K_WHY)
    t = np.arange(n_per_segment) / n_per_segment
    segs = [p[i] + t[:, None] * (p[i + 1] - p[i]) for i in range(p.shape[0] - 1)]
    return np.concatenate(segs + [p[-1:]], axis=0)


def direction(angle_deg: float, k_max: float, n: int, k_min: float = 0.0) -> np.ndarray:
    """``n`` wave vectors [n, 2] along the direction ``angle_deg`` (degrees from x1), ``|k|`` from k_min to k_max (1/mm)."""
    if not (np.isfinite(angle_deg) and np.isfinite(k_max) and k_max > k_min >= 0):
        raise ValueError(f"direction needs finite angle and 0 <= k_min < k_max, got angle={angle_deg!r}, "
                         f"k_min={k_min!r}, k_max={k_max!r}")
    from grainmech.runtime.bounds import count

    count("n", n, 1, MAX_N_K, MAX_N_K_WHY)
    t = np.deg2rad(angle_deg)
    mag = np.linspace(k_min, k_max, int(n))
    return mag[:, None] * np.array([np.cos(t), np.sin(t)])[None, :]


def direction_3d(vector, k_max: float, n: int, k_min: float = 0.0) -> np.ndarray:
    """``n`` wave vectors [n, 3] along the direction of ``vector`` [3] (any nonzero length, e.g. ``(1, 1, 0)``),
    ``|k|`` from k_min to k_max (1/mm)."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.any(v != 0):
        raise ValueError(f"a 3-D direction is a finite nonzero vector of three components, got {vector!r}")
    if not (np.isfinite(k_max) and np.isfinite(k_min) and k_max > k_min >= 0):
        raise ValueError(f"direction needs 0 <= k_min < k_max, got k_min={k_min!r}, k_max={k_max!r}")
    from grainmech.runtime.bounds import count

    count("n", n, 1, MAX_N_K, MAX_N_K_WHY)
    mag = np.linspace(k_min, k_max, int(n))
    return mag[:, None] * (v / np.linalg.norm(v))[None, :]
