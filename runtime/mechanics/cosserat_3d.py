"""A 3-D Cosserat (micropolar) continuum identified from a sphere assembly by exact condensation.

The 3-D sibling of :mod:`.cosserat` (whose docstring is the method).  The continuum (``derive/cosserat_3d.py``
-> ``generated/cosserat_3d.py``): displacement ``u`` [3], micro-rotation ``phi`` [3], energy::

    W = 1/2 e.C.e + r.F.e + 1/2 r.kappa.r + 1/2 phi_i,j B_ijkl phi_k,l,   r = omega(u) - phi,

``e`` Voigt ``(e11, e22, e33, 2 e23, 2 e13, 2 e12)``, ``omega_i = 1/2 eps_ijk u_k,j``, ``phi_i,j`` row-major, and
kinetic energy ``1/2 rho |u_t|^2 + 1/2 rho j |phi_t|^2`` (a sphere's ``I = 2/5 m R^2`` about every axis).

**Condensation** (:func:`.cosserat.condense`, the same code in both dimensions): the Bloch matrix of the sphere
cell onto the six macro fields (three uniform translations, three uniform rotations), ``H(eps n) = H_0 + eps H_1
+ eps^2 H_2`` [6, 6], each ``H_p`` a polynomial of degree ``p`` in ``n = (n1, n2, n3)``.

**Matching order by order** (``K_c`` from the generated function at unit constants; ``H / V``)::

    k^0:  rotation block:             kappa [3, 3]                   (determined: 6 numbers)
    k^1:  translation-rotation block: F [3, 6]                       (fitted: 27 coefficients, F has 18; the
          part skew in (u_p, k_j) is kappa's, through omega)
    k^2:  translation block:          C [6, 6] with F, kappa above   (fitted: 36 coefficients, C has 21)
          rotation block:             B [9, 9]                       (determined: 36 coefficients)

and ``rho = sum m / V``, ``rho j = sum I / V``.  Only the part of ``B_ijkl`` symmetric under ``j <-> l`` enters
a plane wave (derive/cosserat_3d.py), so ``B`` is identified as that part, the projection
``(B_ijkl + B_ilkj)/2`` of the least-squares solution: the form ``sum_c D_ik l_j l_l / V`` of a sum over contacts.
``residuals[order]`` is ``|K_c - H/V| / |H/V|`` of that order over :data:`DIRECTIONS` (all 6x6 entries, real form
``phi = i phi'``), ``residual`` the largest; what the Cosserat form has no term for (``H_1`` on the diagonal
blocks, ``H_2`` between translation and rotation: odd under ``x -> -x``) is left there.

**Stability.**  ``stable``: ``[[C, F^T], [F, kappa]]`` [9, 9] (the energy of ``(e, r)``) and ``B`` [9, 9] positive
definite, ``rho, j > 0``.  On the simple cubic lattice of touching spheres (diameter ``d``, ``R = d/2``) the
contact sum gives ``B[(i a), (k a)] = (G_t n n + (G - K_s R^2)(I - n n))_ik / d`` for the bonds along axis ``a``
(``n = e_a``) and 0 elsewhere: as on the disks' hexagonal lattice, ``G = 0`` makes ``B`` indefinite (a rotation
gradient slides the tangential springs, which the rolling stiffness must exceed: ``G > K_s R^2``), and the
twisting stiffness ``G_t > 0`` is needed as well; ``kappa = (2 K_s / d) I``, ``F = 0`` (cubic).  The numbers of
other cells are the identification's; :func:`identify_cosserat_3d` refuses an unstable result by name.

Units as the generated function's: C, F, kappa GPa; B kN; rho kg/m^3; j mm^2; k 1/mm; omega rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from grainmech.generated import cosserat_3d as gen
from grainmech.runtime.bounds import finite_result
from grainmech.runtime.mechanics.cosserat import Condensed, condense, positive_definite
from grainmech.runtime.mechanics.dispersion import KG_PER_M3, RHO_DEFAULT, BlochSystem, bloch_system

#: directions at which the orders are matched: the 13 symmetry axes of the cube and three general ones (those of
#: wave_models_3d.DIRECTIONS_3D), enough for the 10 cubic monomials a k^2 term of three components has
DIRECTIONS = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1),
              (1, 1, 1), (1, 1, -1), (1, -1, 1), (-1, 1, 1), (1, 2, 3), (3, -1, 2), (-2, 1, 4))
#: the Cosserat constants in the order of the generated function's arguments, with their sizes (symmetric
#: matrices by their upper triangle, row by row)
PARAMETERS = (("C_M", 21), ("F", 18), ("kappa", 6), ("B", 45))
#: which constants each order of k determines (the others of that order are those of lower orders)
ORDER_UNKNOWNS = {0: ("kappa",), 1: ("F",), 2: ("C_M", "B")}
#: T = diag(1, 1, 1, i, i, i): the real form of the generated matrix is T^H K_c T (phi = i phi')
_T = np.diag([1.0, 1.0, 1.0, 1j, 1j, 1j])


def _where() -> dict:
    offsets = np.cumsum([0] + [s for _, s in PARAMETERS])
    return {name: slice(int(offsets[i]), int(offsets[i + 1])) for i, (name, _) in enumerate(PARAMETERS)}


def _symmetric(values: np.ndarray, n: int) -> np.ndarray:
    """The symmetric ``n x n`` matrix whose upper triangle (row by row) is ``values``."""
    M = np.zeros((n, n))
    M[np.triu_indices(n)] = values
    return M + np.triu(M, 1).T


def unpack(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(C_M [6, 6], F [3, 6], kappa [3, 3], B [9, 9])`` of the constants ``theta`` [90] in :data:`PARAMETERS` order."""
    w = _where()
    return (_symmetric(theta[w["C_M"]], 6), theta[w["F"]].reshape(3, 6), _symmetric(theta[w["kappa"]], 3),
            _symmetric(theta[w["B"]], 9))


def unit_directions() -> np.ndarray:
    """:data:`DIRECTIONS` as unit vectors [16, 3]."""
    n = np.asarray(DIRECTIONS, dtype=float)
    return n / np.linalg.norm(n, axis=1)[:, None]


def real_form(H: np.ndarray) -> np.ndarray:
    """``T^H H T`` [..., 6, 6], ``T = diag(1, 1, 1, i, i, i)``: a matrix over ``(U, W)`` in the generated function's
    coordinates ``(u, phi')``, ``phi = i phi'`` (real symmetric for a centrosymmetric cell)."""
    return _T.conj().T @ H @ _T


def stiffness_parts(theta: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The orders ``k^0, k^1, k^2`` [m, 6, 6] of the Cosserat ``K(k)`` (GPa, real form) at ``k = n`` [m, 3] for the
    constants ``theta`` [90], from the generated function (``rho = 1e15``, ``j = 1``: ``K`` itself); ``K(t n)`` is
    quadratic in ``t``, so ``K_1 = (K(n) - K(-n))/2`` and ``K_2 = (K(n) + K(-n))/2 - K(0)`` are exact."""
    C, F, kappa, B = unpack(theta)
    f = lambda k: gen.cosserat(C, F, kappa, B, k, 1e15, 1.0)  # noqa: E731
    zero, plus, minus = f(np.zeros_like(n)), f(n), f(-n)
    return zero, 0.5 * (plus - minus), 0.5 * (plus + minus) - zero


def _design(order: int, names: tuple[str, ...], n: np.ndarray) -> np.ndarray:
    """Columns: the order-``order`` part of ``K`` [m*36] for each unit constant of ``names``."""
    w = _where()
    size = w[PARAMETERS[-1][0]].stop
    cols = []
    for name in names:
        for i in range(w[name].start, w[name].stop):
            theta = np.zeros(size)
            theta[i] = 1.0
            cols.append(stiffness_parts(theta, n)[order].reshape(-1))
    return np.stack(cols, axis=1)


def symmetrise_curvature(B: np.ndarray) -> np.ndarray:
    """``(B_ijkl + B_ilkj)/2`` [9, 9] (row-major ``(i, j)``, ``(k, l)``): the part of ``B`` a plane wave sees."""
    T = np.asarray(B, dtype=float).reshape(3, 3, 3, 3)
    return (0.5 * (T + T.transpose(0, 3, 2, 1))).reshape(9, 9)


@dataclass(frozen=True)
class CosseratConstants3D:
    """3-D Cosserat constants in the units of ``generated/cosserat_3d.cosserat`` (module docstring).

    ``C_M`` [6, 6] GPa (Voigt); ``F`` [3, 6] GPa; ``kappa`` [3, 3] GPa; ``B`` [9, 9] kN over ``phi_i,j`` row-major;
    ``rho`` kg/m^3 (``rho_bar``); ``j`` mm^2; ``determined`` / ``fitted`` the names identified exactly / by least
    squares; ``residual`` the largest relative residual of the orders, ``residuals`` per order ``k^0..k^2``;
    ``stable`` energy and inertia positive definite; ``diagnostics`` sizes and times.
    """

    C_M: np.ndarray
    F: np.ndarray
    kappa: np.ndarray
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
        """``[[C, F^T], [F, kappa]]`` [9, 9] GPa: the energy of ``(e, omega - phi)``."""
        return np.block([[self.C_M, self.F.T], [self.F, self.kappa]])

    @property
    def cauchy(self) -> np.ndarray:
        """``C - F^T kappa^-1 F`` [6, 6] GPa: the Cauchy stiffness left when ``phi`` relaxes (``k -> 0``)."""
        return self.C_M - self.F.T @ np.linalg.solve(self.kappa, self.F)

    def to_dict(self) -> dict:
        """Strict-JSON-ready (plain lists and numbers)."""
        return {"units": {"C_M": "GPa", "F": "GPa", "kappa": "GPa", "B": "kN", "rho": "kg/m^3", "j": "mm^2"},
                "C_M": self.C_M.tolist(), "F": self.F.tolist(), "kappa": self.kappa.tolist(), "B": self.B.tolist(),
                "rho": float(self.rho), "j": float(self.j), "determined": list(self.determined),
                "fitted": list(self.fitted), "residual": float(self.residual),
                "residuals": {k: float(v) for k, v in self.residuals.items()}, "stable": bool(self.stable),
                "diagnostics": self.diagnostics}


def is_stable(c: CosseratConstants3D) -> bool:
    """Energy (``energy_matrix`` and ``B``) and inertia (``rho``, ``j``) positive definite."""
    return positive_definite(c.energy_matrix) and positive_definite(c.B) and c.rho > 0 and c.j > 0


def match_constants(cond: Condensed) -> CosseratConstants3D:
    """The 3-D Cosserat constants of a condensed sphere cell, order by order (module docstring); not refused when
    unstable (``stable`` says)."""
    if cond.mass.shape != (6,):
        raise ValueError(f"a 3-D Cosserat match needs the condensation of a sphere cell onto 6 macro fields, got "
                         f"{cond.mass.shape[0]}")
    n = unit_directions()
    H = {p: real_form(cond.at(p, n)) / cond.volume for p in range(3)}
    imag = max(float(np.abs(H[p].imag).max()) for p in range(3))
    w = _where()
    theta = np.zeros(w[PARAMETERS[-1][0]].stop)
    residuals = {}
    for p in range(3):
        target = H[p].real.reshape(-1)
        t = target - stiffness_parts(theta, n)[p].reshape(-1)
        A = _design(p, ORDER_UNKNOWNS[p], n)
        sol = np.linalg.lstsq(A, t, rcond=None)[0]
        s = 0
        for name in ORDER_UNKNOWNS[p]:
            size = w[name].stop - w[name].start
            theta[w[name]] = sol[s:s + size]
            s += size
        scale = np.linalg.norm(target)
        residuals[f"k{p}"] = float(np.linalg.norm(A @ sol - t) / scale) if scale > 0 else 0.0
        # a non-finite condensation (never expected from a finite Bloch matrix) is an error, never constants; checked
        # per order, before the next order hands these constants to the generated function (whose own check would
        # name its argument, not the condensation)
        found = dict(zip(("C_M", "F", "kappa", "B"), unpack(theta)))
        finite_result("cosserat_3d constants", {name: found[name] for name in ORDER_UNKNOWNS[p]},
                      f"{cond.diagnostics.get('n_grains', '?')} spheres")
    C, F, kappa, B = unpack(theta)
    m = cond.mass
    out = CosseratConstants3D(C_M=C, F=F, kappa=kappa, B=symmetrise_curvature(B),
                              rho=float(m[0] / cond.volume / KG_PER_M3), j=float(m[3] / m[0]),
                              determined=("kappa", "B", "rho", "j"), fitted=("F", "C_M"),
                              residual=max(residuals.values()), residuals=residuals, stable=False,
                              diagnostics=dict(cond.diagnostics, imaginary_part=imag, n_directions=int(n.shape[0])))
    return replace(out, stable=is_stable(out))


def _eigenvalues(A: np.ndarray, unit: str) -> str:
    return f"eigenvalues {', '.join(f'{v:.4g}' for v in np.linalg.eigvalsh(A))} {unit}"


def refusal(c: CosseratConstants3D) -> str | None:
    """Why ``c`` is not a stable 3-D Cosserat continuum (the constant named), or None."""
    if not positive_definite(c.energy_matrix):
        return f"the Cosserat energy [[C, F^T], [F, kappa]] is not positive definite ({_eigenvalues(c.energy_matrix, 'GPa')})"
    if not positive_definite(c.B):
        return (f"the curvature stiffness B is not positive definite ({_eigenvalues(c.B, 'kN')}): the tangential "
                "springs soften a rotation gradient more than the rolling stiffness G (and the twisting G_t) stiffen it")
    if not (c.rho > 0 and c.j > 0):
        return f"the inertia is not positive definite (rho = {c.rho:.4g} kg/m^3, j = {c.j:.4g} mm^2)"
    return None


def identify_cosserat_3d(assembly=None, *, bloch: BlochSystem | None = None, k_n, k_s, G=0.0, G_t=None,
                         rho=RHO_DEFAULT) -> CosseratConstants3D:
    """The 3-D Cosserat constants of a periodic sphere assembly (module docstring), or a ValueError naming why not.

    ``assembly`` or a prebuilt ``bloch`` system; ``k_n, k_s, G, G_t, rho`` as in :func:`.dispersion.bloch_system`.
    Refused: a 2-D assembly; no rotations (``K_s = G = G_t = 0``); no ``K_s`` (a uniform rotation costs nothing,
    ``kappa = 0``); an energy or inertia that is not positive definite.
    """
    if bloch is None:
        if assembly is None:
            raise ValueError("identify_cosserat_3d needs an assembly or a Bloch system")
        if assembly.dim != 3:
            raise ValueError(f"the 3-D Cosserat continuum is for spheres (u, phi with 3 components each); the "
                             f"assembly is {assembly.dim}-D: use cosserat.identify_cosserat")
        bloch = bloch_system(assembly, k_n=k_n, k_s=k_s, G=G, G_t=G_t, rho=rho)
    if bloch.system.dim != 3:
        raise ValueError(f"the 3-D Cosserat continuum is for spheres; the assembly is {bloch.system.dim}-D")
    if not bloch.system.rotations:
        raise ValueError("the assembly has no rotations (K_s = G = G_t = 0 on every contact): there is no "
                         "micro-rotation to identify")
    if bloch.n_acoustic != 3:
        raise ValueError("the Cosserat energy is not positive definite: no contact has K_s > 0, so a uniform rotation "
                         "of the spheres costs nothing (kappa = 0)")
    c = match_constants(condense(bloch))
    why = refusal(c)
    if why is not None:
        raise ValueError(f"identify_cosserat_3d: {why}")
    return c


def cosserat_omega_3d(constants: CosseratConstants3D, wavevectors) -> tuple[np.ndarray, np.ndarray]:
    """``(omega [m, 6] rad/s ascending, modes [m, 6, 6])`` of the 3-D Cosserat continuum at ``wavevectors`` [m, 3]
    1/mm; ``modes[:, :, b]`` the unit eigenvector of branch ``b`` of ``M^-1/2 K M^-1/2`` over ``(u, phi')``,
    ``phi = i phi'``.  ValueError for unstable constants (:func:`refusal`)."""
    why = refusal(constants)
    if why is not None:
        raise ValueError(f"cosserat_omega_3d: {why}")
    k = np.asarray(wavevectors, dtype=float)
    if k.ndim != 2 or k.shape[1] != 3:
        raise ValueError(f"wavevectors must have shape [m, 3] (1/mm), got {list(np.shape(wavevectors))}")
    D = gen.cosserat(constants.C_M, constants.F, constants.kappa, constants.B, k, constants.rho, constants.j)
    w2, V = np.linalg.eigh(D)
    return np.sqrt(np.clip(w2, 0.0, None)), V
