"""
Waves: Bloch dispersion of assembly B
=====================================

The branches ``omega(k)`` of the periodic assembly B (Bloch waves of the discrete model of
Section 3.1) along x1, beside the Cauchy continuum with the relaxed periodic C^M identified on the
same cell, and the exact long-wave expansion ``rho_bar omega^2 = c k^2 + d k^4`` of the acoustic
branches (``docs/dispersion.md``).
"""

import matplotlib.pyplot as plt
import numpy as np

from grainmech.generated import dispersion_2d
from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.mechanics.dispersion import direction, dispersion
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.mechanics.longwave import long_wave

k_n, k_s = 17.5, 8.75
assembly = paper_assembly("B")
k = direction(0.0, 3.0, 61)                                   # [61, 2] wave vectors, 1/mm
bloch = dispersion(assembly, k, k_n=k_n, k_s=k_s, n_branches=6)
lw = long_wave(assembly, k_n=k_n, k_s=k_s)
rho_bar = lw.rho_bar * 1e15                                   # kg/m^3
C_M = identify(assembly, k_n=k_n, k_s=k_s, bc="periodic", tensors="C_M").C_M
cauchy = np.sqrt(np.clip(np.linalg.eigvalsh(dispersion_2d.cauchy(C_M, k, rho_bar)), 0, None))
c, d = lw.coefficients(np.array([0.0]))
print(f"rho_bar = {rho_bar:.1f} kg/m^3; along x1: c = {c[0]} GPa, d = {d[0]} kN")

# %%
# The long-wave limit
# -------------------
# At small ``k`` the acoustic branches travel at the speeds of the Christoffel matrix of the
# static, relaxed periodic C^M: two computations that share no step (an eigenvalue problem of the
# Bloch matrix against static load cases).

k_small = direction(0.0, 1e-3, 2)[1:]
w_small = dispersion(assembly, k_small, k_n=k_n, k_s=k_s, n_branches=2).omega[0]
speeds = np.sqrt(np.linalg.eigvalsh(dispersion_2d.cauchy(C_M, k_small, rho_bar))[0]) / 1e-3
print("acoustic speeds at |k| = 1e-3 1/mm:", w_small / 1e-3, "; from C^M:", speeds, "(mm/s)")
np.testing.assert_allclose(w_small / 1e-3, speeds, rtol=1e-6)

# %%
# The figure
# ----------

kk = np.linalg.norm(k, axis=1)
fig, ax = plt.subplots(figsize=(7, 4.5))
for b in range(bloch.omega.shape[1]):
    style = "-" if bloch.labels[b] == "acoustic" else "--"
    ax.plot(kk, bloch.omega[:, b], "k" + style, lw=1,
            label=f"Bloch, {bloch.labels[b]}" if b in (0, bloch.omega.shape[1] - 1) else None)
for b in range(2):
    ax.plot(kk, cauchy[:, b], color="C0", label="Cauchy continuum (periodic $C^M$)" if b == 0 else None)
    w2 = (c[0, b] * kk**2 + d[0, b] * kk**4) / lw.rho_bar      # negative: no propagating wave
    ax.plot(kk, np.sqrt(np.where(w2 >= 0, w2, np.nan)), ":",
            color="C3", lw=2, label=r"long wave $\bar\rho \omega^2 = c k^2 + d k^4$" if b == 0 else None)
ax.set_xlabel("|k| (1/mm), along $x_1$")
ax.set_ylabel(r"$\omega$ (rad/s)")
ax.set_title(f"assembly B, $k_n$ = {k_n:g}, $k_s$ = {k_s:g} kN/mm")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
