"""
Closed forms for an anisotropic density
=======================================

Derive the stiffness tensors of eqs. (29)-(31) for the axial von Mises density of contact
directions

.. math:: \\xi(t) = \\frac{e^{\\kappa \\cos 2 (t - t_0)}}{2 \\pi I_0(\\kappa)}

with SymPy, render them as an importable numpy module (the module that
``grainmech derive --xi EXPR --name NAME --out DIR`` writes), and plot C^M against the
concentration kappa beside a direct quadrature of eq. (29).
"""

import importlib.util
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy import integrate
from scipy.special import i0

from grainmech.derive import codegen

XI = "exp(kappa*cos(2*(t - t0)))/(2*pi*besseli(0, kappa))"

# %%
# The symbolic closed forms
# -------------------------
# ``density_forms`` parses the text safely, reduces the density to its harmonics a2..b6 exactly
# and substitutes them into the Fourier forms of eqs. (29)-(31).

t_start = time.perf_counter()
forms, meta = codegen.density_forms(XI)
print("harmonics obtained:", meta["method"], "; free parameters:", meta["params"])
print("C^M_11 =", forms.C_M[0, 0])

# %%
# The generated numpy module
# --------------------------
# The same derivation printed as numpy code. The module is written into a temporary folder and
# imported from there; its functions take the density's parameters as keyword arguments and
# broadcast over them.

command = f"grainmech derive --xi '{XI}' --name von_mises --out DIR"
text = codegen.render(codegen.density_spec(XI, "von_mises", command))
with tempfile.TemporaryDirectory() as folder:
    path = Path(folder) / "von_mises.py"
    codegen.write_atomic(path, text)
    spec = importlib.util.spec_from_file_location("von_mises", path)
    von_mises = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(von_mises)
print(f"derived, rendered and imported in {time.perf_counter() - t_start:.2f} s "
      f"({len(text.splitlines())} lines)")

k_n, k_s, l, N_p = 17.5, 8.75, 1.0, 1.0           # kN/mm, mm; C^M in GPa
kappa = np.linspace(0.0, 8.0, 81)
C = von_mises.C_M(k_n, k_s, 0.0, l, N_p, kappa=kappa, t0=0.0)   # [81, 3, 3], one call
print("C_M shape:", C.shape)

# %%
# Quadrature of eq. (29)
# ----------------------
# An independent value: ``C_ijkl = l^2 N_p int K_ik n_j n_l xi dt`` integrated by
# ``scipy.integrate.quad``, with ``K = k_n n n + k_s s s`` (eq. 34), packed over (11, 22, 12) as
# the minor-symmetric projection.


def quadrature_C_M(kap):
    xi = lambda t: np.exp(kap * np.cos(2 * t)) / (2 * np.pi * i0(kap))  # noqa: E731

    def entry(f):
        return l**2 * N_p * integrate.quad(lambda t: f(np.cos(t), np.sin(t)) * xi(t), 0, 2 * np.pi,
                                           epsabs=0, epsrel=1e-12, limit=200)[0]

    c11 = entry(lambda c, s: (k_n * c * c + k_s * s * s) * c * c)            # K_11 n1 n1
    c22 = entry(lambda c, s: (k_n * s * s + k_s * c * c) * s * s)            # K_22 n2 n2
    c12 = entry(lambda c, s: (k_n - k_s) * c * s * c * s)                    # K_12 n1 n2
    c33 = entry(lambda c, s: ((k_n * c * c + k_s * s * s) * s * s + 2 * (k_n - k_s) * c * c * s * s
                              + (k_n * s * s + k_s * c * c) * c * c) / 4)
    return np.array([c11, c22, c12, c33])


picks = kappa[::10]
quad = np.array([quadrature_C_M(k) for k in picks])
ours = np.stack([C[::10, 0, 0], C[::10, 1, 1], C[::10, 0, 1], C[::10, 2, 2]], axis=1)
error = np.max(np.abs(ours - quad) / np.abs(quad))
print(f"largest relative difference from quadrature over {len(picks)} values of kappa: {error:.1e}")
assert error < 1e-10

# %%
# C^M against kappa
# -----------------

fig = plt.figure(figsize=(10, 4.2))
ax = fig.add_subplot(1, 2, 1)
labels = ["C^M_{11}", "C^M_{22}", "C^M_{12}", "C^M_{33}"]
for i, (lab, curve) in enumerate(zip(labels, [C[:, 0, 0], C[:, 1, 1], C[:, 0, 1], C[:, 2, 2]])):
    ax.plot(kappa, curve, color=f"C{i}", label=f"${lab}$ closed form")
    ax.plot(picks, quad[:, i], "o", color=f"C{i}", mfc="none", label="quadrature" if i == 0 else None)
ax.set_xlabel(r"concentration $\kappa$")
ax.set_ylabel("GPa")
ax.set_title(r"von Mises density, $t_0 = 0$, $k_n$ = %g, $k_s$ = %g kN/mm" % (k_n, k_s))
ax.legend(fontsize=8)
t = np.linspace(0, 2 * np.pi, 361)
ax2 = fig.add_subplot(1, 2, 2, projection="polar")
for kap in (0.0, 1.0, 4.0):
    ax2.plot(t, np.exp(kap * np.cos(2 * t)) / (2 * np.pi * i0(kap)), label=rf"$\kappa$ = {kap:g}")
ax2.set_title(r"$\xi(t)$", fontsize=10)
ax2.legend(fontsize=8, loc="lower left", bbox_to_anchor=(-0.25, -0.15))
fig.tight_layout()
plt.show()
