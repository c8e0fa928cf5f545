"""Where ensemble members run: a Dask cluster, embedded or existing, and the progress line.

By default :func:`open_client` starts an embedded ``distributed.LocalCluster`` with one worker
process per core and one thread each (members are single-threaded numpy/scipy work; processes
sidestep the GIL, and a member that crashes its process takes no other member with it), and stops
it when the command ends.  ``--scheduler ADDRESS`` or ``$GRAINMECH_SCHEDULER`` connects to an
existing cluster instead (``dask scheduler`` + ``dask worker`` on several machines, or
dask-jobqueue on a batch system); its workers need grainmech installed and the store folder on a
file system they share.

:func:`execute` submits one task per member (:func:`grainmech.runtime.jobs.member.run_member`)
and gathers their small records.  A worker that dies has its member rerun elsewhere by the
scheduler (up to ``distributed.scheduler.allowed-failures`` times, default 3; beyond that the
member is recorded as failed with the KilledWorker error).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
import uuid

SCHEDULER_ENV = "GRAINMECH_SCHEDULER"


def scheduler_address(cli_value: str | None) -> str | None:
    """``--scheduler`` if given, else ``$GRAINMECH_SCHEDULER``, else None (embedded cluster)."""
    return cli_value or os.environ.get(SCHEDULER_ENV) or None


@contextlib.contextmanager
def open_client(scheduler: str | None = None, n_workers: int | None = None):
    """A ``distributed.Client``: on ``scheduler`` if given, else on an embedded LocalCluster of
    ``n_workers`` (default: one per core) single-threaded worker processes, closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class Progress:
    """Members done / running / failed and the time left, on one line of ``stream``.

    On a terminal the line is redrawn in place; elsewhere a line is printed when a member ends.
    """

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.stream, self.enabled = total, stream or sys.stderr, enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.last = None

    def line(self, done: int, running: int, failed: int, mean_seconds: float | None, workers: int) -> str:
        left = self.total - done - failed
        eta = "?" if mean_seconds is None else _hms(mean_seconds * left / max(workers, 1))
        return (f"[ensemble] {done}/{self.total} done, {running} running, {failed} failed; "
                f"{_hms(time.perf_counter() - self.t0)} elapsed, ~{eta} left")

    def update(self, done, running, failed, mean_seconds, workers) -> None:
        if not self.enabled:
            return
        text = self.line(done, running, failed, mean_seconds, workers)
        if self.tty:
            self.stream.write("\r" + text.ljust(78))
            self.stream.flush()
        elif (done, failed) != self.last:
            self.stream.write(text + "\n")
            self.stream.flush()
        self.last = (done, failed)

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def execute(client, tasks: list[dict], progress: Progress | None = None, poll: float = 0.25) -> list[dict]:
    """Run :func:`run_member` on every task on ``client``; the records in the order of ``tasks``."""
    from grainmech.runtime.jobs.member import build_packing, run_member

    if not tasks:
        return []
    # a packing that several members share and the store lacks is built once, before them
    share: dict[str, list[dict]] = {}
    for t in tasks:
        if t["packing_key"] is not None and not t.get("packing_cached"):
            share.setdefault(t["packing_key"], []).append(t)
    run_id = uuid.uuid4().hex[:8]   # Dask keys unique to this run: a finished task of another run is never reused
    packs = {k: client.submit(build_packing, ts[0], key=f"packing-{k[:16]}-{run_id}", pure=False)
             for k, ts in share.items() if len(ts) > 1}
    futures = [client.submit(run_member, t, packs.get(t["packing_key"]), key=f"member-{t['key'][:16]}-{run_id}",
                             pure=False) for t in tasks]
    records: list[dict | None] = [None] * len(tasks)
    workers = max(sum(client.nthreads().values()), 1)
    running_dir = None
    if tasks:
        from pathlib import Path

        running_dir = Path(tasks[0]["store"]) / "running"
    mine = {t["key"] for t in tasks}
    last_poll, running = 0.0, 0
    try:
        while any(r is None for r in records):
            for i, f in enumerate(futures):
                if records[i] is None and f.done():
                    try:
                        records[i] = f.result()
                    except Exception as exc:  # KilledWorker after repeated worker deaths, lost scheduler, ...
                        records[i] = {"key": tasks[i]["key"], "status": "failed", "seconds": None, "worker": None,
                                      "packing_built": None, "error": f"{type(exc).__name__}: {exc}"}
            now = time.perf_counter()
            if progress is not None and now - last_poll > 1.0:
                # members under way: their "running" markers in the store (a queued task has none)
                with contextlib.suppress(OSError):
                    running = min(sum(p.stem in mine for p in running_dir.glob("*.json")), workers)
                last_poll = now
            if progress is not None:
                fin = [r for r in records if r is not None]
                done = sum(r["status"] == "done" for r in fin)
                secs = [r["seconds"] for r in fin if r["status"] == "done" and r["seconds"]]
                progress.update(done, min(running, len(tasks) - len(fin)), len(fin) - done,
                                sum(secs) / len(secs) if secs else None, workers)
            if any(r is None for r in records):
                time.sleep(poll)
    finally:
        if progress is not None:
            progress.close()
        for f in futures + list(packs.values()):
            f.release()
    return records
