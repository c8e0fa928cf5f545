"""
The paper's appendix against the derivation
===========================================

``grainmech check-appendix`` compares eqs. (35)-(37) of Appendix I as printed with the closed forms
derived here, entry by entry; ``grainmech.derive.appendix.compare`` is the same comparison in
Python. Each matrix has a common factor printed/derived, reported apart; the entries are
compared after removing it.
"""

import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch
from scipy import integrate

from grainmech.derive import appendix
from grainmech.derive.tensors import N_p, k_n, k_ns, k_s, l

report = appendix.compare()
for matrix, counts in report.counts().items():
    print(matrix, {status: n for status, n in counts.items() if n})
for f in report.factors:
    print(f"common factor of {f['matrix']}: {f['factor']}")
for e in report.mismatches():
    print(f"mismatch {e.matrix}({e.row},{e.col}): printed {e.printed}, derived {e.derived}")

# %%
# The factor of A^g, by quadrature
# --------------------------------
# Eq. (31a) gives ``A^g_111111 = (l^4 N_p / 4) int K_11 n1^4 xi dt`` with ``xi = 1/(2 pi)``. The
# printed entry divided by this integral is the factor the comparison reports.

values = {k_n: 17.5, k_s: 8.75, k_ns: 0.0, l: 1.0, N_p: 1.0}
integral = integrate.quad(lambda t: (17.5 * np.cos(t) ** 2 + 8.75 * np.sin(t) ** 2) * np.cos(t) ** 4 / (2 * np.pi),
                          0, 2 * np.pi, epsabs=0, epsrel=1e-13)[0] / 4
printed = float(appendix.printed_A_g()[0][0].subs(values))
factor = {f["matrix"]: f["factor"] for f in report.factors}["A^g"]
print(f"printed A^g_111111 / quadrature of eq. (31a) = {printed / integral:.12f}; reported factor {factor}")
assert abs(printed / integral - float(sp.sympify(factor))) < 1e-12
# and eq. (35) agrees entry by entry
assert all(e.status == appendix.EQUAL for e in report.entries if e.matrix == "C^M")

# %%
# Entry by entry
# --------------

colours = {"equal": "#4c9a2a", "equal up to the common factor": "#a6d96a", "mismatch": "#d7191c",
           "illegible": "#bdbdbd", "missing": "#ffffff"}
code = {s: i for i, s in enumerate(appendix.STATUSES)}
cmap = ListedColormap([colours[s] for s in appendix.STATUSES])
names = ["C^M", "C^m", "A^g", "A^u"]
fig, axes = plt.subplots(1, 4, figsize=(12, 3.6), gridspec_kw={"width_ratios": [3, 4, 8, 8]})
for ax, name in zip(axes, names):
    entries = [e for e in report.entries if e.matrix == name]
    n = max(e.row for e in entries)
    grid = np.full((n, max(e.col for e in entries)), np.nan)
    for e in entries:
        grid[e.row - 1, e.col - 1] = code[e.status]
    ax.imshow(grid, cmap=cmap, vmin=-0.5, vmax=len(appendix.STATUSES) - 0.5)
    ax.set_xticks(np.arange(grid.shape[1]) - 0.5, minor=True)
    ax.set_yticks(np.arange(n) - 0.5, minor=True)
    ax.grid(which="minor", color="k", lw=0.5)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_title(f"${name}$ ({len(entries)} entries)")
fig.legend(handles=[Patch(facecolor=colours[s], edgecolor="k", label=s) for s in appendix.STATUSES],
           loc="lower center", ncol=5, fontsize=9)
fig.tight_layout(rect=(0, 0.1, 1, 1))
plt.show()
