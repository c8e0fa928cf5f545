"""
An ensemble: seeds and sizes on Dask
====================================

A scene with an ``[ensemble]`` section (``docs/ensembles.md``) runs one scene for many packing
seeds and sweep points on an embedded Dask cluster and reports, per point, the mean and the 95 %
confidence interval of every component. Here three seeds of jammed tridisperse packings
(Section 4.2) at two small sizes, C^M with relaxed periodic boundary conditions. The scene, its
results store and its outputs live in a temporary folder.

The members run on a Dask cluster started in this process (one worker thread), which
``grainmech run --scheduler ADDRESS`` reaches as it would a cluster of many machines; without
``--scheduler`` the command starts its own cluster of worker processes.
"""

import contextlib
import io
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from distributed import LocalCluster
from scipy import stats

from grainmech.runtime.cli import main
from grainmech.runtime.mechanics.identify import identify
from grainmech.runtime.packing import tridisperse

SIZES, SEEDS, OVERLAP = (64, 128), 3, 1e-2
SCENE = f"""
name = "gallery_ensemble"

[assembly]
builder = "tridisperse"
n_grains = {SIZES[0]}
seed = 2015
overlap = {OVERLAP}

[contacts]
k_n = 17.5
k_s = 8.75

[tensors]
wanted = ["C_M"]

[experiment]
bc = "periodic"

[output]
dir = "out"

[ensemble]
seeds = {SEEDS}
store = "store"

[ensemble.sweep]
"assembly.n_grains" = {list(SIZES)}
"""

with tempfile.TemporaryDirectory() as folder:
    scene = Path(folder) / "ensemble.toml"
    scene.write_text(SCENE, encoding="utf-8")
    out = io.StringIO()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            contextlib.redirect_stdout(out):
        assert main(["run", str(scene), "--scheduler", cluster.scheduler_address, "--json"]) == 0
    summary = json.loads(out.getvalue())
    doc = json.loads((Path(folder) / "out" / "ensemble.json").read_text(encoding="utf-8"))
print(f"{summary['counts']['members']} members in {summary['seconds']:.1f} s")

# %%
# The statistics, recomputed
# --------------------------
# Each member again, by the Python API (the packing is reproducible from its seed), and the
# Student-t interval by ``scipy.stats``: the ensemble's mean and interval must be these.

points = {pt["values"]["assembly.n_grains"]: pt for pt in doc["points"]}
members = {}
for n in SIZES:
    seeds = [m["seed"] for m in doc["members"] if m["point"]["assembly.n_grains"] == n]
    members[n] = np.array([identify(tridisperse(n, s, overlap=OVERLAP), k_n=17.5, k_s=8.75, bc="periodic",
                                    tensors="C_M").C_M[0, 0] for s in seeds])
    st = points[n]["statistics"]["identified:C_M_11"]
    half = stats.t.ppf(0.975, len(seeds) - 1) * members[n].std(ddof=1) / np.sqrt(len(seeds))
    print(f"N = {n}: C^M_11 = {st['mean']:.3f} +- {st['half_width']:.3f} GPa (seeds {seeds}); "
          f"recomputed {members[n].mean():.3f} +- {half:.3f}")
    np.testing.assert_allclose([st["mean"], st["half_width"]], [members[n].mean(), half], rtol=1e-9)

# %%
# The figure
# ----------

fig, ax = plt.subplots(figsize=(6, 4))
for i, n in enumerate(SIZES):
    st = points[n]["statistics"]["identified:C_M_11"]
    ax.plot(np.full(SEEDS, i), members[n], "o", color="C0", mfc="none", label="one packing" if i == 0 else None)
    ax.errorbar(i + 0.15, st["mean"], yerr=st["half_width"], fmt="s", color="C3", capsize=4,
                label="mean, 95 % interval" if i == 0 else None)
ax.set_xticks(range(len(SIZES)), [f"N = {n}" for n in SIZES])
ax.set_xlim(-0.5, len(SIZES) - 0.5)
ax.set_ylabel(r"$C^M_{11}$ (GPa), periodic")
ax.set_title("tridisperse packings, ensemble over seeds")
ax.legend()
fig.tight_layout()
plt.show()
