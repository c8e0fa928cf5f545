"""Drawings of assemblies as in Figures 3 and 4 of the paper (``grainmech plot-assembly``, the report's figures).

Disks, the contact network (lines between centres; a contact that crosses the
cell edge is drawn from each of its grains to the other's periodic image), the
unit cell outline, and the boundary grains of the ``paper`` boundary mode
highlighted: the assembly's own boundary set where it has one, else the grains
with a contact crossing the cell edge (conventions, Section 3.2); their neighbours,
the free grains and the rattlers apart.  A legend names every colour and line.

A sphere assembly (3-D) is drawn by :func:`plot_assembly_3d`: a 3-D scatter of the sphere
centres, marker areas proportional to R^2 (markers are not to the scale of the axes), with the
same colours, the contact network and the edges of the periodic cell.

matplotlib is the optional ``plot`` extra; it is imported only when drawing.
"""

from __future__ import annotations

import numpy as np


def boundary_grains(assembly, contacts) -> np.ndarray:
    """[n] bool: the assembly's own boundary set, else grains with a contact crossing the cell edge."""
    from grainmech.runtime.mechanics.contacts import crossing_grains

    if assembly.boundary is not None:
        return np.asarray(assembly.boundary, dtype=bool)
    return crossing_grains(contacts, assembly.n_grains)


#: colours of the drawing, one per kind of element (the legend names each)
COLOURS = {"boundary": (0.55, 0.62, 0.80, 1.0), "neighbour": (0.80, 0.72, 0.50, 1.0), "free": (0.85, 0.85, 0.85, 1.0),
           "rattler": (1.0, 1.0, 1.0, 1.0), "contact": "firebrick", "cell": "k"}


#: the words of the drawing in each dimension: the grains' noun, the legend's label of each role
#: (boundary, neighbour, free, rattler), the rattler rule (fewest contacts of a load-bearing grain),
#: the cell's line width and where the legend sits below the axes
VIEWS = {
    2: dict(noun="grains", min_contacts=2, cell_lw=1.2, below=-0.12,
            labels=("boundary grains (fixed or moved as the load case says)",
                    "neighbours of boundary grains (moved by eq. 3)", "free grains (equilibrium)",
                    "rattlers (< 2 contacts, removed)")),
    3: dict(noun="spheres", min_contacts=3, cell_lw=1.0, below=-0.04,
            labels=("boundary spheres (contact crossing the cell edge)", "neighbours of boundary spheres",
                    "free spheres", "rattlers (< 3 contacts, removed)")),
}


def plot_assembly(assembly, ax=None, *, contacts=True, boundary=True, rattlers=True, title=None, legend=True):
    """Draw ``assembly`` on a matplotlib axis (a new figure if ``ax`` is None); returns the axis.

    ``contacts``: True (find them), False, or a :class:`grainmech.runtime.mechanics.contacts.Contacts`.
    ``boundary``: colour the boundary grains (see :func:`boundary_grains`) and, apart, their
    neighbours (the grains of Section 3.2 moved in the C^m and A experiments); the rest are free.
    ``rattlers``: draw grains with fewer than 2 contacts hollow.
    ``legend``: a legend naming every colour, line and line style drawn.
    A 3-D assembly goes to :func:`plot_assembly_3d` (``ax`` must then be a 3-D axis).
    """
    if assembly.dim == 3:
        return plot_assembly_3d(assembly, ax, contacts=contacts, boundary=boundary, rattlers=rattlers, title=title,
                                legend=legend)
    import matplotlib

    if ax is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.patches import Polygon

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 7))
    x, R, cell, n = assembly.centres, assembly.radii, assembly.cell, assembly.n_grains
    c = _contacts_of(assembly, contacts)
    roles = _roles(assembly, c, boundary, rattlers)
    d = 2.0 * R
    ax.add_collection(EllipseCollection(d, d, np.zeros(n), units="xy", offsets=x, offset_transform=ax.transData,
                                        facecolors=_faces(*roles), edgecolors="0.3", linewidths=0.5, zorder=1))
    drawn_contacts = contacts is not False and c.n_contacts > 0
    if drawn_contacts:
        ax.add_collection(LineCollection(_contact_segments(x, c), colors=COLOURS["contact"], linewidths=0.8,
                                         zorder=2))
    corners = np.array([[0.0, 0.0], cell[:, 0], cell[:, 0] + cell[:, 1], cell[:, 1]])
    ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=COLOURS["cell"], linewidth=1.2, linestyle="--",
                         zorder=3))
    lo = np.minimum(corners.min(0), (x - R[:, None]).min(0))
    hi = np.maximum(corners.max(0), (x + R[:, None]).max(0))
    pad = 0.05 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    _annotate(ax, assembly, c, roles, drawn_contacts, title, legend)
    return ax


def _contacts_of(assembly, contacts):
    """The contacts to draw: ``contacts`` itself if it is a Contacts, else those found in ``assembly``."""
    from grainmech.runtime.mechanics.contacts import Contacts, find_contacts

    return contacts if isinstance(contacts, Contacts) else find_contacts(assembly.centres, assembly.radii,
                                                                         assembly.cell)


def _roles(assembly, c, boundary: bool, rattlers: bool):
    """``(boundary, neighbours, rattlers)`` [n] bool masks of the drawing (rattlers by the rule of :data:`VIEWS`)."""
    from grainmech.runtime.mechanics.contacts import rattlers as find_rattlers

    n = assembly.n_grains
    bnd = boundary_grains(assembly, c) if boundary else np.zeros(n, dtype=bool)
    nbr = np.zeros(n, dtype=bool)
    if boundary and c.n_contacts:
        touch = bnd[c.a] | bnd[c.b]
        nbr[c.a[touch]] = True
        nbr[c.b[touch]] = True
        nbr &= ~bnd
    rat = (find_rattlers(c, n, min_contacts=VIEWS[assembly.dim]["min_contacts"]) if rattlers
           else np.zeros(n, dtype=bool))
    return bnd, nbr, rat


def _faces(bnd: np.ndarray, nbr: np.ndarray, rat: np.ndarray) -> np.ndarray:
    """[n, 4] RGBA face colour of each grain: its role's colour (a rattler above a boundary grain above a neighbour)."""
    face = np.tile(np.array([COLOURS["free"]]), (bnd.shape[0], 1))
    face[nbr] = COLOURS["neighbour"]
    face[bnd] = COLOURS["boundary"]
    face[rat] = COLOURS["rattler"]
    return face


def _contact_segments(x: np.ndarray, c) -> np.ndarray:
    """[nc + k, 2, dim] line segments of the contacts: centre of ``a`` to ``a + l``, and for each of the ``k``
    contacts crossing the cell edge the other half, from ``b`` back to ``a``'s image."""
    cross = np.any(c.shift != 0.0, axis=1)
    return np.concatenate([np.stack([x[c.a], x[c.a] + c.l], 1),
                           np.stack([x[c.b[cross]], x[c.b[cross]] - c.l[cross]], 1)])


def _annotate(ax, assembly, c, roles, drawn_contacts: bool, title, legend: bool) -> None:
    """Axis labels (mm), the title (``title``, else the counts of grains, contacts and boundary grains) and
    the legend of both views."""
    view, (bnd, nbr, rat) = VIEWS[assembly.dim], roles
    ax.set_xlabel("x1 [mm]")
    ax.set_ylabel("x2 [mm]")
    if assembly.dim == 3:
        ax.set_zlabel("x3 [mm]")
    noun = view["noun"]
    ax.set_title(title if title is not None else
                 f"{assembly.name}: {assembly.n_grains} {noun}, {c.n_contacts} contacts, {int(bnd.sum())} boundary "
                 f"{noun}")
    if legend:
        masks = (bnd, nbr, ~(bnd | nbr | rat), rat)
        _legend(ax, tuple(zip(("boundary", "neighbour", "free", "rattler"), view["labels"], masks)), drawn_contacts,
                cell_lw=view["cell_lw"], below=view["below"])


def _legend(ax, roles, drawn_contacts: bool, cell_lw: float, below: float) -> None:
    """The legend of both views: one patch per role present (``(colour key, label, mask)``), the contacts, the cell."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=COLOURS[key], edgecolor="0.3", label=label) for key, label, mask in roles if mask.any()]
    if drawn_contacts:
        handles.append(Line2D([], [], color=COLOURS["contact"], lw=0.8, label="contacts (branch vectors)"))
    handles.append(Line2D([], [], color=COLOURS["cell"], lw=cell_lw, ls="--", label="periodic cell"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, below), fontsize=7, ncol=2, frameon=False)


def plot_assembly_3d(assembly, ax=None, *, contacts=True, boundary=True, rattlers=True, title=None, legend=True):
    """Draw a sphere assembly on a matplotlib 3-D axis (a new figure if ``ax`` is None); returns the axis.

    Sphere centres as a scatter, marker area proportional to ``R^2`` (not to the axes' scale), coloured
    as in 2-D (boundary, neighbours, free, rattlers: fewer than 3 contacts, the 3-D rule of the
    experiments); contacts as lines (a crossing contact drawn from each end towards the other's
    image); the 12 edges of the periodic cell dashed.
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    if ax is None:
        fig = plt.figure(figsize=(7, 7))
        ax = fig.add_subplot(projection="3d")
    x, R, cell, n = assembly.centres, assembly.radii, assembly.cell, assembly.n_grains
    c = _contacts_of(assembly, contacts)
    roles = _roles(assembly, c, boundary, rattlers)
    size = 150.0 * (R / R.max()) ** 2 * min(1.0, (200.0 / n) ** (2.0 / 3.0)) + 2.0
    ax.scatter(x[:, 0], x[:, 1], x[:, 2], s=size, c=_faces(*roles), edgecolors="0.3", linewidths=0.3, depthshade=True)
    drawn_contacts = contacts is not False and c.n_contacts > 0
    if drawn_contacts:
        ax.add_collection3d(Line3DCollection(_contact_segments(x, c), colors=COLOURS["contact"], linewidths=0.5))
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float) @ cell.T
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    ax.add_collection3d(Line3DCollection([corners[[a, b]] for a, b in edges], colors=COLOURS["cell"],
                                         linewidths=1.0, linestyles="--"))
    lo, hi = corners.min(0), corners.max(0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    _annotate(ax, assembly, c, roles, drawn_contacts, title, legend)
    return ax
