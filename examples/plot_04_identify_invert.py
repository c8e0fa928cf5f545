"""
Identify and invert: assembly B against Table 1
===============================================

The paper's assembly B (Section 4.1, a hexagonal cell with one vacancy), its stiffness tensors
identified by the experiments of eqs. (25)-(27) with the paper's boundary conditions, the rotation
average of Section 4.2 and the inversion of Section 4.3 back to grain-pair constants. Table 1 of
the paper comes from ``grainmech.derive.paper_tables``, the package's copy of the printed tables.
"""

import matplotlib.pyplot as plt
import numpy as np

from grainmech.derive import paper_tables
from grainmech.runtime.assembly import paper_assembly
from grainmech.runtime.continuum.averaging import vrh
from grainmech.runtime.continuum.invert import invert
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.report.drawing import plot_assembly

k_n, k_s = 17.5, 8.75            # kN/mm, the paper's grain-pair constants
assembly = paper_assembly("B")
res = identify(assembly, k_n=k_n, k_s=k_s, bc="paper")
np.set_printoptions(precision=3, suppress=True)
print(f"{assembly.n_grains} grains, {res.fabric.N_p:.4f} contacts per mm^2")
print("C^M (GPa):\n", res.C_M)
print("C^m (GPa):\n", res.C_m)

# %%
# Against Table 1
# ---------------
# Table 1 prints one decimal: every identified entry must round to the printed value.

table = paper_tables.lookup(paper_tables.load(), 1, "B")
rows = []
for name, printed in table.items():
    kind, ij = name.split("_")
    if kind not in ("C^M", "C^m"):
        continue
    i, j = int(ij[0]) - 1, int(ij[1]) - 1
    ours = (res.C_M if kind == "C^M" else res.C_m)[i, j]
    rows.append((name, printed.value, ours))
    print(f"{name:8s} paper {printed.value:6.2f}  ours {ours:8.4f} GPa")
    assert abs(ours - printed.value) <= 0.05 + 1e-9, name

# %%
# Rotation average and inversion
# ------------------------------
# The Hill average of C^M over rotations, inverted with the fabric measured on the assembly,
# gives back the grain-pair constants the experiments used. The paper's Table 4 prints other
# values for B; the findings of ``grainmech reproduce`` discuss why.

hill = vrh(res.C_M, "C_M").hill
fit = invert(hill, "C_M", res.fabric)
table4 = paper_tables.lookup(paper_tables.load(), 4, "B")
for name in ("K_n^M", "K_s^M"):
    print(f"{name}: inverted {fit.constants[name]:.6f} kN/mm, Table 4 prints {table4[name].value} kN/mm")
assert abs(fit.constants["K_n^M"] - k_n) < 1e-9 * k_n and abs(fit.constants["K_s^M"] - k_s) < 1e-9 * k_n

# %%
# The assembly and the comparison
# -------------------------------

fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [1, 1.4]})
plot_assembly(assembly, ax=ax, title="assembly B")
x = np.arange(len(rows))
ax2.bar(x - 0.2, [r[1] for r in rows], 0.4, label="Table 1 (printed)")
ax2.bar(x + 0.2, [r[2] for r in rows], 0.4, label="identified here")
ax2.set_xticks(x, [f"${r[0].split('_')[0]}_{{{r[0].split('_')[1]}}}$" for r in rows], rotation=60, fontsize=8)
ax2.set_ylabel("GPa")
ax2.set_title(f"assembly B, $k_n$ = {k_n:g}, $k_s$ = {k_s:g} kN/mm, bc = paper")
ax2.legend()
fig.tight_layout()
plt.show()
