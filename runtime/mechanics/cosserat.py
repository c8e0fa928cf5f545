"""A 2-D Cosserat (micropolar) continuum identified from an assembly by exact condensation, not by fitting curves.

The continuum (``derive/cosserat.py`` -> ``generated/cosserat_2d.py``): displacement ``u``, micro-rotation
``phi``, energy ``W = 1/2 e.C.e + r F.e + 1/2 kappa r^2 + 1/2 phi_,i B_ij phi_,j`` with ``r = omega - phi``,
``omega = 1/2 (u2,1 - u1,2)``, and kinetic energy ``1/2 rho |u_t|^2 + 1/2 rho j phi_t^2``.  Its micro-rotation
is the grains' rotation ``w``; its plane-wave matrix ``K_c(k)`` over ``(a1, a2, b)`` (``u = a e^{ik.x}``,
``phi = b e^{ik.x}``) is a polynomial of degree 2 in ``k``.

**Condensation onto the macro fields.**  The Bloch matrix ``K(k)`` (:mod:`.dispersion`) acts on the grains'
amplitudes ``U``.  The macro fields are the uniform translations and the uniform rotation, the columns of
``E`` [nd, 3] (``E_u1, E_u2, E_w``).  A mode is written ``U = E a + Q y`` with ``Q`` the M-orthogonal
complement of ``E`` (so ``a`` is the mass-weighted mean translation and the inertia-weighted mean
rotation, and ``U^H M U = a^H M_E a + y^H Q^H M Q y`` with ``M_E = E^T M E = diag(m, m, sum I)``).
Eliminating ``y`` statically (minimum energy at fixed ``a``; the fluctuation's inertia is left out) gives
``H(k) = V(k)^H K(k) V(k)``, ``V = E - Q (Q^H K Q)^-1 Q^H K E``.  With ``K(eps n) = sum_p eps^p K_p``
(:class:`.longwave.Expansion`) and ``R = Q (Q^H K_0 Q)^-1 Q^H`` (the reduced resolvent of ``K_0`` on the
complement of all three macro fields: :meth:`.longwave.Expansion.R0`, the solve with the periodic
identification's factor that removes the translations, followed by the projection
``R r = R_0 r - z (z^T r) / (E_w^T M z)``, ``z = R_0 M E_w``, that removes the mean rotation)::

    V_0 = E - R K_0 E,    V_p = -R sum_{q=1..p} K_q V_{p-q},    H_p = sum_{q=0..p} E^H K_q V_{p-q},

``H(eps n) = H_0 + eps H_1(n) + eps^2 H_2(n) + O(eps^3)``, each ``H_p`` a polynomial of degree ``p`` in ``n``.

**Matching order by order** (``K_c`` evaluated from the generated function at unit constants, so the
Cosserat form has one source; ``H / V`` per volume)::

    k^0:  rotation row:               kappa      = H_0,ww / V                      (determined, 1 number)
    k^1:  translation-rotation block: i (F_ij + kappa/2 eps_ij) k_j = H_1,uw / V    (F fitted: 4 numbers,
          F symmetric has 3, the skew part is kappa/2 eps if a rigid rotation costs nothing)
    k^2:  translation block:          C, with F and kappa above                     (C fitted: the Christoffel
          matrix has 9 coefficients, C 6; equal when the condensed energy depends on e and omega - w only)
          rotation row:               B_ij k_i k_j = H_2,ww / V                      (determined, 3 numbers)

and ``rho = sum m / V``, ``rho j = sum I / V`` (``I = m R^2/2``, the masses of :func:`.dispersion.bloch_system`),
determined.  What the Cosserat form has no term for (``H_1`` on the translations, ``H_2`` between translation
and rotation: odd under ``x -> -x``, zero on centrosymmetric cells; ``H_0`` on the translations is zero
exactly) is left in the least-squares residual of its order.  ``residuals[order]`` is
``|K_c - H/V| / |H/V|`` of that order over 12 directions (Frobenius norms of all 3x3 entries, in the real
form ``phi = i phi'``), ``residual`` the largest.

The identified continuum keeps the exact long waves: eliminating ``phi`` at ``k -> 0`` leaves the Cauchy
``C - F F^T / kappa``, which equals the periodic C^M where the fit is exact (touching contacts).

**Stability.**  ``stable`` means ``[[C, F], [F^T, kappa]]`` (the energy of ``(e11, e22, 2 e12, r)``) and
``B`` are positive definite and ``rho, j > 0``.  :func:`identify_cosserat` refuses an unstable result
(ValueError naming the constant); :func:`match_constants` returns it with ``stable = False``.  On the
hexagonal lattice ``B = (G - K_s R^2) sum_c l l / V``: the tangential springs make the curvature stiffness
negative unless the rolling stiffness exceeds ``K_s R^2`` (the rotations of two touching grains in the same
sense slide their contact; a rotation gradient lowers the mean of the two).

Units as the generated function's: C, F, kappa GPa; B kN; rho kg/m^3; j mm^2; k 1/mm; omega rad/s.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from grainmech.generated import cosserat_2d as gen
from grainmech.runtime.mechanics import experiments as ex
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, RHO_DEFAULT, BlochSystem, bloch_system
from grainmech.runtime.mechanics.longwave import Expansion, inner, total

#: directions (angles in [0, pi)) at which the orders of the condensed matrix are matched
N_DIRECTIONS = 12
#: a constant's eigenvalue counts as positive above this fraction of the largest magnitude (round-off of the
#: condensation, whose relative error is a few ulps times the condition number of the pinned K_0)
POSITIVE_TOL = 1e-12
#: the Cosserat constants in the order of the generated function's arguments, with their sizes
PARAMETERS = (("C_M", 6), ("F", 3), ("kappa", 1), ("B", 3))
#: which constants each order of k determines (the others of that order are those of lower orders)
ORDER_UNKNOWNS = {0: ("kappa",), 1: ("F",), 2: ("C_M", "B")}


@dataclass(frozen=True)
class Condensed:
    """The condensed Bloch matrix ``H(eps n) = H_0 + eps H_1(n) + eps^2 H_2(n)`` over ``(U1, U2, W)`` (spheres:
    ``(U1, U2, U3, W1, W2, W3)``, [6, 6] matrices keyed by three exponents; :mod:`.cosserat_3d`).

    ``H`` : {p: {(a, b): [3, 3] complex}} the coefficient of ``n1^a n2^b`` of ``H_p`` (kN/mm, kN, kN mm with the
    powers of mm of ``k``); ``mass`` [3] ``diag(E^T M E)`` (kN s^2/mm, kN s^2 mm); ``volume`` mm^3.
    """

    H: dict
    mass: np.ndarray
    volume: float
    diagnostics: dict = field(default_factory=dict)

    def at(self, p: int, n: np.ndarray) -> np.ndarray:
        """``H_p(n)`` [m, 3, 3] complex at the directions ``n`` [m, 2] (spheres: [m, 6, 6] at [m, 3])."""
        n = np.atleast_2d(np.asarray(n, dtype=float))
        size = self.mass.shape[0]
        out = np.zeros((n.shape[0], size, size), dtype=complex)
        for key, v in self.H[p].items():
            out += np.prod(n ** np.asarray(key)[None, :], axis=1)[:, None, None] * v[None]
        return out


def macro_fields(bs: BlochSystem) -> np.ndarray:
    """``E`` [nd, 3]: the uniform translations and the uniform rotation of the grains (spheres: [nd, 6], the three
    translations and the three rotations, in the DOF kinds' order)."""
    n = 3 if bs.dim == 2 else 6
    return np.stack([bs.kind == i for i in range(n)], axis=1).astype(float)


def condense(bs: BlochSystem, solver: str = "auto") -> Condensed:
    """The static condensation of ``K(k)`` onto :func:`macro_fields` to order ``k^2`` (module docstring).

    ``bs`` must keep the rotations and have ``K_s > 0`` on some contact (``K_0`` then vanishes only on the
    uniform translations).  Disks and spheres: with the rotation columns ``E_w`` [nd, r] (r = 1 or 3) and
    ``Z = R_0 M E_w``, the projection is ``R r = R_0 r - Z (E_w^T M Z)^-1 Z^T r``."""
    t0 = time.perf_counter()
    system = bs.system
    dim = bs.dim
    exp = ex.make_experiment(system, "C_M", "periodic")
    factor = bs.factor_cache(solver).get(exp)      # the long waves' factor when they ran on the same system
    x = Expansion(bs, factor, ~exp.prescribed)
    E = macro_fields(bs)
    K0 = bs.K(np.zeros(dim)).real.tocsr()
    zero = (0,) * dim
    Ew = E[:, dim:]
    Z = x.R0({zero: bs.mass[:, None] * Ew})[zero]
    S = Ew.T @ (bs.mass[:, None] * Z)          # E_w^T M R_0 M E_w: symmetric positive definite (R_0 is)

    def R(X: dict) -> dict:
        Y = x.R0(X)
        return {key: Y[key] - Z @ np.linalg.solve(S, Z.T @ X[key]) for key in X}

    def K(q: int, X: dict) -> dict:
        return {key: K0 @ v for key, v in X.items()} if q == 0 else x.K(q, X)

    E0 = {zero: E}
    V = [{zero: E - R(K(0, E0))[zero]}]
    for p in (1, 2):
        V.append({key: -v for key, v in R(total(*((1, K(q, V[p - q])) for q in range(1, p + 1)))).items()})
    H = {p: total(*((1, inner(E0, K(q, V[p - q]))) for q in range(p + 1))) for p in range(3)}
    diag = {"n_grains": int(system.n_grains), "n_dofs": bs.n_dofs, "solver": factor.solver,
            "n_real_solves": int(x.n_solves), "seconds": time.perf_counter() - t0}
    return Condensed(H=H, mass=bs.mass @ E, volume=bs.volume, diagnostics=diag)


def _directions(n: int = N_DIRECTIONS) -> np.ndarray:
    t = np.pi * np.arange(n) / n
    return np.stack([np.cos(t), np.sin(t)], axis=1)


#: T = diag(1, 1, i): the real form of the generated matrix is T^H K_c T (phi = i phi')
_T = np.diag([1.0, 1.0, 1j])


def real_form(H: np.ndarray) -> np.ndarray:
    """``T^H H T`` [..., 3, 3], ``T = diag(1, 1, i)``: a matrix over ``(U1, U2, W)`` in the generated function's
    coordinates ``(u1, u2, phi')``, ``phi = i phi'`` (real symmetric for a centrosymmetric cell)."""
    return _T.conj().T @ H @ _T


def stiffness_parts(theta: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orders ``k^0, k^1, k^2`` [m, 3, 3] of the Cosserat ``K(k)`` (GPa, real form) at ``k = n``, for the constants
    ``theta`` [13] in :data:`PARAMETERS` order, from the generated function (``rho = 1e15``, ``j = 1``: ``K`` itself).
    ``K(t n)`` is a quadratic polynomial in ``t``: ``K_0 = K(0)``, ``K_1 = (K(n) - K(-n))/2``,
    ``K_2 = (K(n) + K(-n))/2 - K(0)``, exact."""
    C = np.zeros((3, 3))
    C[np.triu_indices(3)] = theta[:6]
    C = C + np.triu(C, 1).T
    B = np.array([[theta[10], theta[11]], [theta[11], theta[12]]])
    f = lambda k: gen.cosserat(C, theta[6:9], theta[9], B, k, 1e15, 1.0)  # noqa: E731
    zero, plus, minus = f(np.zeros_like(n)), f(n), f(-n)
    return zero, 0.5 * (plus - minus), 0.5 * (plus + minus) - zero


def _design(order: int, names: tuple[str, ...], n: np.ndarray) -> np.ndarray:
    """Columns: the order-``order`` part of ``K`` [m*9] for each unit constant of ``names``."""
    offsets, s = {}, 0
    for name, size in PARAMETERS:
        offsets[name] = (s, size)
        s += size
    cols = []
    for name in names:
        o, size = offsets[name]
        for i in range(size):
            theta = np.zeros(s)
            theta[o + i] = 1.0
            cols.append(stiffness_parts(theta, n)[order].reshape(-1))
    return np.stack(cols, axis=1)


@dataclass(frozen=True)
class CosseratConstants:
    """Cosserat constants in the units of ``generated/cosserat_2d.cosserat`` (module docstring).

    ``C_M`` [3, 3] GPa on ``(e11, e22, 2 e12)``; ``F`` [3] GPa ``(F11, F22, F12)``; ``kappa`` GPa; ``B`` [2, 2] kN;
    ``rho`` kg/m^3 (``rho_bar``); ``j`` mm^2; ``determined`` / ``fitted`` the names identified exactly / by least
    squares; ``residual`` the largest relative residual of the orders, ``residuals`` per order ``k^0..k^2``;
    ``stable`` energy and inertia positive definite; ``diagnostics`` sizes and times.
    """

    C_M: np.ndarray
    F: np.ndarray
    kappa: float
    B: np.ndarray
    rho: float
    j: float
    determined: tuple[str, ...]
    fitted: tuple[str, ...]
    residual: float
    residuals: dict
    stable: bool
    diagnostics: dict = field(default_factory=dict)

    @property
    def energy_matrix(self) -> np.ndarray:
        """``[[C, F], [F^T, kappa]]`` [4, 4] GPa: the energy of ``(e11, e22, 2 e12, omega - phi)``."""
        return np.block([[self.C_M, self.F[:, None]], [self.F[None, :], np.array([[self.kappa]])]])

    @property
    def cauchy(self) -> np.ndarray:
        """``C - F F^T / kappa`` [3, 3] GPa: the Cauchy stiffness left when ``phi`` relaxes (``k -> 0``)."""
        return self.C_M - np.outer(self.F, self.F) / self.kappa

    def to_dict(self) -> dict:
        """Strict-JSON-ready (plain lists and numbers)."""
        return {"units": {"C_M": "GPa", "F": "GPa", "kappa": "GPa", "B": "kN", "rho": "kg/m^3", "j": "mm^2"},
                "C_M": self.C_M.tolist(), "F": self.F.tolist(), "kappa": float(self.kappa), "B": self.B.tolist(),
                "rho": float(self.rho), "j": float(self.j), "determined": list(self.determined),
                "fitted": list(self.fitted), "residual": float(self.residual),
                "residuals": {k: float(v) for k, v in self.residuals.items()}, "stable": bool(self.stable),
                "diagnostics": self.diagnostics}


def positive_definite(A: np.ndarray) -> bool:
    """All eigenvalues of the symmetric ``A`` above ``POSITIVE_TOL`` times the largest magnitude (:mod:`.definite`)."""
    from grainmech.runtime.mechanics.definite import positive_definite as definite

    return definite(A, POSITIVE_TOL)


def is_stable(c: CosseratConstants) -> bool:
    """Energy (``energy_matrix`` and ``B``) and inertia (``rho``, ``j``) positive definite."""
    return positive_definite(c.energy_matrix) and positive_definite(c.B) and c.rho > 0 and c.j > 0


def match_constants(cond: Condensed, n_directions: int = N_DIRECTIONS) -> CosseratConstants:
    """The Cosserat constants of a :class:`Condensed` matrix, order by order (module docstring); not refused
    when unstable (``stable`` says)."""
    n = _directions(n_directions)
    target = {p: real_form(cond.at(p, n)).real / cond.volume for p in range(3)}
    imag = max(float(np.abs(real_form(cond.at(p, n)).imag).max() / cond.volume) for p in range(3))
    theta = np.zeros(sum(s for _, s in PARAMETERS))
    offsets = np.cumsum([0] + [s for _, s in PARAMETERS])
    where = {name: slice(offsets[i], offsets[i + 1]) for i, (name, _) in enumerate(PARAMETERS)}
    residuals = {}
    for p in range(3):
        known = stiffness_parts(theta, n)[p].reshape(-1)
        t = target[p].reshape(-1) - known
        A = _design(p, ORDER_UNKNOWNS[p], n)
        sol = np.linalg.lstsq(A, t, rcond=None)[0]
        s = 0
        for name in ORDER_UNKNOWNS[p]:
            size = where[name].stop - where[name].start
            theta[where[name]] = sol[s:s + size]
            s += size
        scale = np.linalg.norm(target[p])
        residuals[f"k{p}"] = float(np.linalg.norm(A @ sol - t) / scale) if scale > 0 else 0.0
    C = np.zeros((3, 3))
    C[np.triu_indices(3)] = theta[where["C_M"]]
    C = C + np.triu(C, 1).T
    b = theta[where["B"]]
    m = cond.mass
    rho = float(m[0] / cond.volume / KG_PER_M3)
    j = float(m[2] / m[0])
    out = CosseratConstants(C_M=C, F=theta[where["F"]].copy(), kappa=float(theta[where["kappa"]][0]),
                            B=np.array([[b[0], b[1]], [b[1], b[2]]]), rho=rho, j=j,
                            determined=("kappa", "B", "rho", "j"), fitted=("F", "C_M"),
                            residual=max(residuals.values()), residuals=residuals, stable=False,
                            diagnostics=dict(cond.diagnostics, imaginary_part=imag, n_directions=int(n_directions)))
    return _replace_stable(out)


def _replace_stable(c: CosseratConstants) -> CosseratConstants:
    from dataclasses import replace

    return replace(c, stable=is_stable(c))


def refusal(c: CosseratConstants) -> str | None:
    """Why ``c`` is not a stable Cosserat continuum (the constant named), or None."""
    if not positive_definite(c.energy_matrix):
        w = np.linalg.eigvalsh(c.energy_matrix)
        return (f"the Cosserat energy [[C, F], [F^T, kappa]] is not positive definite (eigenvalues "
                f"{', '.join(f'{v:.4g}' for v in w)} GPa)")
    if not positive_definite(c.B):
        w = np.linalg.eigvalsh(c.B)
        return (f"the curvature stiffness B is not positive definite (eigenvalues {', '.join(f'{v:.4g}' for v in w)} "
                "kN): the tangential springs soften a rotation gradient more than the rolling stiffness G stiffens it")
    if not (c.rho > 0 and c.j > 0):
        return f"the inertia is not positive definite (rho = {c.rho:.4g} kg/m^3, j = {c.j:.4g} mm^2)"
    return None


def identify_cosserat(assembly=None, *, bloch: BlochSystem | None = None, k_n, k_s, k_ns=0.0, G=0.0,
                      rho=RHO_DEFAULT) -> CosseratConstants:
    """The Cosserat constants of a 2-D periodic assembly (module docstring), or a ValueError naming why not.

    ``assembly`` or a prebuilt ``bloch`` system; ``k_n, k_s, k_ns, G, rho`` as in :func:`.dispersion.dispersion`.
    Refused: a 3-D assembly; no rotations (``K_s = K_ns = G = 0``); no ``K_s`` (the uniform rotation costs nothing,
    ``kappa = 0``); an energy or inertia that is not positive definite.
    """
    if bloch is None:
        if assembly is None:
            raise ValueError("identify_cosserat needs an assembly or a Bloch system")
        if assembly.dim != 2:
            raise ValueError(f"the Cosserat continuum is 2-D (u1, u2, phi); the assembly is {assembly.dim}-D")
        bloch = bloch_system(assembly, k_n=k_n, k_s=k_s, k_ns=k_ns, G=G, rho=rho)
    if bloch.system.dim != 2:
        raise ValueError(f"the Cosserat continuum is 2-D (u1, u2, phi); the assembly is {bloch.system.dim}-D")
    if not bloch.system.rotations:
        raise ValueError("the assembly has no rotations (K_s = K_ns = G = 0 on every contact): there is no "
                         "micro-rotation to identify")
    if bloch.n_acoustic != 2:
        raise ValueError("the Cosserat energy is not positive definite: no contact has K_s > 0, so a uniform rotation "
                         "of the grains costs nothing (kappa = 0)")
    c = match_constants(condense(bloch))
    why = refusal(c)
    if why is not None:
        raise ValueError(f"identify_cosserat: {why}")
    return c


def cosserat_omega(constants: CosseratConstants, wavevectors) -> tuple[np.ndarray, np.ndarray]:
    """``(omega [m, 3] rad/s ascending, modes [m, 3, 3])`` of the Cosserat continuum at ``wavevectors`` [m, 2] 1/mm.

    ``modes[:, :, b]`` is the unit eigenvector of branch ``b`` of ``M^-1/2 K M^-1/2`` over ``(u1, u2, phi')``,
    ``phi = i phi'`` (mass-weighted: its squares are the kinetic-energy shares).  ValueError for unstable
    constants (:func:`refusal`)."""
    why = refusal(constants)
    if why is not None:
        raise ValueError(f"cosserat_omega: {why}")
    k = np.atleast_2d(np.asarray(wavevectors, dtype=float))
    if k.ndim != 2 or k.shape[1] != 2:
        raise ValueError(f"wavevectors must have shape [m, 2] (1/mm), got {list(np.shape(wavevectors))}")
    D = gen.cosserat(constants.C_M, constants.F, constants.kappa, constants.B, k, constants.rho, constants.j)
    w2, V = np.linalg.eigh(D)
    return np.sqrt(np.clip(w2, 0.0, None)), V
