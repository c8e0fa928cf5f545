"""
Three dimensions: an FCC crystal
================================

Spheres have six degrees of freedom and C^M is 6x6 (Voigt order 11, 22, 33, 23, 13, 12), C^m 9x9
and A 27x27. ``identify`` is the same call as in 2-D; here with relaxed periodic boundary
conditions on a 3 x 3 x 3 FCC cell of unit spheres.
"""

import matplotlib.pyplot as plt
import numpy as np

from grainmech.runtime.assembly.lattices import fcc
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.report.drawing import plot_assembly

k_n, k_s, G, G_t = 17.5, 8.75, 0.3, 0.1
crystal = fcc(3, 3, 3)
res = identify(crystal, k_n=k_n, k_s=k_s, G=G, G_t=G_t, bc="periodic")
np.set_printoptions(precision=3, suppress=True)
print(f"{crystal.n_grains} spheres; C^M {res.C_M.shape}, C^m {res.C_m.shape}, A {res.A.shape}")
print("C^M (GPa):\n", res.C_M)

# %%
# By hand
# -------
# FCC with diameter 1: each sphere has 12 neighbours at distance 1 along (1, +-1, 0)/sqrt 2 and
# permutations (6 contacts per sphere counted once) and a volume 1/sqrt 2. On a Bravais lattice
# the relaxed periodic C^M is the affine one, ``C_ijkl = sqrt2 sum K_ik n_j n_l``:
# C_11 = sqrt2 (k_n + k_s), C_12 = sqrt2 (k_n - k_s)/2, C_44 = sqrt2 (k_n + k_s)/2.

r2 = np.sqrt(2.0)
hand = np.zeros((6, 6))
hand[:3, :3] = r2 * (k_n - k_s) / 2
np.fill_diagonal(hand, [r2 * (k_n + k_s)] * 3 + [r2 * (k_n + k_s) / 2] * 3)
print("largest difference from the hand values:", np.abs(res.C_M - hand).max(), "GPa")
np.testing.assert_allclose(res.C_M, hand, rtol=0, atol=1e-10)

# %%
# The figure
# ----------

fig = plt.figure(figsize=(13.5, 4.4))
ax = fig.add_subplot(1, 3, 1, projection="3d")
plot_assembly(crystal, ax=ax, title="FCC 3 x 3 x 3", legend=False)
for i, (name, M, unit) in enumerate((("C^M", res.C_M, "GPa"), ("A", res.A, "kN"))):
    a = fig.add_subplot(1, 3, i + 2)
    lim = np.abs(M).max()
    im = a.imshow(M, cmap="RdBu_r", vmin=-lim, vmax=lim)
    a.set_title(f"${name}$ {M.shape[0]}x{M.shape[1]} ({unit})")
    if name == "C^M":
        voigt = ["11", "22", "33", "23", "13", "12"]
        a.set_xticks(range(6), voigt)
        a.set_yticks(range(6), voigt)
    fig.colorbar(im, ax=a, shrink=0.8)
fig.subplots_adjust(left=0.02, right=0.97, wspace=0.35)
plt.show()
