"""[dispersion] of a sphere (3-D) scene: the Bloch branches along direction vectors and the exact long waves.

The step of :func:`grainmech.runtime.scenes.execute.run_scene` for spheres, beside the disks' ``execute._dispersion``:
the same Bloch system (:func:`~grainmech.runtime.mechanics.dispersion.bloch_system` with the scene's ``G_t``),
``k_max = 0`` meaning the boundary of the cell's first Brillouin zone along each direction
(:func:`~grainmech.runtime.mechanics.wave_models_3d.zone_boundary_3d`), and the long-wave ``c``, ``d`` of the
acoustic branches labelled by :mod:`grainmech.runtime.mechanics.longwave_labels` (``T`` the mean of the transverse
pair, ``L`` by polarisation: the quantities ``long_wave:d_[1,0,0]_1`` and ``_2`` of an ensemble, as the disks'
branches 1 and 2), with the three branches in ascending ``c`` kept beside them.
"""

from __future__ import annotations

import numpy as np


def dispersion_3d(scene, asm, clock) -> dict:
    """The ``dispersion`` document of a sphere scene (``clock``: the run's step clock, ``execute._Clock``)."""
    from grainmech.runtime.mechanics.dispersion import (KG_PER_M3, SHARES_NULL_REASON, bloch_system, dispersion,
                                                        direction_3d)
    from grainmech.runtime.mechanics.wave_models_3d import zone_boundary_3d
    from grainmech.runtime.scenes.dims import G_t_of
    from grainmech.runtime.scenes.execute import nan_to_none, check_finite

    dp, c = scene.dispersion, scene.contacts
    st = clock.start("dispersion (Bloch waves)")
    bs = bloch_system(asm, k_n=c.k_n, k_s=c.k_s, G=c.G, G_t=G_t_of(c), rho=dp.rho)
    branches = []
    for v in dp.directions:
        zone = zone_boundary_3d(bs.cell, v)
        k_max = dp.k_max if dp.k_max > 0 else zone
        k = direction_3d(v, k_max, dp.n_k)
        res = dispersion(None, k, k_n=c.k_n, k_s=c.k_s, n_branches=dp.branches, bloch=bs, return_modes=False,
                         method=dp.method)
        branches.append({"direction": list(v), "k_max_mm": k_max, "zone_boundary_mm": zone,
                         "k_mm": np.linalg.norm(k, axis=1).tolist(), "omega_rad_s": res.omega.tolist(),
                         "labels": list(res.labels), "shares_LTR": nan_to_none(res.shares.tolist()),
                         "method": res.diagnostics["method"],
                         **({"shares_null": SHARES_NULL_REASON} if np.isnan(res.shares).any() else {})})
    out = {"rho_kg_m3": dp.rho, "rho_bar_kg_m3": bs.mean_density / KG_PER_M3,
           "k_max_mm": dp.k_max if dp.k_max > 0 else None,
           "k_max_rule": "given" if dp.k_max > 0 else "the first Brillouin zone of the cell along each direction",
           "units": {"k": "1/mm", "omega": "rad/s", "c": "GPa", "d": "kN (GPa mm^2)"},
           "n_dofs": bs.n_dofs, "directions": branches}
    clock.stop(st)
    lw_step = clock.by_name["long-wave expansion"]
    if dp.long_wave and bs.n_acoustic != 3:   # never let the plan claim what did not happen
        lw_step.status = "skip"
        lw_step.reason = ("K(0) has a uniform-rotation null mode (rotations carry stiffness, no contact has K_s): "
                          "the expansion covers the three translational acoustic branches only")
    elif dp.long_wave:
        from grainmech.runtime.mechanics.longwave import long_wave
        from grainmech.runtime.mechanics.longwave_labels import BRANCHES, LABELLING, labelled_coefficients

        st = clock.start("long-wave expansion")
        lw = long_wave(asm, k_n=c.k_n, k_s=c.k_s, G=c.G, G_t=G_t_of(c), rho=dp.rho, bloch=bs,
                       solver=scene.experiment.solver)
        lab = labelled_coefficients(lw, np.array(dp.directions, dtype=float))
        out["long_wave"] = {"directions": [list(v) for v in dp.directions], "branches": list(BRANCHES),
                            "labelling": LABELLING, "c": lab["c"].tolist(), "d": lab["d"].tolist(),
                            "transverse_split_c": lab["transverse_split_c"].tolist(),
                            "longitudinal_share": lab["longitudinal_share"].tolist(),
                            "sorted": {"c": lab["c_sorted"].tolist(), "d": lab["d_sorted"].tolist(),
                                       "longitudinal_share": lab["shares"].tolist()},
                            "n_rattlers": lw.diagnostics.get("n_rattlers")}
        clock.stop(st)
        for key in ("c", "d"):
            check_finite(f"long-wave {key}", out["long_wave"][key], scene, "dispersion")
    for b in branches:
        check_finite("omega", b["omega_rad_s"], scene, "dispersion")
    return out
