"""Labels of the three long-wave acoustic branches of a sphere cell: longitudinal by polarisation, transverse pair
by its mean.

:meth:`grainmech.runtime.mechanics.longwave.LongWave.coefficients` returns ``c``, ``d`` of the three acoustic
branches along ``n`` in ascending ``c``.  In an isotropic packing the two transverse branches are degenerate on
average: a finite cell splits them by its own disorder, and the lower of the two is the lower of two scattered
values, so a label "T1 = the slower" is biased low (and "T2" high) by half the split, and the bias falls with N
as the split does; its size law then describes the scatter, not the material.  Decision (docs/dispersion.md, "3-D
labels of the acoustic branches"):

* ``L`` is the branch whose polarisation (the eigenvector ``a`` of the Christoffel matrix ``H_2(n)``, in the order
  of ``coefficients``) is most nearly along ``n``: the largest longitudinal share ``|n . a|^2`` (the first, i.e.
  the slower, on a tie);
* ``T`` is the mean of the other two, ``c_T = (c_a + c_b) / 2``, ``d_T = (d_a + d_b) / 2``.

The mean is what stays well defined when the split goes to zero: ``c_a + c_b`` is the trace of ``H_2`` on the
transverse eigenspace, and in ``d_a + d_b`` the coupling of the pair through the ``k^3`` term,
``+-|a_b^H H_3 a_a|^2 / (h_a - h_b)``, cancels (it enters the two branches with opposite signs and diverges as the
split closes), so ``d_T`` equals the trace of the degenerate level's ``k^4`` matrix up to the split's share of the
inertia term.  Labelling the pair by polarisation instead (T polarised nearest a fixed axis) is unbiased but keeps
that diverging coupling in each member's value, a heavy-tailed scatter with no bound.  The split itself,
``|c_a - c_b|``, is reported beside them.
"""

from __future__ import annotations

import numpy as np

#: the labels of the coefficients :func:`labelled_coefficients` returns, in order (as the disks' branch 1 and 2)
BRANCHES = ("T", "L")
#: the rule, in words, for the outputs
LABELLING = ("L: the branch whose Christoffel eigenvector is most nearly along the direction (largest |n.a|^2); "
             "T: the mean of the other two (the transverse pair, degenerate on average in an isotropic packing; "
             "not sorted by c)")


def label_branches(c, d, share) -> dict:
    """``c``, ``d`` [m, 3] of three branches and their longitudinal shares ``share`` [m, 3] (each in ``[0, 1]``) ->
    ``{"c": [m, 2], "d": [m, 2]}`` in the order of :data:`BRANCHES` (T the mean of the pair, L the branch of the
    largest share, the first on a tie), ``"longitudinal_branch"`` [m] (its index in the input),
    ``"longitudinal_share"`` [m] and ``"transverse_split_c"`` [m] (``|c_a - c_b|`` of the pair, GPa)."""
    c, d, share = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (c, d, share))
    if not (c.shape == d.shape == share.shape and c.ndim == 2 and c.shape[1] == 3):
        raise ValueError(f"label_branches needs c, d, share of one shape [m, 3], got {list(c.shape)}, "
                         f"{list(d.shape)}, {list(share.shape)}")
    if not np.all(np.isfinite(share)) or np.any(share < -1e-12) or np.any(share > 1 + 1e-12):
        raise ValueError("longitudinal shares must be finite numbers in [0, 1]")
    rows = np.arange(c.shape[0])
    iL = np.argmax(share, axis=1)                     # argmax returns the first of equal maxima
    pair = np.array([[j for j in range(3) if j != i] for i in iL]).reshape(-1, 2)
    cT = c[rows[:, None], pair]
    dT = d[rows[:, None], pair]
    return {"c": np.stack([cT.mean(axis=1), c[rows, iL]], axis=1),
            "d": np.stack([dT.mean(axis=1), d[rows, iL]], axis=1),
            "longitudinal_branch": iL, "longitudinal_share": share[rows, iL],
            "transverse_split_c": np.abs(cT[:, 1] - cT[:, 0])}


def longitudinal_shares(lw, n) -> np.ndarray:
    """``|n . a_i|^2`` [m, 3] of the eigenvectors ``a_i`` of the Christoffel matrix ``H_2(n)`` of ``lw`` (a
    :class:`~grainmech.runtime.mechanics.longwave.LongWave` of spheres) at the unit directions ``n`` [m, 3], in
    the ascending order of :meth:`~grainmech.runtime.mechanics.longwave.LongWave.coefficients` (the same Hermitian
    matrix, the same ``eigh``)."""
    from grainmech.runtime.mechanics.longwave import evaluate, unit_directions

    n = unit_directions(n, 3)
    H2 = evaluate(lw.H2, n)
    _, a = np.linalg.eigh(0.5 * (H2 + np.conj(np.swapaxes(H2, -1, -2))))
    return np.abs(np.einsum("mk,mki->mi", n, a)) ** 2


def labelled_coefficients(lw, directions) -> dict:
    """:func:`label_branches` of the long waves ``lw`` (spheres) along ``directions`` [m, 3] (any nonzero
    lengths), with the three branches as ``coefficients`` gives them (``"c_sorted"``, ``"d_sorted"`` [m, 3],
    ascending ``c``) and their ``"shares"`` [m, 3]."""
    from grainmech.runtime.mechanics.longwave import unit_directions

    if lw.dim != 3:
        raise ValueError("labelled_coefficients labels the three acoustic branches of spheres; disks have two "
                         "(branch 1 and 2 by ascending c)")
    n = unit_directions(directions, 3)
    c, d = lw.coefficients(n)
    share = longitudinal_shares(lw, n)
    out = label_branches(c, d, share)
    out.update(c_sorted=c, d_sorted=d, shares=share)
    return out
