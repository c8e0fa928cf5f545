"""``grainmech dispersion --spectral``: plane-wave spectral functions of one cell (runtime/mechanics/spectral.py).

Per wave vector on the cell's reciprocal lattice and per polarisation (longitudinal, transverse): the spectral
function ``S(omega)`` broadened by ``eta`` (rad/s; s/rad), its peak frequency ``omega`` and width ``gamma``
(rad/s), each with its uncertainty.  Wave vectors: ``--wavevector K1,K2`` (repeatable, 1/mm; each must be on the
reciprocal lattice), otherwise ``--nk`` magnitudes up to ``--kmax`` (default pi/d) along each ``--direction``
(default 0 and 90 degrees), each replaced by the nearest reciprocal lattice vector (duplicates once).
"""

from __future__ import annotations


def parse_wavevector(text: str):
    """``'k1,k2'`` -> [2] floats (1/mm); ValueError naming the text."""
    import numpy as np

    parts = str(text).split(",")
    try:
        k = np.array([float(p) for p in parts])
    except ValueError:
        raise ValueError(f"--wavevector {text!r}: expected two numbers 'k1,k2' in 1/mm") from None
    if k.shape != (2,) or not np.all(np.isfinite(k)):
        raise ValueError(f"--wavevector {text!r}: expected two finite numbers 'k1,k2' in 1/mm")
    return k


def wavevectors(asm, args):
    """[m, 2] 1/mm: the requested wave vectors, every one checked to be on the cell's reciprocal lattice."""
    import numpy as np

    from grainmech.runtime.mechanics import spectral as spf

    if args.wavevector:
        if args.direction:
            raise ValueError("give either --wavevector or --direction with --spectral, not both")
        ks = [parse_wavevector(t) for t in args.wavevector]
        return np.array([spf.check_wavevector(asm.cell, k) for k in ks])
    d = float(2.0 * np.mean(asm.radii))
    k_max = args.kmax if args.kmax is not None else np.pi / d
    if not (np.isfinite(k_max) and k_max > 0):
        raise ValueError(f"--kmax must be a positive finite |k| in 1/mm, got {k_max!r}")
    out = []
    for ang in args.direction or (0.0, 90.0):
        G = []
        for m in np.linspace(k_max / args.nk, k_max, args.nk):
            try:
                G.append(spf.lattice_wavevectors(asm.cell, ang, [m])[0])
            except ValueError:
                continue            # nearer to k = 0 than to any lattice vector: no plane wave that long
        for g in G:
            if not any(np.allclose(g, h, rtol=0, atol=1e-12 * max(1.0, np.linalg.norm(g))) for h in out):
                out.append(g)
    if not out:
        raise ValueError(f"--kmax {k_max:g} 1/mm is shorter than half of every reciprocal lattice vector of the cell")
    return np.array(out)


def run_spectral(args) -> int:
    import json

    import numpy as np

    from grainmech.runtime.assembly import from_spec
    from grainmech.runtime.mechanics import spectral as spf
    from grainmech.runtime.mechanics.dispersion import bloch_system

    if args.steps < 2:
        raise ValueError(f"--steps must be at least 2, got {args.steps}")
    if args.nk < 1:
        raise ValueError(f"--nk must be at least 1, got {args.nk}")
    asm = from_spec(args.assembly)
    if asm.dim != 2:
        raise ValueError(f"--spectral: the Bloch system is built for disks (2-D) only; {asm.name!r} is {asm.dim}-D")
    ks = wavevectors(asm, args)                   # bad wave vectors before the Bloch system is built
    bs = bloch_system(asm, k_n=args.kn, k_s=args.ks, k_ns=args.kns, G=args.G, rho=args.rho)
    rows = []
    for k in ks:
        for r in spf.spectral_functions(asm, k, k_n=args.kn, k_s=args.ks, n_steps=args.steps, bloch=bs):
            rows.append(r.to_dict(measure=False) | {"grid": r.grid.tolist(), "S": r.S.tolist()})
    doc = {"assembly": asm.name, "n_grains": int(asm.n_grains), "n_dofs": int(bs.n_dofs),
           "units": {"wavevector": "1/mm", "omega": "rad/s", "gamma": "rad/s", "S": "s/rad"},
           "method": "Lanczos on M^-1/2 K(0) M^-1/2 (docs/dispersion.md, 'Spectral function of large cells')",
           "n_steps": int(args.steps), "spectra": rows}
    if args.json:
        print(json.dumps(doc, indent=1, allow_nan=False))
        return 0
    print(f"assembly {asm.name}: {asm.n_grains} grains, {bs.n_dofs} DOFs, {args.steps} Lanczos steps; "
          "omega and gamma in rad/s")
    for r in rows:
        k = r["wavevector"]
        print(f"  k = ({k[0]: .5g}, {k[1]: .5g}) 1/mm |k| = {np.hypot(*k):.5g}  {r['polarisation']:12s} "
              f"omega = {r['omega']:.6g} +- {r['omega_error']:.2g}  gamma = {r['gamma']:.4g} +- {r['gamma_error']:.2g}"
              f"  (eta {r['eta']:.3g})")
    return 0
