"""``grainmech store ls | verify | gc STORE``: inspect the results store of ensembles.

* ``ls``: every packing, result and failed entry (key, size, what it is), the scenes that
  referred to the store, stray temporary files.
* ``verify``: recompute every entry's key from its recorded inputs and version, and the sha256 of
  its payload (or npz) against the one recorded when it was written; lists the edited, tampered,
  truncated or malformed ones and exits 1 if there are any (a rerun of the ensemble recomputes
  them).
* ``gc``: remove every entry that no scene refers to: the keys of the scenes recorded in
  ``<store>/refs/`` (re-expanded from their files, so an edited scene keeps only what it now
  needs; a scene file that is gone refers to nothing) and of the scene files given, plus stray
  temporary files.  ``--dry-run`` lists what would go.  Only a folder with the store's marker is
  touched, and only regular files at the store's own paths (no symbolic link is followed).

Layout and keys: :mod:`grainmech.runtime.ensembles.store`, ``docs/ensembles.md``.
"""

from __future__ import annotations

import json
from pathlib import Path


def add_arguments(p) -> None:
    p.add_argument("action", choices=["ls", "verify", "gc"], help="ls: list entries; verify: check every hash; "
                                                                "gc: remove what no scene refers to")
    p.add_argument("store", help="the store folder ([ensemble] store of a scene, default out/store)")
    p.add_argument("scenes", nargs="*", metavar="SCENE", help="gc: scene files whose entries are kept as well")
    p.add_argument("--dry-run", action="store_true", help="gc: list what would be removed, remove nothing")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _describe(store, kind: str, key: str) -> str:
    try:
        if kind == "packings":
            doc = json.loads(store.packing_meta(key).read_text(encoding="utf-8"))
            i = doc["inputs"]
            return ", ".join(f"{k} = {v}" for k, v in i.items() if k != "kind")
        path = store.result_path(key) if kind == "results" else store.failed_path(key)
        doc = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(doc, dict):
            return f"(corrupt: a JSON {type(doc).__name__}, not an entry; `store verify` reports it)"
        extra = f" ({doc['seconds']:.2f} s)" if isinstance(doc.get("seconds"), (int, float)) else ""
        return doc.get("label", "") + extra + (f": {doc['error']}" if kind == "failed" else "")
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return "(unreadable)"


def referenced_keys(store, scenes=()) -> tuple[set[str], list[str]]:
    """Keys referred to by the scenes recorded in the store's refs and by ``scenes``; and notes."""
    from grainmech.runtime.ensembles.ensemble import load_ensemble

    files, notes = [Path(s) for s in scenes], []
    refs = store.root / "refs"
    for r in sorted(refs.glob("*.json")) if refs.is_dir() else []:
        try:
            files.append(Path(json.loads(r.read_text(encoding="utf-8"))["scene"]))
        except (OSError, ValueError, KeyError):
            notes.append(f"unreadable ref {r.name}: ignored")
    keep: set[str] = set()
    for f in dict.fromkeys(files):
        if not f.is_file():
            notes.append(f"scene {f} no longer exists: it refers to nothing")
            continue
        try:
            ens = load_ensemble(f, store=store.root)
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(f"cannot tell what {f} refers to: {exc}") from None
        keep |= {m.key for m in ens.members if m.key} | {m.packing_key for m in ens.members if m.packing_key}
    return keep, notes


def run(args) -> int:
    from grainmech.runtime.ensembles.store import Store

    store = Store(args.store)
    store.require_marked()          # a folder without the store's marker is not read, and nothing is removed there
    if args.action == "ls":
        rows = [{"kind": kind, "key": key, "bytes": sum(p.stat().st_size for p in paths),
                 "what": _describe(store, kind, key)} for kind, key, paths in store.entries()]
        if args.json:
            print(json.dumps(rows, indent=1))
            return 0
        for r in rows:
            print(f"{r['kind']:<9} {r['key'][:16]}  {r['bytes']:>9} B  {r['what']}")
        refs = sorted((store.root / "refs").glob("*.json")) if (store.root / "refs").is_dir() else []
        print(f"{len(rows)} entries; referred to by: {', '.join(r.stem for r in refs) or 'no scene'}; "
              f"{len(store.stray_files())} stray temporary file(s)")
        return 0
    if args.action == "verify":
        bad = store.verify()
        n = sum(1 for _ in store.entries())
        if args.json:
            print(json.dumps({"entries": n, "bad": [{"kind": k, "key": key, "problem": p} for k, key, p in bad]}, indent=1))
        else:
            for kind, key, problem in bad:
                print(f"BAD {kind:<9} {key[:16]}  {problem}")
            print(f"{n} entries checked, {len(bad)} bad" + ("; rerun the ensemble to recompute them" if bad else ""))
        return 1 if bad else 0
    keep, notes = referenced_keys(store, args.scenes)
    gone = store.gc(keep, dry_run=args.dry_run)
    if args.json:
        print(json.dumps({"kept_keys": len(keep), "removed": [str(p) for p in gone], "notes": notes,
                          "dry_run": args.dry_run}, indent=1))
        return 0
    for note in notes:
        print(f"note: {note}")
    for p in gone:
        print(f"{'would remove' if args.dry_run else 'removed'} {p.relative_to(store.root)}")
    print(f"{len(gone)} file(s) {'would be ' if args.dry_run else ''}removed; {len(keep)} key(s) referred to kept")
    return 0
