"""The tridisperse packings of Tables 2-4 as an ensemble: sizes x seeds on Dask, resumable.

The report's tridisperse assemblies are random packings, so one packing per size cannot tell a
difference from the paper apart from the scatter between packings.  :func:`run_seeds` computes
every size (N = 288, 576, 1152) for several seeds through the ensemble machinery of
``grainmech.runtime.ensembles`` (an embedded ``LocalCluster``, or ``--scheduler``; a results store, so
a rerun computes only the members the store lacks).  Each member is the scene the report used
before, one packing at a mean overlap of ``OVERLAP`` with the unit-cell experiments
(``bc = "paper"``), the Hill average and the isotropic inversion (the packaged scene
``tridisperse_288.toml`` with N and the seed put in).  The first seed is the report's own seed
(2015 unless ``--seed``): its member gives the "ours" column exactly as the single-seed report
did; the others give the mean and its interval (:mod:`.scatter`).  The packings at the jamming
onset, which one finding compares with, are members of a second ensemble (one seed) run in the
same Dask job.

The two ensemble scenes are written into the store folder (``reproduce_tridisperse.toml``,
``reproduce_onset.toml``), so ``grainmech run --plan FILE`` and ``grainmech store ls`` show what
the report computed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: seeds per size of ``grainmech reproduce`` and of ``--quick`` (docs/ensembles.md, "The reproduction")
DEFAULT_SEEDS = 8
QUICK_SEEDS = 2
MAIN, ONSET = "reproduce_tridisperse", "reproduce_onset"


@dataclass(frozen=True)
class MemberTensors:
    """One member's identified tensors (runtime units) and fabric, as the report's code reads them.

    C_M [3, 3], C_m [4, 4], A [8, 8] (None when the member did not compute it); fabric: its
    :class:`grainmech.runtime.mechanics.contacts.Fabric`.
    """

    C_M: np.ndarray
    C_m: np.ndarray | None
    A: np.ndarray | None
    fabric: object


@dataclass
class SeedRuns:
    """What :func:`run_seeds` returns.

    payloads: ``{(N, seed): member result}`` of the members that finished; failed: ``{(N, seed):
    error}``; onset: ``{N: member result}``; assemblies / onset_assemblies: ``{N: Assembly}`` of the
    first seed; counts: members, ran, skipped, failed over both ensembles; store: its folder.
    """

    sizes: tuple
    seeds: tuple
    payloads: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)
    onset: dict = field(default_factory=dict)
    assemblies: dict = field(default_factory=dict)
    onset_assemblies: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    store: str = ""
    seconds: float = 0.0


def scene_text(name: str, overlap: float, k_n: float, k_s: float, sizes, seeds, tensors, invert: bool) -> str:
    """The TOML text of one of the report's ensembles (only numbers and fixed names: no user text)."""
    lines = [f'name = "{name}"',
             'description = "grainmech reproduce: the tridisperse packings of Tables 2-4 over seeds"', "",
             "[assembly]", 'builder = "tridisperse"', f"n_grains = {int(sizes[0])}", f"seed = {int(seeds[0])}",
             f"overlap = {overlap!r}", "", "[contacts]", f"k_n = {k_n!r}", f"k_s = {k_s!r}", "",
             "[tensors]", "wanted = [" + ", ".join(f'"{t}"' for t in tensors) + "]", "",
             "[experiment]", 'bc = "paper"', "", "[average]", "vrh = true", ""]
    if invert:
        lines += ["[invert]", "enabled = true", 'density = "isotropic"', ""]
    lines += ["[ensemble]", 'mode = "product"', 'store = "."', "seeds = [" + ", ".join(str(int(s)) for s in seeds) + "]",
              "[ensemble.sweep]", '"assembly.n_grains" = [' + ", ".join(str(int(n)) for n in sizes) + "]", ""]
    return "\n".join(lines)


def run_seed_ensembles(store: Path, sizes, seeds, overlap, onset_overlap, k_n, k_s):
    from grainmech.atomic import atomic_write_text
    from grainmech.runtime.ensembles.ensemble import load_ensemble
    from grainmech.derive import notation

    from grainmech.runtime.ensembles.store import Store

    Store(store).create()            # a store folder (refused if it is a folder of something else)
    out = []
    for name, ov, ss, tensors, inv in ((MAIN, overlap, seeds, notation.TENSORS, True),
                                       (ONSET, onset_overlap, seeds[:1], ("C_M",), False)):
        path = store / f"{name}.toml"
        text = scene_text(name, ov, k_n, k_s, sizes, ss, tensors, inv)
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            atomic_write_text(path, text)
        out.append(load_ensemble(path, store=store))
    return out


def run_seeds(store, sizes, seeds, *, overlap: float, onset_overlap: float, k_n: float, k_s: float,
              client=None, scheduler: str | None = None, n_workers: int | None = None) -> SeedRuns:
    """Compute (or read from ``store``) every member of sizes x seeds and the onset packings.

    Progress through :mod:`grainmech.runtime.progress` (one line: members ended, running, failed,
    time left; the weights are N / 288, 3 N / 288 for the slower onset packings).
    """
    import time

    from grainmech.runtime.assembly import load
    from grainmech.runtime.ensembles.run import run_ensembles
    from grainmech.runtime.ensembles.store import Store, StoreError

    t0 = time.perf_counter()
    store = Path(store).resolve()
    main, onset = run_seed_ensembles(store, tuple(sizes), tuple(seeds), overlap, onset_overlap, k_n, k_s)
    slow = {m.key for m in onset.members}
    docs = run_ensembles([main, onset], client=client, scheduler=scheduler, n_workers=n_workers, write=False,
                         label=f"tridisperse packings ({len(seeds)} seeds x N = {', '.join(map(str, sizes))}, "
                               "and the jamming onset)",
                         weight=lambda m: (3 if m.key in slow else 1) * m.scene.assembly.options["n_grains"] / 288,
                         weight_unit="units of work (1 = a packing of 288 grains and its identification)")
    st = Store(store)
    out = SeedRuns(tuple(sizes), tuple(seeds), store=str(store))
    # by N: an onset packing's error is not the error of the main member (N, first seed); every member of the
    # onset ensemble is done or failed, so each size missing from out.onset is a key here
    onset_failed = {}
    for ens, doc in zip((main, onset), docs):
        for m, rec in zip(ens.members, doc["members"]):
            n = int(m.scene.assembly.options["n_grains"]) if m.scene is not None else int(rec["point"].get(
                "assembly.n_grains"))
            if rec["status"] != "done":
                if ens is main:
                    out.failed[(n, m.seed)] = rec["error"]
                else:
                    onset_failed[n] = rec["error"]
                continue
            payload = st.get_result(m.key)["payload"]
            if ens is main:
                out.payloads[(n, m.seed)] = payload
            else:
                out.onset[n] = payload
            if m.seed == seeds[0]:
                try:
                    asm = load(st.check_packing(m.packing_key))
                except StoreError as exc:   # removed between the run and now: say so, do not guess
                    raise RuntimeError(f"the store lost the packing of {m.label}: {exc}") from None
                (out.assemblies if ens is main else out.onset_assemblies)[n] = asm
    for key in ("members", "ran", "skipped", "failed"):
        out.counts[key] = sum(d["counts"][key] for d in docs)
    first = [(n, seeds[0]) for n in sizes if (n, seeds[0]) in out.failed]
    lost_onset = [n for n in sizes if n not in out.onset]
    if first or lost_onset:
        what = "; ".join([f"N = {n}, seed {s}: {out.failed[(n, s)]}" for n, s in first]
                         + [f"onset packing N = {n}: {onset_failed[n]}" for n in lost_onset])
        raise RuntimeError(f"the report's own members failed (the store {store} keeps their errors): {what}")
    out.seconds = time.perf_counter() - t0
    return out


def as_matrix(doc) -> np.ndarray:
    return np.asarray(doc["matrix"], dtype=float)


def nan_of(v) -> float:
    return math.nan if v is None else float(v)


def member_tensors(payload: dict) -> MemberTensors:
    """The identified tensors and fabric of a member's result."""
    from grainmech.runtime.mechanics.contacts import Fabric

    ident = payload["identified"]
    f = payload["fabric"]
    fabric = Fabric(N_p=f["N_p"], l2N_p=f["l2N_p"], l4N_p=f["l4N_p"], harmonics=f["harmonics"],
                    harmonics_l2=f["harmonics_l2"], harmonics_l4=f["harmonics_l4"])
    get = lambda k: as_matrix(ident[k]) if k in ident else None  # noqa: E731
    return MemberTensors(C_M=get("C_M"), C_m=get("C_m"), A=get("A"), fabric=fabric)


def inversion(doc: dict):
    """An :class:`grainmech.runtime.continuum.invert.Inversion` from its ``to_dict`` (null -> NaN)."""
    from grainmech.runtime.continuum.invert import Inversion

    return Inversion(tensor=doc["tensor"], constants={k: nan_of(v) for k, v in doc["constants"].items()},
                     residual=nan_of(doc["residual"]), rel_residual=nan_of(doc["rel_residual"]),
                     cond=nan_of(doc["cond"]) if doc["cond"] is not None or not doc["rank_deficient"] else math.inf,
                     singular_values=np.asarray([nan_of(s) for s in doc["singular_values"]]),
                     undetermined=list(doc["undetermined"]), density=doc["density"],
                     cond_unscaled=nan_of(doc["cond_unscaled"]), cond_determined=nan_of(doc["cond_determined"]),
                     min_norm=dict(doc["min_norm"]), subspace=doc["subspace"], asymmetry=doc["asymmetry"],
                     n_entries=doc["n_entries"], stderr={k: nan_of(v) for k, v in doc["stderr"].items()},
                     inadmissible=list(doc["inadmissible"]), notes=list(doc["notes"]))


def rve_of(payload: dict) -> tuple:
    """``(ident, hill, inversions, model)`` of a member, the shapes the report's findings and claims read."""
    ident = member_tensors(payload)
    hill = {k: as_matrix(a["hill"]) for k, a in payload["average"].items()}
    inv = {k: inversion(d) for k, d in payload["inversion"].items()}
    model = {k: as_matrix(d["model"]) for k, d in payload["inversion"].items()}
    return ident, hill, inv, model
