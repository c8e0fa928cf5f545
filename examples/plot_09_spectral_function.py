"""
Disorder: the spectral function of a plane wave in a random packing
====================================================================

On a lattice a plane wave is an eigenmode: its spectral function (dynamic structure factor) is a delta at
the Bloch frequency. In a disordered packing the plane wave spreads over many modes, and the line gets a
peak ``omega`` and a width ``gamma``, the wave's attenuation. ``spectral_functions`` computes both from a
Lanczos recursion on the cell's mass-scaled stiffness, matrix-vector products only, so it runs on cells of
1e5 grains (``docs/dispersion.md``, "Spectral function of large cells").

The same for one cell from the command line::

    grainmech dispersion --assembly tridisperse:1152:1 --spectral --direction 0 --kmax 36 --nk 4
"""

import matplotlib.pyplot as plt
import numpy as np

from grainmech.runtime.assembly import from_spec
from grainmech.runtime.mechanics import spectral
from grainmech.runtime.mechanics.dispersion import bloch_system

k_n, k_s = 17.5, 8.75

# %%
# A lattice: a delta at the closed-form frequency
# -----------------------------------------------
# The hexagonal lattice of 1 mm disks with central springs: each of the six neighbours at angle ``theta_b``
# adds ``K_n (1 - cos(k a cos theta_b)) (n_b n_b)`` for a wave along x1, so
# ``m omega_L^2 = K_n (2 (1 - cos k a) + 1 - cos(k a / 2))`` and ``m omega_T^2 = 3 K_n (1 - cos(k a / 2))``
# with ``m = rho pi R^2 t`` (2650 kg/m^3, R = 0.5 mm, t = 1 mm).

lattice = from_spec("hexagonal:8:8")
k = spectral.lattice_wavevectors(lattice.cell, 0.0, [1.0])[0]          # the nearest vector of the reciprocal lattice
lines = {s.polarisation: s for s in spectral.spectral_functions(lattice, k, k_n=k_n, k_s=0.0)}
m = 2650.0 * np.pi * 0.5e-3**2 * 1e-3                                   # kg
K = k_n * 1e6                                                           # N/m
ka = k[0] * 1.0
hand = {"longitudinal": np.sqrt(K / m * (2 * (1 - np.cos(ka)) + 1 - np.cos(ka / 2))),
        "transverse": np.sqrt(K / m * 3 * (1 - np.cos(ka / 2)))}
for p, s in lines.items():
    print(f"lattice, {p}: omega = {s.omega:.6e} rad/s (by hand {hand[p]:.6e}), gamma = {s.gamma:.1e} rad/s")
    np.testing.assert_allclose(s.omega, hand[p], rtol=1e-9)
    assert abs(s.gamma) < 1e-9 * s.omega                                  # no width: a delta

# %%
# A jammed tridisperse packing: peaks and widths
# ----------------------------------------------
# 1152 grains at a mean overlap of 1e-2. The wave vectors are the reciprocal-lattice vectors of the cell nearest
# to ``|k|`` = 4.5, 9, 18 and 36 /mm along x1 (the shortest is 4.41 /mm) (the mean diameter is about 0.04 mm). The width grows much faster than
# the wave number (Rayleigh scattering, ``Gamma ~ k^3`` in 2-D, is what the ensembles of ``docs/ensembles.md`` fit).

packing = from_spec("tridisperse:1152:1")
bs = bloch_system(packing, k_n=k_n, k_s=k_s)
ks = spectral.lattice_wavevectors(packing.cell, 0.0, [4.5, 9.0, 18.0, 36.0])
found = [spectral.spectral_functions(packing, kv, k_n=k_n, k_s=k_s, bloch=bs, polarisations="longitudinal")[0]
         for kv in ks]
for s in found:
    print(f"|k| = {np.linalg.norm(s.wavevector):.2f} /mm: omega = {s.omega:.4e} +- {s.omega_error:.1e}, "
          f"gamma = {s.gamma:.3e} +- {s.gamma_error:.1e} rad/s")

# %%
# The figure
# ----------

fig, ax = plt.subplots(figsize=(7, 4.5))
for i, s in enumerate(found):
    kk = np.linalg.norm(s.wavevector)
    ax.plot(s.grid, s.S / s.S.max(), color=f"C{i}", label=f"|k| = {kk:.2f} /mm: $\\gamma$ = {s.gamma:.2e} rad/s")
    ax.axvline(s.omega, color=f"C{i}", ls=":", lw=1)
ax.set_xlim(0, 1.6 * found[-1].omega)
ax.set_xlabel(r"$\omega$ (rad/s)")
ax.set_ylabel(r"$S_L(k, \omega)$ / its maximum")
ax.set_title("longitudinal plane waves in tridisperse:1152:1 ($k_n$ = 17.5, $k_s$ = 8.75 kN/mm)")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
