"""The results store: every ensemble member's packing (npz) and result (JSON), keyed by a hash.

A store is a plain folder (local, or on a file system the Dask workers share)::

    <store>/packings/<k[:2]>/<k>.npz     the assembly (grainmech.runtime.assembly.save)
    <store>/packings/<k[:2]>/<k>.json    {key, inputs, sha256 of the npz}: written last, so an
                                         npz without it is an interrupted write
    <store>/results/<k[:2]>/<k>.json     {key, inputs, payload, payload_sha256, seconds, worker}
    <store>/failed/<k>.json              a member that failed for its own reason, with its error
    <store>/running/<k>.json             a member under way (host, pid, start); left behind by a
                                         worker that died, so the plan can say "interrupted"
    <store>/refs/<scene>.json            the scene file and the keys an ensemble run referred to
    <store>/scratch/                     members' scratch folders (removed when a member ends)

The key of an entry is the sha256 of everything it depends on (:func:`key_of`): its inputs as
canonical JSON and :func:`code_version` (the grainmech version; in a checkout, which has no
installed version, a sha256 of the package's Python sources instead, so editing the code
invalidates the store).  Every file is written with :func:`grainmech.atomic.atomic_write`
(temporary file + rename), so an entry is either complete or absent; reading an entry checks its
hash, so a tampered or truncated entry is reported by :func:`verify` and recomputed by a rerun.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import time
from functools import lru_cache
from pathlib import Path

from grainmech.atomic import atomic_write_text

KINDS = ("packings", "results", "failed", "running", "refs", "scratch")
#: folders of a checkout whose Python sources key the store (:func:`code_version`)
NUMERIC_SOURCES = ("derive", "generated", "runtime/assembly", "runtime/packing", "runtime/mechanics",
                   "runtime/continuum", "runtime/scenes", "runtime/ensembles")


def canonical(doc) -> str:
    """Canonical JSON (sorted keys, no spaces, no NaN) of ``doc``: the text that is hashed."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@lru_cache(maxsize=1)
def code_version() -> str:
    """The grainmech version an entry is keyed on.

    An installed grainmech: ``"grainmech <version>"``.  A checkout (no installed metadata): the
    version of ``grainmech/__init__.py`` plus a sha256 over the text of every ``.py`` file of
    ``grainmech/`` and of :data:`NUMERIC_SOURCES` (the folders that compute numbers), since
    "source" alone would let results of edited code pass for current ones.
    """
    from importlib import metadata

    import grainmech

    try:
        return f"grainmech {metadata.version('grainmech')}"
    except metadata.PackageNotFoundError:
        pass
    h = hashlib.sha256()
    here = Path(grainmech.__file__).resolve().parent
    files = sorted(here.glob("*.py"))
    # what computes numbers; the command line, benchmarks and reports do not change a result
    for sub in NUMERIC_SOURCES:
        files += sorted((here.parent / sub).rglob("*.py"))
    for f in files:
        h.update(str(f.relative_to(here.parent)).encode() + b"\0" + f.read_bytes() + b"\0")
    return f"grainmech {grainmech.__version__} (source {h.hexdigest()[:16]})"


def key_of(inputs: dict) -> str:
    """sha256 of the canonical JSON of ``inputs`` together with :func:`code_version`."""
    return sha256_text(canonical({"inputs": inputs, "version": code_version()}))


class StoreError(ValueError):
    """A store entry that is missing, truncated or does not match its hash."""


class Store:
    """One store folder; see the module docstring for its layout."""

    def __init__(self, root):
        self.root = Path(root).expanduser().resolve()

    # -- paths
    def packing_npz(self, key: str) -> Path:
        return self.root / "packings" / key[:2] / f"{key}.npz"

    def packing_meta(self, key: str) -> Path:
        return self.root / "packings" / key[:2] / f"{key}.json"

    def result_path(self, key: str) -> Path:
        return self.root / "results" / key[:2] / f"{key}.json"

    def failed_path(self, key: str) -> Path:
        return self.root / "failed" / f"{key}.json"

    def running_path(self, key: str) -> Path:
        return self.root / "running" / f"{key}.json"

    def refs_path(self, name: str) -> Path:
        return self.root / "refs" / f"{name}.json"

    def scratch(self, key: str) -> Path:
        return self.root / "scratch" / f"{key[:16]}.{socket.gethostname()}.{os.getpid()}"

    # -- writing
    def _write_json(self, path: Path, doc: dict) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n")

    def put_packing(self, key: str, inputs: dict, assembly) -> Path:
        """Save ``assembly`` as the npz of ``key``, then its meta (sha256 of the npz) last."""
        from grainmech.runtime import assembly as am

        npz = self.packing_npz(key)
        npz.parent.mkdir(parents=True, exist_ok=True)
        am.save(assembly, npz)   # atomic (temporary file + rename)
        self._write_json(self.packing_meta(key), {"key": key, "kind": "packing", "inputs": inputs,
                                                  "version": code_version(), "sha256": sha256_file(npz),
                                                  "n_grains": int(assembly.n_grains)})
        return npz

    def put_result(self, key: str, inputs: dict, payload: dict, **extra) -> Path:
        text = canonical(payload)
        doc = {"key": key, "kind": "result", "inputs": inputs, "version": code_version(),
               "payload_sha256": sha256_text(text), "payload": json.loads(text), **extra}
        self.failed_path(key).unlink(missing_ok=True)
        return self._write_json(self.result_path(key), doc)

    def put_failed(self, key: str, inputs: dict, error: str, **extra) -> Path:
        return self._write_json(self.failed_path(key), {"key": key, "kind": "failed", "inputs": inputs,
                                                        "version": code_version(), "error": error, **extra})

    def mark_running(self, key: str, label: str) -> None:
        self._write_json(self.running_path(key), {"key": key, "label": label, "host": socket.gethostname(),
                                                  "pid": os.getpid(), "started": time.time()})

    def clear_running(self, key: str) -> None:
        self.running_path(key).unlink(missing_ok=True)

    def put_refs(self, name: str, scene_path, keys) -> Path:
        return self._write_json(self.refs_path(name), {"scene": str(scene_path), "keys": sorted(set(keys))})

    # -- reading (each read checks the hash)
    def check_packing(self, key: str) -> Path:
        """The npz of ``key`` if it is complete and matches the sha256 in its meta; else StoreError."""
        npz, meta = self.packing_npz(key), self.packing_meta(key)
        if not meta.is_file():
            raise StoreError(f"packing {key[:12]}: no entry" + (" (npz without meta: an interrupted write)"
                                                                 if npz.is_file() else ""))
        try:
            doc = json.loads(meta.read_text(encoding="utf-8"))
            want = doc["sha256"]
        except (ValueError, KeyError, TypeError) as exc:
            raise StoreError(f"packing {key[:12]}: unreadable meta {meta.name} ({exc})") from None
        if doc.get("key") != key:
            raise StoreError(f"packing {key[:12]}: meta names key {str(doc.get('key'))[:12]}")
        if not npz.is_file():
            raise StoreError(f"packing {key[:12]}: {npz.name} is missing")
        got = sha256_file(npz)
        if got != want:
            raise StoreError(f"packing {key[:12]}: sha256 of {npz.name} is {got[:12]}, its meta says {want[:12]} "
                             "(tampered or truncated)")
        return npz

    def get_result(self, key: str) -> dict:
        """The result entry of ``key`` (its payload checked against payload_sha256); else StoreError."""
        path = self.result_path(key)
        if not path.is_file():
            raise StoreError(f"result {key[:12]}: no entry")
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            want, payload = doc["payload_sha256"], doc["payload"]
        except (ValueError, KeyError, TypeError) as exc:
            raise StoreError(f"result {key[:12]}: unreadable ({type(exc).__name__}: {exc}); truncated?") from None
        if doc.get("key") != key:
            raise StoreError(f"result {key[:12]}: the entry names key {str(doc.get('key'))[:12]}")
        got = sha256_text(canonical(payload))
        if got != want:
            raise StoreError(f"result {key[:12]}: payload sha256 {got[:12]} != recorded {want[:12]} (tampered)")
        return doc

    def get_failed(self, key: str) -> dict | None:
        try:
            return json.loads(self.failed_path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def status(self, key: str) -> tuple[str, str]:
        """("done" | "failed" | "interrupted" | "corrupt" | "todo", detail) of a result key."""
        if self.result_path(key).is_file():
            try:
                self.get_result(key)
                return "done", ""
            except StoreError as exc:
                return "corrupt", str(exc)
        failed = self.get_failed(key)
        if failed is not None:
            return "failed", str(failed.get("error", ""))
        if self.running_path(key).is_file():
            return "interrupted", "started, never finished (a worker or the run stopped)"
        return "todo", ""

    def packing_status(self, key: str) -> tuple[str, str]:
        """("cached" | "corrupt" | "todo", detail) of a packing key."""
        if not (self.packing_meta(key).is_file() or self.packing_npz(key).is_file()):
            return "todo", ""
        try:
            self.check_packing(key)
            return "cached", ""
        except StoreError as exc:
            return "corrupt", str(exc)

    # -- inventory
    def entries(self):
        """Yield (kind, key, paths) for every packing, result and failed entry in the store."""
        for kind in ("packings", "results"):
            base = self.root / kind
            if not base.is_dir():
                continue
            keys: dict[str, list[Path]] = {}
            for f in sorted(base.glob("*/*")):
                if f.name.startswith("."):
                    continue
                keys.setdefault(f.stem, []).append(f)
            for key, paths in keys.items():
                yield kind, key, paths
        base = self.root / "failed"
        if base.is_dir():
            for f in sorted(base.glob("*.json")):
                yield "failed", f.stem, [f]

    def stray_files(self, keep: set[str] | None = None) -> list[Path]:
        """Temporary files of interrupted writes, scratch folders of members that died, and (with
        ``keep``) "running" markers of members no scene refers to."""
        out = [p for p in self.root.rglob(".*.tmp")] if self.root.is_dir() else []
        scratch = self.root / "scratch"
        if scratch.is_dir():
            out += sorted(scratch.iterdir())
        running = self.root / "running"
        if keep is not None and running.is_dir():
            out += [p for p in sorted(running.glob("*.json")) if p.stem not in keep]
        return out

    def verify(self) -> list[tuple[str, str, str]]:
        """(kind, key, problem) for every entry that fails its hash check (empty: all good)."""
        bad = []
        for kind, key, _ in self.entries():
            try:
                if kind == "packings":
                    self.check_packing(key)
                elif kind == "results":
                    self.get_result(key)
            except StoreError as exc:
                bad.append((kind, key, str(exc)))
        return bad

    def remove(self, kind: str, key: str) -> list[Path]:
        paths = {"packings": [self.packing_npz(key), self.packing_meta(key)], "results": [self.result_path(key)],
                 "failed": [self.failed_path(key)]}[kind]
        removed = [p for p in paths if p.exists()]
        for p in removed:
            p.unlink()
        return removed

    def gc(self, keep: set[str], dry_run: bool = False) -> list[Path]:
        """Remove every entry whose key is not in ``keep``, and stray temporary files; returns the paths."""
        gone: list[Path] = []
        for kind, key, paths in list(self.entries()):
            if key not in keep:
                gone += paths if dry_run else self.remove(kind, key)
        for p in self.stray_files(keep):
            gone.append(p)
            if not dry_run:
                shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
        return gone
