"""
Evaluate the generated closed forms
===================================

The modules of ``grainmech.generated`` are plain numpy: import them and call. Here the directional
Young's modulus ``E(theta) = 1 / (d . S . d)``, with ``S`` the inverse of C^M over
(11, 22, 12) on (e11, e22, 2 e12) and ``d = (cos^2 theta, sin^2 theta, cos theta sin theta)``,
for the isotropic density (``closed_forms_2d``) and for densities given by their harmonics
(``fourier_2d``, exact for every density: only the harmonics 2, 4, 6 enter eqs. 29-31).
"""

import time

import matplotlib.pyplot as plt
import numpy as np

from grainmech.generated import closed_forms_2d, fourier_2d

k_n, k_s, l, N_p = 17.5, 8.75, 1.0, 1.0     # kN/mm, mm, contacts per unit area: C^M in GPa

# %%
# Isotropic density, against eq. (35)
# -----------------------------------
# The paper's Appendix I prints C11 = l^2 N_p (3 k_n + k_s)/8, C12 = l^2 N_p (k_n - k_s)/8 and
# C33 = l^2 N_p (k_n + k_s)/8: the generated function must give exactly these.

C_iso = closed_forms_2d.C_M(k_n, k_s, 0.0, l, N_p)
hand = l**2 * N_p * np.array([[3 * k_n + k_s, k_n - k_s, 0], [k_n - k_s, 3 * k_n + k_s, 0],
                              [0, 0, k_n + k_s]]) / 8
print("C^M (isotropic), GPa:\n", C_iso)
np.testing.assert_allclose(C_iso, hand, rtol=1e-14, atol=1e-14)

# %%
# Broadcasting: many parameter sets in one call
# ---------------------------------------------

rng = np.random.default_rng(1)
n = 100_000
a2 = rng.uniform(-0.5, 0.5, n)
t0 = time.perf_counter()
batch = fourier_2d.C_M(k_n, k_s, 0.0, l, N_p, a2=a2)
print(f"{n} densities (1 + a2 cos 2t)/(2 pi): C^M {batch.shape} in {time.perf_counter() - t0:.3f} s")

# %%
# Directional stiffness
# ---------------------
# A density ``(1 + a2 cos 2t + a4 cos 4t) / (2 pi)`` puts more contacts along x1 for a2 > 0.
# The trapezoid rule on 64 points integrates eq. (29) exactly here (the integrand is a
# trigonometric polynomial of degree 8), an independent check of ``fourier_2d.C_M``.

theta = np.linspace(0, 2 * np.pi, 361)
d = np.stack([np.cos(theta) ** 2, np.sin(theta) ** 2, np.cos(theta) * np.sin(theta)], axis=1)


def young(C):
    S = np.linalg.inv(C)
    return 1.0 / np.einsum("ti,ij,tj->t", d, S, d)


def trapezoid_C_M_11(a2, a4, m=64):
    t = np.arange(m) * 2 * np.pi / m
    xi = (1 + a2 * np.cos(2 * t) + a4 * np.cos(4 * t)) / (2 * np.pi)
    return l**2 * N_p * np.sum((k_n * np.cos(t) ** 2 + k_s * np.sin(t) ** 2) * np.cos(t) ** 2 * xi) * 2 * np.pi / m


cases = [(0.0, 0.0), (0.4, 0.0), (0.8, 0.0), (0.4, 0.4)]
fig = plt.figure(figsize=(9, 4.5))
ax = fig.add_subplot(1, 2, 1, projection="polar")
ax2 = fig.add_subplot(1, 2, 2, projection="polar")
for i, (a2, a4) in enumerate(cases):
    C = fourier_2d.C_M(k_n, k_s, 0.0, l, N_p, a2=a2, a4=a4)
    assert abs(C[0, 0] - trapezoid_C_M_11(a2, a4)) < 1e-12 * C[0, 0]
    E = young(C)
    print(f"a2 = {a2:g}, a4 = {a4:g}: C^M_11 = {C[0, 0]:.4f} GPa, E from {E.min():.3f} to {E.max():.3f} GPa")
    ax.plot(theta, E, color=f"C{i}", label=f"a2 = {a2:g}, a4 = {a4:g}")
    ax2.plot(theta, (1 + a2 * np.cos(2 * theta) + a4 * np.cos(4 * theta)) / (2 * np.pi), color=f"C{i}")
E_iso = (C_iso[0, 0] ** 2 - C_iso[0, 1] ** 2) / C_iso[0, 0]     # plane isotropy, by hand
np.testing.assert_allclose(young(C_iso), E_iso, rtol=1e-12)
ax.set_title("directional Young's modulus E (GPa)", fontsize=10)
ax2.set_title(r"density of contact directions $\xi(t)$", fontsize=10)
fig.legend(loc="lower center", ncol=4, fontsize=8)
fig.tight_layout(rect=(0, 0.07, 1, 1))
plt.show()
