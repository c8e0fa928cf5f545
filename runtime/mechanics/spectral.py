"""Plane-wave spectral functions of large cells: Lanczos on ``Kt = M^-1/2 K(0) M^-1/2``, matrix-vector products only.

Definition.  For a wave vector ``k`` on the reciprocal lattice of the cell (``a_i . k = 2 pi n_i``, ``n_i``
integers, ``a_i`` the cell's columns) a plane wave ``exp(i k.x_g)`` is periodic on the cell, so the cell's
Bloch matrix at zero wave vector applies: ``K(0) = B^T D B`` (eq. 23, real symmetric) of
:mod:`grainmech.runtime.mechanics.dispersion`.  The plane-wave test vector of polarisation ``e``
(longitudinal ``e = k/|k|``, transverse ``e = (-k_2, k_1)/|k|``) is

    v_g = sqrt(m_g) e exp(i k.x_g) / sqrt(sum_g m_g)       on the translations (zero on the rotations),

``|v| = 1``, and its spectral function (dynamic structure factor, local density of states of ``Kt`` in ``v``) is ::

    S_e(k, omega) = sum_n |<v, psi_n>|^2 delta(omega - omega_n),     Kt psi_n = omega_n^2 psi_n,

a measure of total weight 1 in ``omega`` (rad/s).  ``Kt`` is real, so with ``v = c + i s`` (``c``, ``s`` the
cosine and sine waves) and real ``psi_n``, ``|<v, psi_n>|^2 = <c, psi_n>^2 + <s, psi_n>^2``: ``S`` is the sum of
the measures of two real vectors, each from a real Lanczos recursion (run side by side as the columns of one
block of sparse products; not a block Lanczos: the columns do not see each other).

Method (the Lanczos recursion, or Haydock's recursion method).  ``m`` steps from ``q_1 = c/|c|`` give the
tridiagonal ``T_m``; its eigenvalues ``theta_j`` and the squared first components ``z_1j^2`` of its eigenvectors
are the nodes and weights of the ``m``-point Gauss quadrature of the measure, which reproduces the moments
``q_1^T Kt^p q_1`` for ``p <= 2m - 1`` exactly (in exact arithmetic).  No reorthogonalisation: in floating
point the vectors lose orthogonality and converged Ritz values repeat, but the Gauss quadrature stays that of
a measure whose nodes lie in tiny intervals about the true eigenvalues (Greenbaum 1989; Knizhnerman 1996), so the
weights only split among the copies.  The cost is ``m`` sparse products and ``O(m n)`` vector operations, the
memory three blocks of vectors.  A column whose ``beta_j <= INVARIANT_TOL * |Kt|_1`` spans an invariant subspace
(the plane wave is a combination of ``j`` eigenvectors, as on a perfect lattice): its recursion stops there and
its measure is exact.

Why Lanczos and not the kernel polynomial method: the same products give the Gauss quadrature, whose nodes
adapt to the measure (a lattice's delta comes out as one node of weight 1, not as a kernel of finite width),
any broadening can be applied afterwards, and no spectral bounds are needed in advance.

Line shape, peak and width.  The measure is broadened by a unit-area Lorentzian in ``omega`` of full width at
half maximum ``eta``, ``S_eta(omega) = sum_j w_j (eta / 2 pi) / ((omega - omega_j)^2 + eta^2 / 4)``.  This is
the Gauss quadrature of a function analytic off ``omega = omega_j +- i eta/2``; in ``lambda = omega^2`` on
``[0, omega_max^2]`` its quadrature error falls as ``exp(-2 m eta / omega_max)`` (the Bernstein ellipse through
``lambda = (omega +- i eta/2)^2`` has ``rho - 1 ~ eta / omega_max`` for every ``omega``: the Gauss nodes are
spaced about ``pi omega_max / (2 m)`` in ``omega`` near the low end), so the default
``eta = BROADENING omega_max / m`` resolves the measure to ``exp(-2 BROADENING)`` of its scale
(docs/dispersion.md, "Spectral function of large cells", for the measured accuracy).  ``omega`` is the
position of the largest maximum of ``S_eta``, ``gamma = FWHM(S_eta) - eta``: a damped harmonic oscillator
``S ~ Gamma omega^2 / ((omega^2 - Omega^2)^2 + Gamma^2 omega^2)`` is a Lorentzian of full width ``Gamma`` about
``Omega`` for ``Gamma << Omega``, and Lorentzian widths add under convolution, so ``gamma = Gamma`` there and
``gamma = 0`` for a delta.  Uncertainty: the change of ``omega`` and ``gamma`` when the resolution is halved, i.e. from
the measure of the first ``m/2`` steps of the same recursion broadened by ``2 eta`` (the same quadrature accuracy
``exp(-2 BROADENING)``): a first-order (Richardson) estimate of the error of the values at ``eta`` against their
limit ``eta -> 0`` for a line that is not exactly Lorentzian, quadrature error included.  An estimate, not a
bound: against twice the steps it was 0.1-2.2 times the change where ``gamma`` exceeds the spacing of the cell's
modes near ``omega``, and up to 7 times below it where the line is a few discrete modes (docs/dispersion.md).

Spheres (3-D): the same with six DOFs per sphere and three polarisations, longitudinal ``e = k/|k|`` and the
two transverse ``e = t1, t2`` of the deterministic frame of ``k/|k|``
(:func:`grainmech.runtime.mechanics.stiffness.tangent_frame`, ``(n, t1, t2)`` right-handed), named
``transverse1`` and ``transverse2``; the wave vector is [3] on the cell's reciprocal lattice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

#: a wave vector is on the reciprocal lattice when ``a_i.k / 2 pi`` are integers to this (absolute, per coordinate)
LATTICE_TOL = 1e-9
#: a Lanczos column stops when ``beta_j <= INVARIANT_TOL * |Kt|_1`` (an invariant subspace to round-off)
INVARIANT_TOL = 1e-12
#: default number of Lanczos steps
N_STEPS = 1000
#: default broadening: ``eta = BROADENING * omega_max / n_steps`` (quadrature error ~ exp(-2 BROADENING))
BROADENING = 4.0
#: the polarisations of a 2-D plane wave
POLARISATIONS = ("longitudinal", "transverse")
#: the polarisations of a 3-D plane wave (the transverse pair in the frame of stiffness.tangent_frame)
POLARISATIONS_3D = ("longitudinal", "transverse1", "transverse2")
#: the polarisations of each dimension
POLARISATIONS_BY_DIM = {2: POLARISATIONS, 3: POLARISATIONS_3D}


def polarisation_vectors(k: np.ndarray) -> dict:
    """The unit polarisation vectors of a plane wave of wave vector ``k`` [2] or [3] (nonzero)."""
    k = np.asarray(k, dtype=float)
    n = k / np.linalg.norm(k)
    if k.shape == (2,):
        return {"longitudinal": n, "transverse": np.array([-n[1], n[0]])}
    from grainmech.runtime.mechanics.stiffness import tangent_frame

    t1, t2 = tangent_frame(n[None, :])
    return {"longitudinal": n, "transverse1": t1[0], "transverse2": t2[0]}


def lattice_coordinates(cell, wavevector) -> np.ndarray:
    """``n_i = a_i . k / 2 pi`` [dim] (``a_i`` the columns of ``cell`` [dim, dim] mm, ``k`` [dim] 1/mm): integers on
    the reciprocal lattice."""
    return np.asarray(cell, dtype=float).T @ np.asarray(wavevector, dtype=float) / (2.0 * np.pi)


def check_wavevector(cell, wavevector, tol: float = LATTICE_TOL) -> np.ndarray:
    """The wave vector [dim] (1/mm; dim that of ``cell``) when it is a nonzero vector of the cell's reciprocal
    lattice; ValueError naming it otherwise (its lattice coordinates ``a_i.k / 2 pi`` must be integers within ``tol``)."""
    dim = int(np.shape(cell)[0])
    count = {2: "two", 3: "three"}[dim]
    try:
        k = np.asarray(wavevector, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"wave vector must be {count} numbers in 1/mm, got {wavevector!r}") from None
    if k.shape != (dim,) or not np.all(np.isfinite(k)):
        raise ValueError(f"wave vector must be {count} finite numbers in 1/mm, got {wavevector!r}")
    n = lattice_coordinates(cell, k)
    near = np.round(n)

    def text(v):
        return "(" + ", ".join(f"{x:.10g}" for x in v) + ")"
    if np.max(np.abs(n - near)) > tol:
        G = np.asarray(cell, dtype=float)
        Gn = 2.0 * np.pi * np.linalg.solve(G.T, near)
        raise ValueError(f"wave vector {text(k)} 1/mm is not on the reciprocal lattice of the cell: "
                         f"its coordinates a_i.k / 2 pi = {text(n)} are not integers within {tol:g}; "
                         f"the nearest lattice vector is {text(Gn)} 1/mm")
    if not np.any(near):
        raise ValueError(f"wave vector {text(k)} 1/mm is the zero of the reciprocal lattice: a plane "
                         "wave at k = 0 is a rigid translation (a delta at omega = 0) and has no polarisation")
    return k


def lattice_wavevectors(cell, angle_deg: float, magnitudes) -> np.ndarray:
    """[m, 2] 1/mm: for each ``|k|`` in ``magnitudes`` the reciprocal lattice vector of ``cell`` nearest to
    ``|k| (cos angle, sin angle)`` (ValueError when that is the zero vector: ``|k|`` below half the shortest one)."""
    from grainmech.runtime.mechanics.bloch_subspace import reciprocal, reduce_to_zone

    mags = np.atleast_1d(np.asarray(magnitudes, dtype=float))
    if not (np.isfinite(angle_deg) and mags.ndim == 1 and mags.size and np.all(np.isfinite(mags)) and np.all(mags > 0)):
        raise ValueError(f"lattice_wavevectors needs a finite angle and positive finite |k|, got angle={angle_deg!r}, "
                         f"magnitudes={magnitudes!r}")
    b = reciprocal(cell)
    t = np.deg2rad(angle_deg)
    out = np.array([reduce_to_zone(m * np.array([np.cos(t), np.sin(t)]), b)[0] for m in mags])
    zero = np.flatnonzero(np.all(np.abs(lattice_coordinates(cell, out.T).T) < 0.5, axis=1))
    if zero.size:
        raise ValueError(f"|k| = {mags[zero[0]]:.6g} 1/mm is nearer to k = 0 than to any other vector of the cell's "
                         f"reciprocal lattice (shortest {np.min(np.linalg.norm(b, axis=0)):.6g} 1/mm)")
    return out


def lattice_wavevectors_3d(cell, direction, magnitudes) -> np.ndarray:
    """[m, 3] 1/mm: for each ``|k|`` in ``magnitudes`` the reciprocal lattice vector of the sphere cell ``cell``
    [3, 3] nearest to ``|k| n`` (``n`` the unit vector of ``direction`` [3], any nonzero length): among the 27
    lattice points about the rounded coordinates, which hold the nearest one for a cell whose basis is near
    orthogonal (the cubic cells of the crystals and packings).  ValueError when that is the zero vector (``|k|``
    below half the shortest lattice vector along ``n``), as :func:`lattice_wavevectors`."""
    v = np.asarray(direction, dtype=float)
    mags = np.atleast_1d(np.asarray(magnitudes, dtype=float))
    if not (v.shape == (3,) and np.all(np.isfinite(v)) and np.any(v != 0) and mags.ndim == 1 and mags.size
            and np.all(np.isfinite(mags)) and np.all(mags > 0)):
        raise ValueError(f"lattice_wavevectors_3d needs a finite nonzero direction [3] and positive finite |k|, got "
                         f"direction={direction!r}, magnitudes={magnitudes!r}")
    A = np.asarray(cell, dtype=float)
    b = 2.0 * np.pi * np.linalg.inv(A).T                       # columns b_j, a_i . b_j = 2 pi delta_ij
    r = np.arange(-1, 2)
    shifts = np.array(np.meshgrid(r, r, r, indexing="ij")).reshape(3, -1).T
    n = v / np.linalg.norm(v)
    out = []
    for m in mags:
        k = m * n
        cand = (np.round(lattice_coordinates(A, k))[None, :] + shifts) @ b.T
        out.append(cand[int(np.argmin(np.sum((cand - k[None, :]) ** 2, axis=1)))])
    out = np.array(out)
    zero = np.flatnonzero(np.all(np.abs(lattice_coordinates(A, out.T).T) < 0.5, axis=1))
    if zero.size:
        raise ValueError(f"|k| = {mags[zero[0]]:.6g} 1/mm is nearer to k = 0 than to any other vector of the cell's "
                         f"reciprocal lattice (shortest {np.min(np.linalg.norm(b, axis=0)):.6g} 1/mm)")
    return out


def normalised_stiffness(bs) -> sp.csr_matrix:
    """``Kt = M^-1/2 K(0) M^-1/2`` [nd, nd] real csr, ``K(0) = B^T D B`` with ``B = B_a + B_b`` (the Bloch matrix at
    zero wave vector; omega^2 in (rad/s)^2)."""
    B = (bs.B_a + bs.B_b).tocsr()
    s = sp.diags(1.0 / np.sqrt(bs.mass))
    return (s @ (B.T @ (bs.system.D @ B)) @ s).tocsr()


def plane_waves(bs, wavevector, polarisations=POLARISATIONS) -> np.ndarray:
    """[nd, 2 p] real: for each polarisation the cosine and sine parts ``c``, ``s`` of the test vector ``v = c + i s``
    (module docstring), ``|c|^2 + |s|^2 = 1``.  ``wavevector`` must be on the reciprocal lattice (not checked here)."""
    k = np.asarray(wavevector, dtype=float)
    e = polarisation_vectors(k)
    dim = k.shape[0]
    grain = bs.system.dofs // (3 if dim == 2 else 6)
    x = bs.system.centres[grain]
    phase = x @ k
    trans = bs.kind < dim
    total = float(bs.mass[bs.kind == 0].sum())
    cols = []
    for p in polarisations:
        if p not in e:
            raise ValueError(f"unknown polarisation {p!r}; expected " + " or ".join(repr(q) for q in e))
        amp = np.where(trans, np.sqrt(bs.mass / total) * e[p][np.minimum(bs.kind, dim - 1)], 0.0)
        cols += [amp * np.cos(phase), amp * np.sin(phase)]
    return np.stack(cols, axis=1)


def lanczos(A, V0: np.ndarray, n_steps: int, norm_bound: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Lanczos recursion of the symmetric ``A`` from each column of ``V0`` [n, c] side by side, no
    reorthogonalisation.  Returns ``(alpha [n_steps, c], beta [n_steps, c], steps [c])``: column ``i``'s tridiagonal
    has the diagonal ``alpha[:steps_i, i]`` and the off-diagonal ``beta[:steps_i - 1, i]``; it stops early when
    ``beta <= INVARIANT_TOL * norm_bound`` (an invariant Krylov subspace)."""
    nrm = np.linalg.norm(V0, axis=0)
    if not np.all(nrm > 0):
        raise ValueError("a Lanczos start vector is zero")
    Q = V0 / nrm
    Qp = np.zeros_like(Q)
    c = Q.shape[1]
    alpha = np.zeros((n_steps, c))
    beta = np.zeros((n_steps, c))
    steps = np.full(c, n_steps)
    live = np.ones(c, dtype=bool)
    bprev = np.zeros(c)
    for j in range(n_steps):
        W = A @ Q
        W -= Qp * bprev
        a = np.einsum("ij,ij->j", Q, W)
        W -= Q * a
        b = np.sqrt(np.einsum("ij,ij->j", W, W))
        alpha[j] = np.where(live, a, 0.0)
        beta[j] = np.where(live, b, 0.0)
        stop = live & (b <= INVARIANT_TOL * norm_bound)
        steps[stop] = j + 1
        live &= ~stop
        if not live.any():
            break
        b = np.where(live, b, 1.0)
        W *= np.where(live, 1.0 / b, 0.0)
        Qp, Q, bprev = Q, W, np.where(live, b, 0.0)
    if not (np.all(np.isfinite(alpha)) and np.all(np.isfinite(beta))):
        raise FloatingPointError("the Lanczos recursion produced non-finite coefficients")
    return alpha, beta, steps


def gauss_measure(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``theta_j`` and weights ``z_1j^2`` [m] of the Gauss quadrature of the tridiagonal with diagonal
    ``alpha`` [m] and off-diagonal ``beta`` [m - 1] (weights sum to 1)."""
    from scipy.linalg import eigh_tridiagonal

    if alpha.size == 1:
        return alpha.copy(), np.ones(1)
    theta, Z = eigh_tridiagonal(alpha, beta)
    return theta, Z[0] ** 2


def broadened(nodes: np.ndarray, weights: np.ndarray, omega: np.ndarray, eta: float) -> np.ndarray:
    """``S_eta(omega)`` [g] s/rad: the measure ``(nodes, weights)`` (rad/s) convolved with a unit-area Lorentzian of
    full width ``eta`` (rad/s), at the frequencies ``omega`` [g]."""
    h = 0.5 * eta
    out = np.zeros(np.shape(omega))
    for s in range(0, nodes.size, 4096):            # blocks of nodes: [g, 4096] at a time
        d = np.asarray(omega)[..., None] - nodes[s:s + 4096]
        out += (weights[s:s + 4096] * (h / np.pi) / (d * d + h * h)).sum(axis=-1)
    return out


def peak_and_width(nodes: np.ndarray, weights: np.ndarray, eta: float, omega_hi: float) -> tuple[float, float]:
    """``(omega_p, gamma)`` rad/s: the position of the largest maximum of ``S_eta`` on ``[0, omega_hi]`` and
    ``FWHM(S_eta) - eta`` (module docstring).  A half maximum not reached below the peak (the line runs into
    omega = 0) takes the width as twice the upper half width."""
    from scipy.optimize import brentq

    omega_hi = omega_hi + 4.0 * eta                 # past the last node by twice the half width at half maximum
    n = int(min(200_000, max(2048, 8 * omega_hi / eta)))
    grid = np.linspace(0.0, omega_hi, n)
    S = broadened(nodes, weights, grid, eta)
    h = 0.5 * eta

    def slope(w):           # dS_eta / d omega: the maximum is its root (to round-off, unlike a search on S itself)
        d = w - nodes
        return float(np.sum(weights * (-2.0 * d * h / np.pi) / (d * d + h * h) ** 2))

    def refined(i):
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]
        if slope(lo) > 0 > slope(hi):
            return brentq(slope, lo, hi, xtol=1e-15 * max(hi, eta), rtol=1e-15)
        return float(grid[i])

    # with 8 points per eta a sample can sit eta/16 from a maximum, where S_eta is up to 1.5 % lower: the grid's
    # largest sample may belong to a lower maximum, so every local maximum within 5 % of it is refined and the
    # largest refined value taken
    padded = np.concatenate([[-np.inf], S, [-np.inf]])
    local = np.flatnonzero((S >= padded[:-2]) & (S >= padded[2:]) & (S >= 0.95 * S.max()))
    found = [(float(broadened(nodes, weights, np.array([w]), eta)[0]), w) for w in map(refined, local)]
    Sp, wp = max(found)
    f = lambda w: float(broadened(nodes, weights, np.array([w]), eta)[0]) - 0.5 * Sp  # noqa: E731
    below = np.flatnonzero((grid < wp) & (S < 0.5 * Sp))
    above = np.flatnonzero((grid > wp) & (S < 0.5 * Sp))
    xtol = 1e-14 * max(wp, eta)
    right = brentq(f, wp, grid[above[0]], xtol=xtol) if above.size else omega_hi
    if below.size:
        left = brentq(f, grid[below[-1]], wp, xtol=xtol)
        fwhm = right - left
    else:
        fwhm = 2.0 * (right - wp)
    return wp, fwhm - eta


@dataclass(frozen=True)
class SpectralFunction:
    """The spectral function of one plane wave (:func:`spectral_functions`).

    wavevector : [2] 1/mm; polarisation : 'longitudinal' or 'transverse' (spheres: [3], 'longitudinal',
        'transverse1' or 'transverse2').

    nodes : [J] rad/s, ascending, and weights : [J] (sum 1): the Gauss quadrature of ``S`` (both real Lanczos
        recursions, cosine and sine, together).

    grid : [g] rad/s and S : [g] s/rad, the measure broadened by a Lorentzian of full width ``eta`` (rad/s).

    omega, gamma : peak frequency and width (rad/s), ``omega_error``, ``gamma_error`` their uncertainties.

    diagnostics : steps, ``omega_max``, the weight at ``omega = 0`` (the plane wave's share of the uniform
        translations), sizes, seconds.
    """

    wavevector: np.ndarray
    polarisation: str
    nodes: np.ndarray
    weights: np.ndarray
    grid: np.ndarray
    S: np.ndarray
    eta: float
    omega: float
    omega_error: float
    gamma: float
    gamma_error: float
    diagnostics: dict = field(default_factory=dict)

    def to_dict(self, measure: bool = True) -> dict:
        d = {"wavevector": self.wavevector.tolist(), "polarisation": self.polarisation,
             "units": {"wavevector": "1/mm", "omega": "rad/s", "S": "s/rad"},
             "omega": self.omega, "omega_error": self.omega_error, "gamma": self.gamma,
             "gamma_error": self.gamma_error, "eta": self.eta, "diagnostics": self.diagnostics}
        if measure:
            d.update({"nodes": self.nodes.tolist(), "weights": self.weights.tolist(),
                      "grid": self.grid.tolist(), "S": self.S.tolist()})
        return d


def _combine(parts, cols, col_weight):
    """Nodes (omega, rad/s) and weights of the columns ``cols`` together, each column's weights times its
    ``|c|^2`` or ``|s|^2`` (``col_weight``); ``parts[i] = (theta, w)`` the Gauss measure of column ``i``."""
    th = np.concatenate([parts[i][0] for i in cols])
    w = np.concatenate([parts[i][1] * col_weight[i] for i in cols])
    return th, w


def spectral_functions(assembly, wavevector, *, k_n, k_s, k_ns=0.0, G=0.0, rho=None,
                       polarisations=None, n_steps: int = N_STEPS, eta: float | None = None,
                       n_grid: int = 1024, bloch=None, G_t=None) -> list[SpectralFunction]:
    """The spectral functions of the plane waves of ``polarisations`` at a wave vector on the cell's reciprocal
    lattice (module docstring), from one Lanczos sweep of ``2 len(polarisations)`` columns.

    ``k_n, k_s, k_ns, G, rho`` (and ``G_t`` of spheres) as in :func:`grainmech.runtime.mechanics.dispersion.bloch_system`
    (``rho`` in kg/m^3, default 2650); ``polarisations`` default every one of the dimension (``POLARISATIONS`` for
    disks, ``POLARISATIONS_3D`` for spheres); ``bloch`` a prebuilt Bloch system (then the assembly and constants are not used);
    ``n_steps`` Lanczos steps; ``eta`` the broadening (rad/s; default ``BROADENING omega_max / n_steps``);
    ``n_grid`` points of ``S_eta`` returned on ``[0, omega_max]``.  Peak ``omega`` and width ``gamma`` with
    their uncertainties: module docstring.
    """
    from grainmech.runtime.mechanics.dispersion import RHO_DEFAULT, bloch_system

    t0 = time.perf_counter()
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 2:
        raise ValueError(f"n_steps must be an integer >= 2, got {n_steps!r}")
    if eta is not None and (isinstance(eta, bool) or not isinstance(eta, (int, float))
                            or not (np.isfinite(eta) and eta > 0)):
        raise ValueError(f"eta must be a positive finite broadening in rad/s, got {eta!r}")
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 2:
        raise ValueError(f"n_grid must be an integer >= 2, got {n_grid!r}")
    cell = bloch.cell if bloch is not None else getattr(assembly, "cell", None)
    if cell is None or np.shape(cell) not in ((2, 2), (3, 3)):
        raise ValueError("the spectral function needs a 2-D or 3-D periodic cell (disks or spheres), got a cell of "
                         f"shape {list(np.shape(cell)) if cell is not None else None}")
    dim = int(np.shape(cell)[0])
    allowed = POLARISATIONS_BY_DIM[dim]
    if polarisations is None:
        polarisations = allowed
    pols = (polarisations,) if isinstance(polarisations, str) else tuple(polarisations)
    for p in pols:
        if p not in allowed:
            raise ValueError(f"unknown polarisation {p!r}; expected " + " or ".join(repr(q) for q in allowed)
                             + (" (spheres)" if dim == 3 else ""))
    if not pols or len(set(pols)) != len(pols):
        raise ValueError(f"polarisations must be distinct and not empty, got {polarisations!r}")
    k = check_wavevector(cell, wavevector)
    bs = bloch if bloch is not None else bloch_system(assembly, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, G_t=G_t,
                                                     rho=RHO_DEFAULT if rho is None else rho)
    Kt = normalised_stiffness(bs)
    norm_bound = float(abs(Kt).sum(axis=1).max())            # |Kt|_1 = |Kt|_inf >= lambda_max
    V = plane_waves(bs, k, pols)
    col_weight = np.sum(V * V, axis=0)
    t1 = time.perf_counter()
    m = int(n_steps)
    # a cosine or sine part that vanishes on every grain (e.g. sin(k.x_g) = 0 when k is a reciprocal vector of a
    # lattice whose sites all sit at k.x = 0 mod pi) carries no weight and gets no recursion
    live = np.flatnonzero(col_weight > 1e-30)
    alpha, beta, steps = lanczos(Kt, V[:, live], m, norm_bound)
    t2 = time.perf_counter()
    half = max(m // 2, 1)
    empty = (np.zeros(0), np.zeros(0))
    full, halves = [empty] * V.shape[1], [empty] * V.shape[1]
    all_steps = np.zeros(V.shape[1], dtype=int)
    for i, c in enumerate(live):
        s = int(steps[i])
        all_steps[c] = s
        full[c] = gauss_measure(alpha[:s, i], beta[:s - 1, i])
        halves[c] = gauss_measure(alpha[:min(s, half), i], beta[:min(s, half) - 1, i])
    steps = all_steps
    lam_max = max(float(th.max()) for th, _ in full if th.size)
    if not lam_max > 0:
        raise FloatingPointError("the spectral measure has no positive frequency: K(0) carries no stiffness")
    omega_max = float(np.sqrt(lam_max))
    eta_ = float(eta) if eta is not None else BROADENING * omega_max / m
    grid = np.linspace(0.0, omega_max, int(n_grid))
    out = []
    for j, p in enumerate(pols):
        cols = (2 * j, 2 * j + 1)
        found = {}
        for key, parts, e in (("main", full, eta_), ("coarse", halves, 2.0 * eta_)):
            th, w = _combine(parts, cols, col_weight)
            if np.any(th < -1e-9 * norm_bound):
                raise FloatingPointError(f"negative omega^2 = {th.min():.3e} in the spectral measure: K(0) is not "
                                         "positive semi-definite")
            om = np.sqrt(np.clip(th, 0.0, None))
            if key == "main":
                order = np.argsort(om)
                nodes, weights = om[order], w[order]
            found[key] = peak_and_width(om, w, e, 1.05 * max(omega_max, float(om.max())))
        (wp, g), (wc, gc) = found["main"], found["coarse"]
        S = broadened(nodes, weights, grid, eta_)
        if not (np.all(np.isfinite([wp, g, wc, gc])) and np.all(np.isfinite(S))):
            raise FloatingPointError(f"the {p} spectral function at k = {k.tolist()} 1/mm is not finite")
        zero = float(weights[nodes <= 1e-6 * omega_max].sum())
        diag = {"n_steps": [int(steps[c]) for c in cols], "n_steps_requested": m,
                "omega_max": omega_max, "weight_at_zero": zero, "weight_total": float(weights.sum()),
                "n_dofs": int(bs.n_dofs), "n_grains": int(bs.system.n_grains),
                "omega_coarse": wc, "gamma_coarse": gc,
                "lanczos_seconds": t2 - t1, "seconds": time.perf_counter() - t0,
                "method": "Lanczos (no reorthogonalisation) on M^-1/2 K(0) M^-1/2, cosine and sine waves"}
        out.append(SpectralFunction(wavevector=k.copy(), polarisation=p, nodes=nodes, weights=weights, grid=grid,
                                    S=S, eta=eta_, omega=wp, omega_error=abs(wp - wc), gamma=g,
                                    gamma_error=abs(g - gc), diagnostics=diag))
    return out


def spectral_function(assembly, wavevector, *, k_n, k_s, k_ns=0.0, G=0.0, rho=None, polarisation="longitudinal",
                      n_steps: int = N_STEPS, eta: float | None = None, n_grid: int = 1024,
                      bloch=None, G_t=None) -> SpectralFunction:
    """The spectral function of one plane wave: :func:`spectral_functions` for one ``polarisation``."""
    return spectral_functions(assembly, wavevector, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=rho,
                              polarisations=(polarisation,), n_steps=n_steps, eta=eta, n_grid=n_grid,
                              bloch=bloch, G_t=G_t)[0]
