"""Periodic contact detection (Section 3.1): contact list with image shifts, fabric.

(Being filled in; this file fixes the interface.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Contacts:
    """Each contact once, between grain ``a`` and grain ``b`` (possibly a periodic image).

    Attributes
    ----------
    a, b : [nc] int, grain indices (``a != b`` or a self-image contact).
    shift : [nc, 2] float, mm: the periodic image offset of ``b``, so the
        branch vector is ``l = centres[b] + shift - centres[a]``.
    l : [nc, 2] float, mm, branch vectors.
    """

    a: np.ndarray
    b: np.ndarray
    shift: np.ndarray
    l: np.ndarray

    @property
    def n_contacts(self) -> int:
        return int(self.a.shape[0])

    @property
    def length(self) -> np.ndarray:
        return np.hypot(self.l[:, 0], self.l[:, 1])

    @property
    def normal(self) -> np.ndarray:
        """``n = l/|l|``, [nc, 2]."""
        return self.l / self.length[:, None]

    @property
    def tangent(self) -> np.ndarray:
        """``s = (-n2, n1)``, eq. (28), [nc, 2]."""
        n = self.normal
        return np.stack([-n[:, 1], n[:, 0]], axis=1)
