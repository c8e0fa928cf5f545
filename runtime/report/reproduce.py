"""Section 4 end to end: Tables 1-4 beside the paper, the findings and the paper's claims checked.

Pipeline (the paper's order): assemblies -> identification experiments
(Section 3.2, ``grainmech.runtime.mechanics.identify``) -> RVE averaging (Section 4.2,
``grainmech.runtime.continuum.averaging``) -> inversion to grain-pair constants (Section 4.3,
``grainmech.runtime.continuum.invert``) -> comparison with the printed tables
(``grainmech.runtime.report.paper_tables``), findings (:mod:`.findings`) and the claims of the
paper's text (:mod:`.claims`); :mod:`.render` and :mod:`.figures` write them.

Decisions, each visible in the report:

* Tables 1 and 4 (regular assemblies): ``bc="paper"`` with the assembly's own boundary set
  (conventions).  The disk diameter of A, B, C is not stated in the paper; C^M and C^m do not
  depend on it and A scales with ``d^2``, so A is computed at ``d = 1 mm`` and the diameter the
  printed A values imply is fitted (:mod:`.diameter`); Table 1's "ours" A uses that diameter.
* Tables 2-4 (tridisperse): our assemblies are new random packings (the paper's are not
  available), so differences there include the randomness of the assemblies; the unit-cell
  tensors use ``bc="paper"`` with the default boundary rule, the RVE is the Hill average, model
  results are the closed forms evaluated with the inverted constants and the measured fabric.
* Tables 2-4 over seeds (:mod:`.seeds`, docs/ensembles.md "The reproduction"): every size for
  8 seeds (``--quick``: 2, N = 288), seeds ``SEED, SEED + 1, ...``; the "ours" column is the first
  seed's member (the single-seed numbers), beside it the mean and 95 % interval over the seeds,
  and the paper's value is judged against one packing's 95 % range (:mod:`.scatter`).
"""

from __future__ import annotations

import time
from dataclasses import replace

from grainmech.derive import notation
from grainmech.runtime import progress
from grainmech.runtime.assembly.spec import SPEC_OVERLAP
from grainmech.derive import paper_tables
from grainmech.runtime.report.diameter import implied_diameter
from grainmech.runtime.report.rows import Reproduction, classify, make_row

K_N, K_S = 17.5, 8.75  # kN/mm, the paper's runs: K_n = 2 K_s = 17.5, K_ns = G = 0
SEED = 2015
#: Mean relative overlap of the tridisperse packings (``grainmech.runtime.packing.tridisperse(overlap=...)``).
#: The paper does not describe its packing protocol. Packings at the jamming onset (overlap 1e-4,
#: z ~ 4.0) have a Voigt bound below the paper's C^M, so the paper's assemblies are compressed;
#: 1e-2 (z ~ 4.5) is the round value we use, and the report compares it with the onset packings.
#: The command line's packing specs (``tridisperse:N:SEED``) default to the same value, so one name holds it.
OVERLAP = SPEC_OVERLAP
ONSET_OVERLAP = 1e-4
SIZES = (288, 576, 1152)
QUICK_SIZES = (288,)
#: printed unit of each table's tensors (Table 1: C in GPa, A in N; Table 3: 1e-5 kN)
PRINTED_UNITS = {("1", "C"): "GPa", ("1", "A"): "N", ("2", "C"): "GPa", ("3", "A"): "1e-5 kN",
                 ("4", "K"): "kN/mm"}


def _value_of(component: str, mats: dict) -> float:
    kind, i, j = notation.parse_component(component)
    return float(mats[kind][i, j])


def _printed_unit(table: str, component: str) -> str:
    return PRINTED_UNITS[(table, "A" if component.startswith("A_") else component[0])]


def _scaled_fabric(fab, d2: float):
    """The fabric of the same assembly with every length scaled by ``sqrt(d2)``."""
    return replace(fab, N_p=fab.N_p / d2, l4N_p=fab.l4N_p * d2)


def _work(sizes, n_seeds: int) -> float:
    """Progress units of a run: 1 per regular assembly and the claims; N / 288 per tridisperse member
    and 3 N / 288 per onset packing (the weights of :func:`.seeds.run_seeds`)."""
    return 3 + 1 + sum((n_seeds + 3) * n / 288 for n in sizes)


def _tridisperse_values(n: int, payload: dict, printed) -> dict:
    """``row key -> value`` (runtime units) of one member: Tables 2-3 (unit cell, RVE, model results)
    and Table 4 (the constants inverted from the RVE; undetermined ones left out)."""
    from grainmech.runtime.report.findings import key
    from grainmech.runtime.report.seeds import rve_of

    ident, hill, inv, model = rve_of(payload)
    out = {}
    for table, kind in (("2", "C_M"), ("2", "C_m"), ("3", "A")):
        for column, mats in (("unit cell", {kind: getattr(ident, kind)}), ("RVE", {kind: hill[kind]}),
                             ("model results", {kind: model[kind]})):
            for comp, pv in paper_tables.lookup(printed, int(table), str(n), column).items():
                if notation.parse_component(comp)[0] != kind:
                    continue
                r = make_row(table, comp, str(n), column, pv.value, _value_of(comp, mats), _printed_unit(table, comp))
                out[key(r)] = (r, r.ours)
    for res in inv.values():
        for name, value in res.constants.items():
            if name not in res.undetermined and value == value:
                out[f"4|{name}|{n}|inverted"] = (None, float(value))
    return out


def reproduce(quick: bool = False, sizes=None, seed: int = SEED, n_seeds: int | None = None, store=None,
              scheduler: str | None = None, n_workers: int | None = None, client=None) -> Reproduction:
    """Run Section 4: Tables 1-4, the findings and the claims of the text.

    Tables 2-4 over ``n_seeds`` seeds per size (default :data:`.seeds.DEFAULT_SEEDS`, ``quick``:
    :data:`.seeds.QUICK_SEEDS` and N = 288 only): seeds ``seed, seed + 1, ...``, the first giving the
    "ours" column (the single-seed numbers), all of them the mean and its interval.  ``store``: the
    results store folder (a rerun skips the members it holds; default: a temporary folder);
    ``scheduler`` / ``n_workers`` / ``client``: where the members run (default an embedded
    LocalCluster, :mod:`grainmech.runtime.ensembles.cluster`).  Progress goes through
    :mod:`grainmech.runtime.progress` (``progress.set_quiet(True)`` silences it)."""
    import contextlib
    import tempfile

    from grainmech.runtime.assembly import paper_assembly
    from grainmech.runtime.continuum import invert
    from grainmech.runtime.mechanics.identify import identify
    from grainmech.runtime.report import claims, findings, scatter
    from grainmech.runtime.report import seeds as seed_runs

    t0 = time.perf_counter()
    printed = paper_tables.load()
    out = Reproduction()
    sizes = tuple(sizes) if sizes is not None else (QUICK_SIZES if quick else SIZES)
    n_seeds = n_seeds if n_seeds is not None else (seed_runs.QUICK_SEEDS if quick else seed_runs.DEFAULT_SEEDS)
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"seeds per size: expected an integer >= 1, got {n_seeds!r}")
    seed_list = tuple(seed + i for i in range(n_seeds))
    out.meta = {"K_n": K_N, "K_s": K_S, "K_ns": 0.0, "G": 0.0, "seed": seed, "seeds": list(seed_list),
                "sizes": list(sizes), "quick": bool(quick), "overlap": OVERLAP, "onset_overlap": ONSET_OVERLAP,
                "units": {"json": "runtime units of the conventions (GPa, kN, kN/mm, kN mm)",
                          "tables": "the paper's printed units (GPa; Table 1's A in N; Table 3 in 1e-5 kN; kN/mm)"}}
    # the work counted in units of one packing of 288 grains and its identification (what the line shows)
    with progress.task("Tables 1-4", total=_work(sizes, n_seeds),
                       unit="units of work (1 = a packing of 288 grains and its identification)") as job:
        # ---- Tables 1 and 4, regular assemblies --------------------------------------------------
        regular = {}
        for name in "ABC":
            regular[name] = identify(paper_assembly(name), k_n=K_N, k_s=K_S, bc="paper")
            job.advance(note=f"assembly {name}: identification experiments (bc=paper) done")
        d2 = {"A": 1.0}
        fits = {}
        for name in "BC":
            fits[name] = implied_diameter(name, regular[name].A, printed)
            d2[name] = fits[name]["d2"]
            out.meta[f"diameter_fit_mm_{name}"] = fits[name]["d"]
        for name in "ABC":
            ident = regular[name]
            mats = {"C_M": ident.C_M, "C_m": ident.C_m, "A": ident.A * d2[name]}
            for comp, pv in paper_tables.lookup(printed, 1, name).items():
                out.rows.append(make_row("1", comp, name, "unit cell", pv.value, _value_of(comp, mats),
                                         _printed_unit("1", comp)))
        out.rows.extend(_table1_unlisted(regular, printed, d2))

        # ---- Tables 2-3, tridisperse: sizes x seeds on Dask (resumable through the store) ------------
        with (tempfile.TemporaryDirectory(prefix="grainmech-reproduce-") if store is None
              else contextlib.nullcontext(store)) as where:
            runs = seed_runs.run_seeds(where, sizes, seed_list, overlap=OVERLAP, onset_overlap=ONSET_OVERLAP,
                                       k_n=K_N, k_s=K_S, client=client, scheduler=scheduler, n_workers=n_workers)
        job.advance(sum((n_seeds + 3) * n / 288 for n in sizes),
                    note=f"tridisperse packings: {runs.counts['members']} members ({runs.counts['ran']} computed, "
                         f"{runs.counts['skipped']} from the store, {runs.counts['failed']} failed)")
        out.meta["ensemble"] = {"store": None if store is None else runs.store, "counts": runs.counts,
                                "seconds": runs.seconds,
                                "failed": [{"N": n, "seed": s, "error": e} for (n, s), e in sorted(runs.failed.items())]}
        rve = {}
        samples: dict = {}
        for n in sizes:
            out.assemblies[n] = runs.assemblies[n]
            rve[n] = seed_runs.rve_of(runs.payloads[(n, seed)])
            for s in seed_list:
                if (n, s) not in runs.payloads:
                    continue
                for k, (row, value) in _tridisperse_values(n, runs.payloads[(n, s)], printed).items():
                    samples.setdefault(k, {})[s] = value
                    if s == seed and row is not None:
                        out.rows.append(row)

        # ---- Table 4 -------------------------------------------------------------------------------
        inversions = {}
        for name in "ABC":
            ident = regular[name]
            for kind in (("C_M",) if name == "A" else notation.TENSORS):
                mat = ident.A * d2[name] if kind == "A" else getattr(ident, kind)
                fab = ident.fabric if kind != "A" else _scaled_fabric(ident.fabric, d2[name])
                res = invert.invert(mat, kind, fab)
                inversions[(name, kind)] = res
                _table4_rows(out, name, res, printed)
        for n, (_, _, inv, _) in rve.items():
            for kind, res in inv.items():
                inversions[(str(n), kind)] = res
                _table4_rows(out, str(n), res, printed)
        classify(out.rows)
        scatter.attach(out.rows, samples)

        out.meta["diameter_fits"] = fits
        out.findings.extend(findings.regular_findings(out, regular, fits))
        onset = {n: (runs.onset_assemblies[n], seed_runs.member_tensors(runs.onset[n])) for n in sizes}
        out.findings.extend(findings.tridisperse_findings(out, rve, onset, printed, OVERLAP, ONSET_OVERLAP))
        out.findings.extend(findings.scatter_findings(out))
        out.findings.extend(findings.uncovered(out))
        out.claims = claims.check_claims(out, regular, rve, d2, K_N, K_S)
        job.advance(note="claims of the paper's text checked")
    out.meta["seconds"] = time.perf_counter() - t0
    return out


def _table4_rows(out: Reproduction, assembly: str, res, printed) -> None:
    listed = paper_tables.lookup(printed, 4, assembly)
    for name, value in res.constants.items():
        pv = listed.get(name)
        note = "undetermined by the data" if name in res.undetermined else ""
        # Table 4 prints no G column (its caption gives G in N mm; the text calls G negligible)
        out.rows.append(make_row("4", name, assembly, "inverted", None if pv is None else pv.value,
                                 float(value), "N mm" if name == "G" else "kN/mm", note=note))


def _table1_unlisted(regular, printed, d2) -> list:
    """Components Table 1 covers by 'otherwise 0.0' that are not zero in ours (A of B and C)."""
    import numpy as np

    rows = []
    for name in "BC":
        listed = paper_tables.lookup(printed, 1, name)
        A = regular[name].A * d2[name]
        for i in range(8):
            for j in range(i, 8):
                comp = notation.component_name("A", i, j)
                if comp in listed or abs(A[i, j]) < 1e-9 * np.abs(A).max():
                    continue
                rows.append(make_row("1", comp, name, "unit cell", 0.0, float(A[i, j]), "N",
                                     note="printed as 'otherwise 0.0'"))
    return rows
