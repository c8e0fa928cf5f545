"""Where ensemble members run: a Dask cluster, embedded or existing.

By default :func:`open_client` starts an embedded ``distributed.LocalCluster`` with one worker
process per core and one thread each (members are single-threaded numpy/scipy work; processes
sidestep the GIL, and a member that crashes its process takes no other member with it), and stops
it when the command ends.  ``--scheduler ADDRESS`` or ``$GRAINMECH_SCHEDULER`` connects to an
existing cluster instead (``dask scheduler`` + ``dask worker`` on several machines, or
dask-jobqueue on a batch system); its workers need grainmech installed and the store folder on a
file system they share.

:func:`execute` submits one task per member (:func:`grainmech.runtime.ensembles.member.run_member`)
and gathers their small records.  A worker that dies has its member rerun elsewhere by the
scheduler (up to ``distributed.scheduler.allowed-failures`` times, default 3; beyond that the
member is recorded as failed with the KilledWorker error).

Progress goes through the one mechanism of the package, :mod:`grainmech.runtime.progress`: the
caller opens a task (``progress.task(label, total=...)``) and :func:`execute` advances it as
members end, its info saying how many are running and how many failed; the time left is the
task's (elapsed time x work left / work done, which counts the workers' parallelism as
measured).  Quiet with ``progress.set_quiet(True)`` (``--json``, ``--quiet``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
import uuid

SCHEDULER_ENV = "GRAINMECH_SCHEDULER"


def scheduler_address(cli_value: str | None) -> str | None:
    """``--scheduler`` if given, else ``$GRAINMECH_SCHEDULER``, else None (embedded cluster)."""
    return cli_value or os.environ.get(SCHEDULER_ENV) or None


#: the module each worker of the embedded cluster preloads (its :func:`dask_setup` runs in the worker)
WORKER_PRELOAD = __name__


def dask_setup(worker) -> None:
    """Preload hook of the embedded cluster's worker processes: they ignore SIGINT.

    Ctrl-C at a terminal reaches the whole process group; the main process ends the run (it closes
    the cluster, which ends the workers), so a worker that also received it would only print the
    tracebacks of its cancelled tasks."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _deferred_signals():
    """SIGINT and SIGTERM held back while a cluster starts or stops, then raised as usual.

    A LocalCluster interrupted while its nannies start is left half-built, and distributed prints the
    tracebacks of its failed start and of its exit hook; holding the signal for the second or two that
    starting takes lets the caller's ``finally`` close a whole cluster.  SIGINT is blocked (the mask is
    inherited by the worker processes started meanwhile, so a Ctrl-C at the terminal, which reaches
    the whole process group, never interrupts a worker, whose cancelled tasks would print tracebacks;
    the main process ends the run and closes them); SIGTERM is caught and replayed, since the nannies
    stop their workers with it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    old_term = signal.signal(signal.SIGTERM, lambda signum, frame: got.append(signum))
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})   # a pending Ctrl-C is raised here
        if got:
            if callable(old_term):
                old_term(signal.SIGTERM, None)     # the command's Terminated
            elif old_term == signal.SIG_DFL:
                signal.raise_signal(signal.SIGTERM)


@contextlib.contextmanager
def _quiet_dask():
    """distributed's and asyncio's loggers at CRITICAL while a cluster closes: the workers' heartbeats
    to a scheduler that has just stopped are logged as errors with tracebacks, which are noise; the
    command's own errors are exceptions of the members and reach their records."""
    loggers = [logging.getLogger(n) for n in ("distributed", "asyncio", "tornado")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, lv in zip(loggers, levels):
            lg.setLevel(lv)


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
            with _quiet_dask():
                client.close()
        return
    n = n_workers or os.cpu_count() or 1
    # no dashboard; the scheduler's HTTP server (health routes) on a free port: its default, 8787, is taken
    # by any other cluster on the machine and distributed then warns on stderr, which --json keeps clean.
    # Worker logs at CRITICAL: a member's error is an exception that reaches its record, and what
    # distributed logs at ERROR is the noise of a closing cluster (heartbeats to a stopped scheduler)
    with _deferred_signals():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=logging.CRITICAL,
                               preload=[WORKER_PRELOAD])
    try:
        with _deferred_signals():
            client = Client(cluster)
        try:
            yield client
        finally:
            with _deferred_signals(), _quiet_dask():
                client.close()
    finally:
        with _deferred_signals(), _quiet_dask():
            cluster.close()


def member_info(running: int, failed: int) -> str:
    """The ensemble's counts in a progress line: ``"2 running, 1 failed"``."""
    return f"{running} running, {failed} failed"


def execute(client, tasks: list[dict], job=None, weights=None, poll: float = 0.25) -> list[dict]:
    """Run :func:`run_member` on every task on ``client``; the records in the order of ``tasks``.

    ``job``: a :class:`grainmech.runtime.progress.Task` advanced by ``weights[i]`` (default 1) as
    member ``i`` ends, its info set to the members running and failed; a failed member's error is
    one of its notes.
    """
    from grainmech.runtime.ensembles.member import build_packing, run_member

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
    weights = [1.0] * len(tasks) if weights is None else [float(w) for w in weights]
    last_poll, running, failed = 0.0, 0, 0
    try:
        while any(r is None for r in records):
            for i, f in enumerate(futures):
                if records[i] is None and f.done():
                    try:
                        records[i] = f.result()
                    except Exception as exc:  # KilledWorker after repeated worker deaths, lost scheduler, ...
                        records[i] = {"key": tasks[i]["key"], "status": "failed", "seconds": None, "worker": None,
                                      "packing_built": None, "error": f"{type(exc).__name__}: {exc}"}
                    if job is not None:
                        left = sum(r is None for r in records)
                        failed += records[i]["status"] != "done"
                        job.set_info(member_info(min(running, left), failed))
                        note = (f"member {tasks[i]['label']} failed: {records[i]['error']}"
                                if records[i]["status"] != "done" else None)
                        job.advance(weights[i], note=note, important=note is not None)
            now = time.perf_counter()
            if job is not None and now - last_poll > 1.0:
                # members under way: their "running" markers in the store (a queued task has none)
                with contextlib.suppress(OSError):
                    running = min(sum(p.stem in mine for p in running_dir.glob("*.json")), workers)
                last_poll = now
                job.set_info(member_info(min(running, sum(r is None for r in records)), failed))
            if any(r is None for r in records):
                time.sleep(poll)
    finally:
        for f in futures + list(packs.values()):
            f.release()
    return records
