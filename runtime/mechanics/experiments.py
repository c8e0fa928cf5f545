"""The identification experiments of Section 3.2 (eqs. 25-27) as one linear problem, and its solution.

Every experiment has ``nL`` load parameters ``lambda`` and imposes, per contact,

    q = B u + T lambda,

where ``B`` is the kinematic matrix of :mod:`grainmech.runtime.mechanics.stiffness` (q_c =
(delta.n, delta.s, theta)).  Some DOFs are prescribed, ``u_p = P lambda``; the
others (``f``) are free and relax.  The energy per unit volume (thickness 1 mm)

    W(lambda) = min_{u_f} 1/(2V) q.D.q = 1/2 lambda.M.lambda

defines the tensor ``M`` (the conventions' ``W = 1/2 e.C.e``).  By static
condensation (the Schur complement)

    Q = B_p P + T,   X = B_f^T D Q,   K_ff = B_f^T D B_f,
    M = (1/V) [Q^T D Q - X^T K_ff^{-1} X],

with ``K_ff`` factored once and solved for all ``nL`` right-hand sides at once.

Load parameters (``lambda``) and the per-contact imposed deformation ``T``:

* ``C_M``: ``lambda = (e11, e22, 2 e12)``, ``delta = e.l`` (the affine part of
  ``u = e.x + u~``; ``u`` below is the fluctuation ``u~``), nothing on theta.
* ``C_m``: ``lambda = (g11, g22, g12, g21)``, ``delta = gamma.l`` (eq. 4).
* ``A``: ``lambda = psi_ijk`` in the order 111..222, ``delta_i = psi_ijk J_jk``
  with ``J = l l / 2`` (eq. 4) and ``theta = e_3jk psi_kj,p l_p =
  (psi_21p - psi_12p) l_p`` (eq. 5 with ``phi_i,jk = psi_ij,k``; the same sign
  as eq. 11's ``e_jil``).  In the ``affine`` and ``paper`` modes and whenever
  ``G = 0`` the sign of theta does not change any energy.

``M`` is then directly the matrix of the conventions: C^M 3x3, C^m 4x4, A 8x8.

Boundary modes (``docs/experiments.md`` has the full discussion):

* ``affine``: every DOF prescribed to ``u~ = 0, w = 0``, ``T`` as above: the
  Voigt bound, equal to eqs. (29)-(31) with the measured fabric.
* ``periodic``: ``T`` as above, every DOF free (periodic fluctuations and
  rotations) except one grain's ``u1, u2`` (the rigid-translation null space;
  and its ``w`` as well when ``K_s = 0`` everywhere, where a uniform rotation
  is a null mode).  ``M = C_aff - Xi^T H^+ Xi``, the relaxed homogenisation.
  For ``C_m`` and ``A`` this is the per-contact imposed deformation of eq. (4)
  with the periodic fluctuations relaxed.
* ``paper``: boundary grains (the assembly's own ``boundary`` mask, else the
  grains with a contact crossing the cell edge), their immediate neighbours
  (non-boundary grains in contact with a boundary grain), the rest free.
  C^M (eq. 25): ``T = e.l``, boundary grains and neighbours ``u~ = 0, w = 0``.
  C^m (eq. 26): ``T = 0``, boundary grains fixed, each neighbour
  ``u = gamma.l0, w = 0``.  A (eq. 27): ``T = 0``, boundary fixed,
  neighbours ``u_i = psi_ijk J0_jk``, ``J0 = l0 l0 / 2``.  ``l0`` is the
  neighbour's anchor branch vector: ``assembly.anchor_branch`` where given,
  else :func:`anchor_branches` (the branch from the adjacent boundary grain
  with the shortest branch, ties by the smallest angle in [0, 2 pi)).
  All three experiments share one DOF partition (boundary + neighbours
  prescribed), so one factor serves them all.

Load-bearing set: rattlers (grains with fewer than 2 contacts, removed
iteratively) are removed before solving; when ``K_s = K_ns = G = 0`` on every
contact no energy depends on a rotation and the ``w`` DOFs are dropped.  A
remaining singular ``K_ff`` (a floppy mode) raises :class:`FloppyModeError`.

Spheres (3-D; conventions "3-D discrete model"): the same experiments with the
dimension taken from the contacts.  Six DOFs per sphere, ``q_c`` of six rows
(``stiffness.kinematic_matrix_3d``); ``C_M``: ``lambda = (e11, e22, e33, 2 e23,
2 e13, 2 e12)``; ``C_m``: the 9 ``gamma_ij`` in the order ``11, 22, 33, 23, 13,
12, 32, 31, 21``; ``A``: the 27 ``psi_ijk`` in the order 111..333 with ``delta_i =
psi_ijk J_jk`` and ``theta_i = e_ijk psi_kj,p l_p`` (the 2-D rule is its third
component).  Rattlers: fewer than 3 contacts (:data:`RATTLER_MIN_CONTACTS`: a
sphere with two contacts turns about their chord against tangential stiffness
alone; three distinct points of a sphere are never collinear, so three contacts
hold it).  Periodic pin: one sphere's ``u1, u2, u3`` (and ``w1, w2, w3`` when
``K_s = 0`` everywhere).  Paper mode: anchors ``l0`` as in 2-D, the tie of equal
lengths broken by the smallest polar angle, then the smallest azimuth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from grainmech.derive import notation, notation_3d
from grainmech.runtime.assembly.core import Grains
from grainmech.runtime.mechanics.contacts import Contacts, rattlers
from grainmech.runtime.mechanics.factor import (  # noqa: F401  (re-exported: the backend lived here)
    PIVOT_TOL, RESIDUAL_TOL, SOLVERS, Factor, FactorCache, FloppyModeError, SuperLULimitError, cholmod_available)
from grainmech.runtime.mechanics.loads import (  # noqa: F401  (re-exported: the load parameters lived here)
    ORIENTATIONS, imposed_delta, imposed_delta_3d, imposed_q, orientation_sign)
from grainmech.runtime.mechanics.stiffness import (ContactStiffness, dofs_per_grain, kinematic_matrix,
                                                  stiffness_block_matrix, stiffness_matrix)

TENSORS = notation.TENSORS
BOUNDARY_MODES = ("paper", "periodic", "affine")
ANCHOR_RULES = ("shortest", "longest")
#: load parameters per experiment: the order of the tensor's matrix form (disks)
N_LOAD = {t: notation.MATRIX_SHAPES[t][0] for t in TENSORS}
#: the same per dimension: {2: N_LOAD, 3: {C_M: 6, C_m: 9, A: 27}}
N_LOAD_BY_DIM = {2: N_LOAD, 3: {t: notation_3d.MATRIX_SHAPES[t][0] for t in TENSORS}}
#: fewer contacts than this make a grain a rattler (module docstring): disks 2, spheres 3
RATTLER_MIN_CONTACTS = {2: 2, 3: 3}
#: relative tolerance for equal branch lengths in the anchor rule
LENGTH_TOL = 1e-9


# ---- load-bearing set ------------------------------------------------------------------------------

def find_rattlers(contacts: Contacts, n_grains: int, min_contacts: int = 2) -> np.ndarray:
    """Indices [k] of the rattlers, sorted: :func:`grainmech.runtime.mechanics.contacts.rattlers`."""
    return np.flatnonzero(rattlers(contacts, n_grains, min_contacts=min_contacts)).astype(np.int64)


def subset_contacts(contacts: Contacts, keep: np.ndarray) -> Contacts:
    """The contacts selected by ``keep`` ([nc] bool)."""
    return Contacts(a=contacts.a[keep], b=contacts.b[keep], shift=contacts.shift[keep], l=contacts.l[keep])


@dataclass(frozen=True)
class System(Grains):
    """The load-bearing part of an assembly, ready for the experiments.

    Grain numbering is the assembly's own; rattlers keep their index but own no
    active DOF and no contact.

    Attributes
    ----------
    contacts : load-bearing contacts (neither end a rattler), nc of them.
    stiffness : their constants of eq. (19).
    centres : [ng, dim] mm; radii : [ng] mm; volume : cell area x 1 mm (mm^3), or the cell volume (3-D).
    rattlers : [k] int, grain indices removed.
    rotations : bool, whether the ``w`` DOFs are kept (False when no contact has K_s, K_ns or G).
    dofs : [nd] int, the active DOFs (indices into the 3 ng DOF vector, ``3 g + {0, 1, 2}``;
        spheres: the 6 ng vector, ``6 g + {0, .., 5}``).
    B : [3 nc, 3 ng] csr, D : [3 nc, 3 nc] csr, S : [3 ng, 3 ng] csr (eq. 23); spheres 6 for 3.
    """

    contacts: Contacts
    stiffness: ContactStiffness
    centres: np.ndarray
    radii: np.ndarray
    volume: float
    rattlers: np.ndarray
    rotations: bool
    dofs: np.ndarray
    B: sp.csr_matrix
    D: sp.csr_matrix
    S: sp.csr_matrix
    boundary_mask: np.ndarray | None = None
    anchor_branch: np.ndarray | None = None

    @property
    def dof_per_grain(self) -> int:
        """3 (disks: u1, u2, w) or 6 (spheres: u1, u2, u3, w1, w2, w3)."""
        return dofs_per_grain(self.dim)

    @property
    def load_bearing(self) -> np.ndarray:
        """[ng] bool: grains that are not rattlers."""
        m = np.ones(self.n_grains, dtype=bool)
        m[self.rattlers] = False
        return m


def build_system(centres, radii, volume: float, contacts: Contacts, stiffness: ContactStiffness,
                 boundary=None, anchor_branch=None) -> System:
    """Remove rattlers (iteratively, < 2 contacts; spheres < 3), drop ``w`` if no rotation carries stiffness,
    build B, D, S.  The dimension is that of ``contacts`` (and ``centres``)."""
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    ng = radii.shape[0]
    dim = contacts.dim
    if centres.ndim != 2 or centres.shape[1] != dim:
        raise ValueError(f"centres of shape {list(centres.shape)} do not match {dim}-D contacts")
    if (stiffness.G_t is not None) != (dim == 3):
        raise ValueError(f"the contact stiffness is for {'spheres' if stiffness.G_t is not None else 'disks'} "
                         f"but the contacts are {dim}-D (contact_stiffness(..., dim={dim}))")
    ratt = find_rattlers(contacts, ng, min_contacts=RATTLER_MIN_CONTACTS[dim])
    alive = np.ones(ng, dtype=bool)
    alive[ratt] = False
    keep = alive[contacts.a] & alive[contacts.b]
    c = subset_contacts(contacts, keep)
    k = stiffness.subset(keep)
    if c.n_contacts == 0:
        raise ValueError(f"no load-bearing contacts: every grain is a rattler (fewer than "
                         f"{RATTLER_MIN_CONTACTS[dim]} contacts)")
    rotations = k.rotations_carry_stiffness
    dpg = dofs_per_grain(dim)
    per_grain = np.arange(dpg) if rotations else np.arange(dim)
    g = np.flatnonzero(alive)
    dofs = (dpg * g[:, None] + per_grain[None, :]).ravel()
    B = kinematic_matrix(c, radii, ng)
    D = stiffness_block_matrix(k)
    S = stiffness_matrix(B, D)
    return System(contacts=c, stiffness=k, centres=centres, radii=radii, volume=float(volume), rattlers=ratt,
                  rotations=rotations, dofs=dofs, B=B, D=D, S=S,
                  boundary_mask=None if boundary is None else np.asarray(boundary, dtype=bool),
                  anchor_branch=None if anchor_branch is None else np.asarray(anchor_branch, dtype=float))


# ---- the paper's boundary sets ---------------------------------------------------------------------

def boundary_sets(system: System) -> tuple[np.ndarray, np.ndarray]:
    """``(boundary, neighbours)`` [ng] bool masks of the ``paper`` mode (load-bearing grains only).

    Boundary grains: the assembly's own mask where it has one, else grains with
    a contact of nonzero image shift (crossing the cell edge).  Neighbours:
    non-boundary grains in contact with a boundary grain.
    """
    c = system.contacts
    ng = system.n_grains
    alive = system.load_bearing
    if system.boundary_mask is not None:
        boundary = system.boundary_mask & alive
    else:
        crossing = np.any(c.shift != 0.0, axis=1)
        boundary = np.zeros(ng, dtype=bool)
        boundary[c.a[crossing]] = True
        boundary[c.b[crossing]] = True
    touch = np.zeros(ng, dtype=bool)
    touch[c.b[boundary[c.a]]] = True
    touch[c.a[boundary[c.b]]] = True
    neighbours = touch & ~boundary & alive
    return boundary, neighbours


def anchor_branches(system: System, boundary: np.ndarray, neighbours: np.ndarray,
                    rule: str = "shortest") -> np.ndarray:
    """Default anchor branch vectors ``l0`` [ng, dim] (NaN except on neighbours), deterministic.

    For each neighbour, among its contacts with boundary grains, ``l0 = x_neighbour
    - x_boundary`` (with the image shift).  ``rule='shortest'`` keeps the
    shortest branch, lengths equal within ``LENGTH_TOL`` relative being ties
    broken by the smallest angle ``atan2(l0_2, l0_1)`` in [0, 2 pi) (the
    default).  ``'longest'`` is the opposite extreme, used only to measure how
    much the result depends on the choice: the longest branch, ties broken by
    the largest angle (so it differs from the default also on monodisperse
    assemblies, where every branch has the same length).  Both are independent
    of the grain numbering.

    Spheres: the tie of equal lengths is broken by the smallest polar angle of ``l0`` (the
    largest ``n3``, compared after rounding to 1e-9, so round-off never decides between
    directions that are equal on paper), then the smallest azimuth ``atan2(n2, n1)`` in
    [0, 2 pi); ``'longest'`` takes the largest of both.
    """
    if rule not in ANCHOR_RULES:
        raise ValueError(f"unknown anchor rule {rule!r}; expected one of {', '.join(ANCHOR_RULES)}")
    c = system.contacts
    m1 = boundary[c.a] & neighbours[c.b]     # boundary a -> neighbour b: l0 = l
    m2 = boundary[c.b] & neighbours[c.a]     # boundary b -> neighbour a: l0 = -l
    grain = np.concatenate([c.b[m1], c.a[m2]])
    l0 = np.concatenate([c.l[m1], -c.l[m2]])
    ng = system.n_grains
    dim = c.dim
    out = np.full((ng, dim), np.nan)
    if grain.size == 0:
        return out
    L = np.hypot(l0[:, 0], l0[:, 1]) if dim == 2 else np.linalg.norm(l0, axis=1)
    ang = np.mod(np.arctan2(l0[:, 1], l0[:, 0]), 2.0 * np.pi)
    ang[ang >= 2.0 * np.pi - 1e-12] = 0.0
    if rule == "shortest":
        best = np.full(ng, np.inf)
        np.minimum.at(best, grain, L)
        cand = L <= best[grain] * (1.0 + LENGTH_TOL)
    else:
        best = np.zeros(ng)
        np.maximum.at(best, grain, L)
        cand = L >= best[grain] * (1.0 - LENGTH_TOL)
    g, a_, v = grain[cand], ang[cand], l0[cand]
    sign = 1.0 if rule == "shortest" else -1.0
    if dim == 2:
        order = np.lexsort((sign * a_, g))
    else:
        polar = -np.round(v[:, 2] / L[cand] * 1e9)           # smallest polar angle = largest n3
        order = np.lexsort((sign * a_, sign * polar, g))
    g, v = g[order], v[order]
    first = np.concatenate([[True], g[1:] != g[:-1]])
    out[g[first]] = v[first]
    return out


# ---- experiments -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Experiment:
    """One identification experiment: ``q = B u + T lambda``, ``u_p = P lambda``.

    Attributes
    ----------
    tensor : 'C_M', 'C_m' or 'A'; bc : boundary mode.
    T : [3 nc, nL] imposed contact deformation per unit load parameter.
    prescribed : [nd] bool over ``system.dofs``.
    P : [3 ng, nL] prescribed DOF values per unit load parameter (zero on free DOFs); spheres [6 ng, nL].
    anchor_rule : the rule for l0 ('assembly', 'shortest', 'longest') or None when unused.
    """

    tensor: str
    bc: str
    T: np.ndarray
    prescribed: np.ndarray
    P: np.ndarray
    anchor_rule: str | None = None
    info: dict = field(default_factory=dict)

    @property
    def n_load(self) -> int:
        return int(self.T.shape[1])

    @property
    def partition_key(self) -> bytes:
        return self.prescribed.tobytes()


def _pin(system: System) -> np.ndarray:
    """Prescribed mask of the periodic mode: the first load-bearing grain's u1, u2 (and w if K_s = 0 everywhere);
    spheres: u1, u2, u3 (and w1, w2, w3)."""
    g0 = int(np.flatnonzero(system.load_bearing)[0])
    dpg, dim = system.dof_per_grain, system.dim
    pinned = [dpg * g0 + i for i in range(dim)]
    if system.rotations and not np.any(system.stiffness.k_s != 0):
        # uniform rotation is a null mode when no contact has shear stiffness
        pinned += [dpg * g0 + i for i in range(dim, dpg)]
    return np.isin(system.dofs, pinned)


def make_experiment(system: System, tensor: str, bc: str, anchor_rule: str = "shortest",
                    orientation: str = "upper") -> Experiment:
    """Build the experiment of ``tensor`` in boundary mode ``bc`` (see the module docstring).

    ``anchor_rule`` (paper mode, C_m and A): see :func:`anchor_branches`;
    ``orientation`` (A, periodic and affine modes): see :func:`imposed_q`.
    """
    if tensor not in TENSORS:
        raise ValueError(f"unknown tensor {tensor!r}; expected one of {', '.join(TENSORS)}")
    if bc not in BOUNDARY_MODES:
        raise ValueError(f"unknown boundary mode {bc!r}; expected one of {', '.join(BOUNDARY_MODES)}")
    nL = N_LOAD_BY_DIM[system.dim][tensor]
    ng = system.n_grains
    dpg, dim = system.dof_per_grain, system.dim
    P = np.zeros((dpg * ng, nL))
    if bc == "affine":
        return Experiment(tensor, bc, imposed_q(tensor, system.contacts, orientation),
                          np.ones(system.dofs.shape[0], dtype=bool), P)
    if bc == "periodic":
        info = {"orientation": orientation} if tensor == "A" else {}
        return Experiment(tensor, bc, imposed_q(tensor, system.contacts, orientation), _pin(system), P, info=info)
    boundary, neighbours = boundary_sets(system)
    if not boundary.any():
        raise ValueError("paper boundary mode: the assembly has no boundary grains (no contact crosses the cell "
                         "edge and no boundary mask given)")
    presc_grain = boundary | neighbours
    prescribed = presc_grain[system.dofs // dpg]
    info = {"n_boundary": int(boundary.sum()), "n_neighbours": int(neighbours.sum()),
            "n_free_grains": int((system.load_bearing & ~presc_grain).sum())}
    if tensor == "C_M":
        return Experiment(tensor, bc, imposed_q(tensor, system.contacts), prescribed, P, info=info)
    l0 = np.full((ng, dim), np.nan)
    used = "shortest" if anchor_rule is None else anchor_rule
    if system.anchor_branch is not None:
        l0 = system.anchor_branch.copy()
        used = "assembly"
    missing = neighbours & np.isnan(l0).any(axis=1)
    if missing.any():
        default = anchor_branches(system, boundary, neighbours, anchor_rule)
        l0[missing] = default[missing]
        used = anchor_rule if used != "assembly" else f"assembly+{anchor_rule}"
    info["n_default_anchors"] = int(missing.sum())
    nb = np.flatnonzero(neighbours)
    delta, _ = imposed_delta(tensor, l0[nb])                  # [nn, nL, dim]
    for i in range(dim):
        P[dpg * nb + i] = delta[:, :, i]
    T = np.zeros((system.B.shape[0], nL))
    return Experiment(tensor, bc, T, prescribed, P, anchor_rule=used, info=info)


# ---- the two identification methods ----------------------------------------------------------------

def imposed_loads(system: System, exp: Experiment) -> np.ndarray:
    """``Q = B_p P + T`` [3 nc, nL] (P is zero on free DOFs, so ``B P`` = ``B_p P``)."""
    return system.B @ exp.P + exp.T


def condensation(system: System, exp: Experiment, factor: Factor) -> np.ndarray:
    """``M = (1/V) [Q^T D Q - X^T K_ff^{-1} X]``, ``X = B_f^T D Q`` [nf, nL]: all components at once."""
    Q = imposed_loads(system, exp)
    DQ = system.D @ Q
    free = system.dofs[~exp.prescribed]
    X = (system.B.T @ DQ)[free]
    M = Q.T @ DQ
    if free.size:
        Y = factor.solve(X)
        if factor.iterative:
            # the energy Q^T D Q - 2 X^T Y + Y^T K Y is stationary at Y = K^-1 X, so a solve error e moves M
            # by e^T K e only (second order); X^T Y alone would carry it to first order
            M = M - 2.0 * (X.T @ Y) + Y.T @ factor.apply(Y)
        else:
            M = M - X.T @ Y
    M = 0.5 * (M + M.T)
    return M / system.volume


def fields(system: System, exp: Experiment, factor: Factor, lam: np.ndarray) -> np.ndarray:
    """Equilibrium DOF vectors ``u`` [3 ng, k] (spheres [6 ng, k]) for the load vectors ``lam`` [nL, k]
    (free DOFs relaxed)."""
    lam = np.asarray(lam, dtype=float)
    u = exp.P @ lam
    free = system.dofs[~exp.prescribed]
    if free.size:
        # K_ff u_f = -B_f^T D (B_p u_p + T lambda)
        rhs = -(system.B.T @ (system.D @ (system.B @ u + exp.T @ lam)))[free]
        u[free] = factor.solve(rhs)
    return u


def energies(system: System, exp: Experiment, factor: Factor, lam: np.ndarray) -> np.ndarray:
    """Energy per unit volume ``W = 1/(2V) q.D.q`` [k], ``q = B u + T lambda``, for ``lam`` [nL, k]."""
    lam = np.asarray(lam, dtype=float)
    u = fields(system, exp, factor, lam)
    q = system.B @ u + exp.T @ lam
    return 0.5 * np.einsum("ik,ik->k", q, system.D @ q) / system.volume


def energy_load_cases(n: int) -> np.ndarray:
    """The load vectors of the energy method [n, n(n+1)/2]: ``e_I`` then ``e_I + e_J`` for I < J."""
    cols = [np.eye(n)[:, i] for i in range(n)]
    cols += [np.eye(n)[:, i] + np.eye(n)[:, j] for i in range(n) for j in range(i + 1, n)]
    return np.stack(cols, axis=1)


def by_energy(system: System, exp: Experiment, factor: Factor) -> tuple[np.ndarray, dict]:
    """The paper's route (Section 3.2): energies of n(n+1)/2 load cases, least squares for symmetric ``M``.

    For each case ``lambda`` the free DOFs are solved separately (reusing the
    factor) and ``W`` is computed directly from ``q = B u + T lambda``; then
    ``W = 1/2 sum_IJ M_IJ lambda_I lambda_J`` is solved by ``numpy.linalg.lstsq``
    for the n(n+1)/2 entries ``M_IJ, I <= J``.  Returns ``(M, info)`` with the
    rank and singular values of the design matrix and the residual.
    """
    n = exp.n_load
    cases = energy_load_cases(n)
    W = np.array([energies(system, exp, factor, cases[:, [k]])[0] for k in range(cases.shape[1])])
    iu, ju = np.triu_indices(n)
    design = np.where(iu == ju, 0.5, 1.0)[None, :] * cases[iu, :].T * cases[ju, :].T
    m, res, rank, sv = np.linalg.lstsq(design, W, rcond=None)
    M = np.zeros((n, n))
    M[iu, ju] = m
    M[ju, iu] = m
    resid = float(np.linalg.norm(design @ m - W))
    return M, {"rank": int(rank), "n_unknowns": int(m.size), "n_cases": int(cases.shape[1]),
               "singular_values": [float(x) for x in sv], "residual": resid}
