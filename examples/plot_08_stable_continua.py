"""
Waves: a stable continuum that follows the branches further than Cauchy
=======================================================================

Discrete assemblies soften at long waves: along each direction ``rho_bar omega^2 = c k^2 + d k^4`` with
``d < 0``. A strain-gradient continuum with classical inertia and a positive semi-definite A can only
stiffen; an inertia gradient, ``rho_bar (1 + l^2 k^2) omega^2 = c k^2``, softens with a positive energy
and a positive inertia. With ``l^2 = -d/c`` every constant comes from the assembly's exact long waves
(``inertia_gradient_longwave``, ``docs/dispersion.md``, "Inertia gradients").

The same comparison from the command line::

    grainmech dispersion --assembly A --models cauchy,inertia_gradient_longwave
"""

import matplotlib.pyplot as plt
import numpy as np

from grainmech.runtime.assembly import from_spec, paper_assembly
from grainmech.runtime.mechanics.longwave import long_wave
from grainmech.runtime.mechanics.wave_models import study

# %%
# The inertia length of the central-spring lattice, by hand
# ---------------------------------------------------------
# On the hexagonal lattice with central springs (bonds of length ``a = 1 mm`` at 0, 60 and 120 degrees) each
# bond adds ``K (1 - cos k.a_b) n_b n_b`` to the dynamical matrix. Expanding the cosine, along x1 the sums
# ``sum (n.a_b)^2 n_b n_b = diag(9/8, 3/8)`` and ``sum (n.a_b)^4 n_b n_b / 12 = diag(33/32, 3/32) / 12`` give
# ``l^2 = -d/c`` = 11/144 mm^2 for the longitudinal branch and 1/48 mm^2 for the transverse one.

lattice = long_wave(from_spec("hexagonal:1:2"), k_n=17.5, k_s=0.0)
c, d = lattice.coefficients(np.array([0.0]))                  # [1, 2]: transverse, longitudinal (ascending c)
l2 = -d[0] / c[0]
print(f"l^2 along x1: {l2[0]:.6f}, {l2[1]:.6f} mm^2; by hand {1 / 48:.6f}, {11 / 144:.6f}")
np.testing.assert_allclose(l2, [1 / 48, 11 / 144], rtol=1e-9)

# %%
# Assembly A: the branches and two stable continua
# ------------------------------------------------
# ``study`` follows the discrete acoustic branches by their modes up to the cell's zone boundary and reports,
# per model, the wavelength (in mean diameters) down to which it stays within 1 % and 5 % of them.

k_n, k_s = 17.5, 8.75
models = ("cauchy", "inertia_gradient_longwave")
r = study(paper_assembly("A"), k_n=k_n, k_s=k_s, directions_deg=(0.0,), models=models)
line = r["directions"][0]
k = np.asarray(line["k"])
for m in models:
    v = line["models"][m]["validity"][0]
    print(f"{m}: stable {line['models'][m]['stable']}, within 1 % down to {v['wavelength_in_diameters']:.2f} d")

# %%
# The figure
# ----------

fig, ax = plt.subplots(figsize=(7, 4.5))
ac = np.asarray(line["acoustic_omega"])
ax.plot(k, ac[:, 0], "ko", ms=3, label="Bloch, acoustic (followed by mode)")
ax.plot(k, ac[:, 1], "ko", ms=3)
for colour, m in zip(("C0", "C3"), models):
    om = np.asarray(line["models"][m]["omega"])
    ax.plot(k, om[:, 0], color=colour, label=m)
    ax.plot(k, om[:, 1], color=colour)
    v = line["models"][m]["validity"][0]
    ax.axvline(v["k_per_mm"], color=colour, ls=":", lw=1)
    ax.annotate(f"1 %: {v['wavelength_in_diameters']:.1f} d", (v["k_per_mm"], 0.75 * ac.max()), color=colour,
                xytext=(3, 0), textcoords="offset points", rotation=90, fontsize=8, ha="left")
ax.set_xlabel("|k| (1/mm), along $x_1$, to the zone boundary")
ax.set_ylabel(r"$\omega$ (rad/s)")
ax.set_title(f"assembly A, $k_n$ = {k_n:g}, $k_s$ = {k_s:g} kN/mm")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
