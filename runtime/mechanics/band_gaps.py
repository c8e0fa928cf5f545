"""Band gaps of a sampled spectrum: frequency intervals in which no branch propagates.

A spectrum is sampled as ``omega`` [n_directions, m, nb] rad/s: along each direction (a line of ``m`` wave vectors
from ``k = 0`` to the zone boundary) the ``nb`` lowest branches, ascending at each wave vector.  Sorted branches
are continuous in ``k`` (they cross but never jump), so along the sampled lines the ``b``-th sorted band covers
the interval ``[min omega_b, max omega_b]`` (minimum and maximum over every sampled wave vector), and since
``omega_b <= omega_{b+1}`` at every wave vector the union of the bands ``0..b`` ends at ``max omega_b``.  So a
**complete gap** (no branch at any sampled wave vector of any direction) lies between the bands ``b`` and ``b+1``
exactly when::

    max_{directions, k} omega_b  <  min_{directions, k} omega_{b+1},

and a **directional gap** is the same on one direction's line.  Only the computed bands are seen: a gap is
reported only between two computed bands, never above the highest (``nb`` below the number of DOFs leaves the
rest of the spectrum unknown; a continuum has no branch above its last, which is the top of its spectrum, not a
gap).  NaN frequencies (a continuum with ``omega^2 < 0``: no propagating wave there) are no branch.

**Resolution (decision).**  An edge is the extremum of a band over the samples; between samples the band may
reach further.  Its uncertainty is the band's largest change from the extremal sample to its neighbouring
samples (the next wave vectors on its line and the same wave vector on the neighbouring directions, in the order
given): for a band with one extremum between neighbouring samples, the true extremum lies within that change of
the sampled one.  A gap whose width exceeds the sum of its two edges' uncertainties is ``resolved``; a narrower
one may be a sampling artefact and says so.

:func:`compare` sets a continuum's predicted gaps beside the assembly's: each discrete gap matched with the model
gap overlapping it most (edges and widths, relative), the discrete gaps no model gap overlaps (``missed``) and
the model gaps that overlap no discrete gap (``spurious``), below the lower of the two spectra's tops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gap:
    """One gap between the sorted bands ``below`` and ``below + 1``: ``lower`` (the top of band ``below``) and
    ``upper`` (the bottom of the next) rad/s, each with its sampling uncertainty (module docstring)."""

    below: int
    lower: float
    upper: float
    lower_uncertainty: float
    upper_uncertainty: float

    @property
    def width(self) -> float:
        return self.upper - self.lower

    @property
    def resolved(self) -> bool:
        """Wider than the sum of its edges' uncertainties: not a sampling artefact."""
        return self.width > self.lower_uncertainty + self.upper_uncertainty

    def to_dict(self) -> dict:
        return {"between_bands": [self.below, self.below + 1], "lower_rad_s": self.lower, "upper_rad_s": self.upper,
                "width_rad_s": self.width, "relative_width": self.width / (0.5 * (self.lower + self.upper)),
                "lower_uncertainty_rad_s": self.lower_uncertainty, "upper_uncertainty_rad_s": self.upper_uncertainty,
                "resolved": self.resolved}


def _check(omega) -> np.ndarray:
    try:
        w = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("omega must be a numeric array [n_directions, m, n_branches] in rad/s") from None
    if w.ndim == 2:
        w = w[None]
    if w.ndim != 3 or min(w.shape) < 1:
        raise ValueError(f"omega must have shape [n_directions, m, n_branches] (or [m, n_branches] for one line), "
                         f"got {list(np.shape(omega))}")
    if np.any(np.isinf(w)) or np.any(w < 0):
        raise ValueError("omega must hold finite non-negative frequencies (NaN where no wave propagates)")
    with np.errstate(invalid="ignore"):
        if np.any(np.diff(w, axis=2) < 0):
            raise ValueError("omega must be ascending over the branches at each wave vector (sorted bands)")
    return w


def _edge(band: np.ndarray, which: str) -> tuple[float, float]:
    """``(extremum, uncertainty)`` of one band [n_directions, m] (``which`` 'max' or 'min'), NaN ignored."""
    pick = np.nanargmax if which == "max" else np.nanargmin
    flat = int(pick(band))
    d, i = np.unravel_index(flat, band.shape)
    value = float(band[d, i])
    near = []
    for dd, ii in ((d, i - 1), (d, i + 1), (d - 1, i), (d + 1, i)):
        if 0 <= dd < band.shape[0] and 0 <= ii < band.shape[1] and np.isfinite(band[dd, ii]):
            near.append(abs(float(band[dd, ii]) - value))
    return value, (max(near) if near else 0.0)


def gaps(omega) -> list[Gap]:
    """The complete gaps of a sampled spectrum ``omega`` [n_directions, m, nb] (or one line [m, nb]) rad/s,
    ascending (module docstring): between consecutive computed bands, over every sampled wave vector."""
    w = _check(omega)
    alive = [b for b in range(w.shape[2]) if np.any(np.isfinite(w[..., b]))]
    out = []
    for lo, hi in zip(alive[:-1], alive[1:]):
        top, top_unc = _edge(w[..., lo], "max")
        bottom, bottom_unc = _edge(w[..., hi], "min")
        if bottom > top:
            out.append(Gap(lo, top, bottom, top_unc, bottom_unc))
    return out


def directional_gaps(omega) -> list[list[Gap]]:
    """The gaps along each direction separately: one list per direction of ``omega`` [n_directions, m, nb]."""
    w = _check(omega)
    return [gaps(w[d:d + 1]) for d in range(w.shape[0])]


def top(omega) -> float:
    """The highest sampled frequency of the spectrum (rad/s): above it the sampled bands say nothing."""
    w = _check(omega)
    return float(np.nanmax(w))


def _overlap(a: Gap, b: Gap) -> float:
    return min(a.upper, b.upper) - max(a.lower, b.lower)


def compare(discrete: list[Gap], model: list[Gap], ceiling: float) -> dict:
    """The model's gaps against the discrete ones, below ``ceiling`` rad/s (the lower of the two spectra's tops).

    Returns ``{"matched": [...], "missed": [...], "spurious": [...]}``: each matched pair with both gaps, the
    relative errors of the model's edges and its width ratio; ``missed`` the discrete gaps that no model gap
    overlaps, ``spurious`` the model gaps that overlap no discrete gap."""
    disc = [g for g in discrete if g.lower < ceiling]
    mod = [g for g in model if g.lower < ceiling]
    matched, missed, used = [], [], set()
    for g in disc:
        cands = [(j, _overlap(g, h)) for j, h in enumerate(mod) if _overlap(g, h) > 0]
        if not cands:
            missed.append(g.to_dict())
            continue
        j = max(cands, key=lambda c: c[1])[0]
        used.add(j)
        h = mod[j]
        matched.append({"discrete": g.to_dict(), "model": h.to_dict(),
                        "lower_relative_error": (h.lower - g.lower) / g.lower,
                        "upper_relative_error": (h.upper - g.upper) / g.upper,
                        "width_ratio": h.width / g.width})
    spurious = [h.to_dict() for j, h in enumerate(mod) if j not in used and not any(_overlap(g, h) > 0 for g in disc)]
    return {"ceiling_rad_s": float(ceiling), "matched": matched, "missed": missed, "spurious": spurious}
