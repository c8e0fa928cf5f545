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
    from grainmech.runtime.mechanics.dispersion import bloch_system, dispersion, direction_3d
    from grainmech.runtime.mechanics.wave_models_3d import zone_boundary_3d
    from grainmech.runtime.scenes.dims import G_t_of
    from grainmech.runtime.scenes.execute import branch_entry, check_finite, dispersion_document, long_wave_skipped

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
        branches.append(branch_entry({"direction": list(v)}, res, np.linalg.norm(k, axis=1), k_max, zone))
    out = dispersion_document(dp, bs, branches)
    clock.stop(st)
    if not long_wave_skipped(clock, dp, bs) and dp.long_wave:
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
    if dp.models:
        st = clock.start("continua beside the branches")
        out["continua"] = continua_3d(asm, dp, c)
        clock.stop(st)
    for b in branches:
        check_finite("omega", b["omega_rad_s"], scene, "dispersion")
    return out


def continua_3d(asm, dp, c) -> dict:
    """[dispersion] models of a sphere scene: per model and direction ``stable`` and the validity ranges
    (``wave_models_3d.study_3d``), and the lowest optical branch where a model has one."""
    from grainmech.runtime.mechanics.wave_models_3d import study_3d
    from grainmech.runtime.scenes.dims import G_t_of
    from grainmech.runtime.scenes.execute import continua_document

    r = study_3d(asm, k_n=c.k_n, k_s=c.k_s, G=c.G, G_t=G_t_of(c), rho=dp.rho, directions=dp.directions,
                 k_max=dp.k_max if dp.k_max > 0 else None, n_k=dp.n_k, models=dp.models, method=dp.method)
    return continua_document(r, dp.models, lambda e: {"direction": list(e["direction"])})
