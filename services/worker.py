"""Worker processes: each claims queued runs from the database and runs them (one SUMO per process).

Supervision goes both ways. The pool replaces a worker that dies and settles
its run; a worker watches its parent and, when the service is gone (the OOM
killer took it, say), puts its run back in the queue and exits (it looks every
:data:`PARENT_CHECK_S`). Every worker is recorded with its pid and start time,
so that the next start of the service can end the workers of an instance that
died before it settles their runs.

A run's results and its status change together: the worker writes the run into
an attempt folder, and the transaction that records the final status also
moves that folder into place. A run folder therefore exists exactly when the
database holds the run's outcome (a crash between the two is reconciled at
start-up from the folder's ``metrics.json``). A run cancelled while it runs
stops at its next sample (or solver step) and keeps what it computed, status
``cancelled``, as Ctrl-C in ``platoon run`` does; a run deleted meanwhile
keeps nothing.
"""

from __future__ import annotations

import contextlib
import json
import logging
import multiprocessing as mp
import os
import shutil
import signal
import threading
import time
from pathlib import Path

import psutil

from platoon.errors import RunStopped
from platoon.statuses import RunStatus
from services import crud
from services.core.config import Settings
from services.core.db import make_engine

log = logging.getLogger(__name__)

POLL_S = 0.1  # [s] idle wait between looks at the queue
PROGRESS_EVERY_S = 0.3  # [s] how often progress reaches the database
PARENT_CHECK_S = 0.2  # [s] how often a worker looks whether the service that started it still lives
WORKER_NICENESS = 10  # [-] added to the workers' scheduling niceness
END_PREVIOUS_S = 3.0  # [s] how long a previous instance's workers get to stop before they are killed
ATTEMPT_PREFIX = ".attempt-"


def runs_dir(settings: Settings) -> Path:
    return settings.data_dir / "runs"


def attempt_dir(settings: Settings, run_id: str, attempt: int) -> Path:
    """Where an attempt writes its run folder before the outcome is recorded."""
    return runs_dir(settings) / f"{ATTEMPT_PREFIX}{run_id}-{attempt}"


def data_path(settings: Settings, run_id: str, *parts: str) -> Path:
    """A file of a run's folder; ids are uuids generated here, never paths from users."""
    return runs_dir(settings).joinpath(run_id, *parts)


def process_started(pid: int) -> float | None:
    """The start time [s since the epoch] of process ``pid``, None when there is none."""
    try:
        return psutil.Process(pid).create_time()
    except psutil.Error:
        return None


def same_process(pid: int, started: float) -> bool:
    """Whether ``pid`` is still the process that started at ``started`` (pids are reused)."""
    now = process_started(pid)
    return now is not None and abs(now - started) < 0.05


def run_one(settings: Settings, engine, run_id: str, pid: int) -> None:
    """Run a claimed run to its end and record its outcome together with its folder."""
    from platoon import load_scenario, run

    row = crud.get_run(engine=engine, run_id=run_id)
    if row is None:
        return  # cancelled and deleted between the claim and this read
    attempt = attempt_dir(settings, run_id, row.attempts)
    shutil.rmtree(attempt, ignore_errors=True)
    final = data_path(settings, run_id)
    # A claimed run has no outcome: a folder under its id is left from an attempt whose outcome was
    # never committed (its worker died between moving the folder and the commit).
    shutil.rmtree(final, ignore_errors=True)
    last = [0.0]

    def progress(t: float) -> None:
        if time.monotonic() - last[0] < PROGRESS_EVERY_S:
            return
        last[0] = time.monotonic()
        if not crud.set_progress(engine=engine, run_id=run_id, pid=pid, progress=min(t / scenario.duration, 0.999)):
            # The run ends here with what it computed: kept if it was cancelled, dropped if deleted.
            raise RunStopped(crud.CANCELLED_ON_REQUEST)

    def publish() -> None:
        shutil.rmtree(final, ignore_errors=True)
        attempt.rename(final)

    try:
        scenario = load_scenario(json.loads(row.scenario))
        result = run(scenario, out=attempt, plots=row.plots, progress=progress)
    except Exception as exc:
        shutil.rmtree(attempt, ignore_errors=True)
        crud.finish_run(
            engine=engine, run_id=run_id, pid=pid, status=RunStatus.FAILED, error=f"{type(exc).__name__}: {exc}"
        )
        return
    if result.status == RunStatus.CANCELLED:
        if not crud.keep_cancelled(engine=engine, run_id=run_id, pid=pid, publish=publish):
            shutil.rmtree(attempt, ignore_errors=True)  # deleted, or settled otherwise, meanwhile
        return
    if not crud.finish_run(
        engine=engine, run_id=run_id, pid=pid, status=result.status, error=result.message or None, publish=publish
    ):
        # Cancelled, deleted or settled meanwhile: the database's word stands and the results go.
        shutil.rmtree(attempt, ignore_errors=True)


def _watch_parent(engine, parent: int, pid: int, claiming: threading.Lock) -> None:
    """End this worker soon after the service that started it died, its run back in the queue."""
    while True:
        time.sleep(PARENT_CHECK_S)
        if os.getppid() != parent:
            claiming.acquire()  # no claim may slip in between the requeue and the exit
            try:
                crud.requeue(engine=engine, pids={pid})
                crud.forget_workers(engine=engine, pids={pid})
            finally:
                os._exit(0)


def worker_main(settings_json: str, parent: int) -> None:
    """A worker's loop: claim, run, repeat; SIGTERM lets the current run finish, then the loop ends."""
    settings = Settings.model_validate_json(settings_json)
    # Ctrl-C in a terminal reaches the whole process group; the service decides when workers stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    engine = make_engine(settings.url)
    pid = os.getpid()
    claiming = threading.Lock()
    watch = threading.Thread(target=_watch_parent, args=(engine, parent, pid, claiming), daemon=True)
    watch.start()
    # Simulations yield the CPU to the API process: it must answer while every core runs a run. On
    # Linux niceness belongs to the thread, so the watch, started before, keeps the normal priority:
    # with six busy loops on two cores a niced watch took up to 0.41 s to requeue its run, this one 0.16 s.
    os.nice(WORKER_NICENESS)
    while not stop.is_set():
        with claiming:
            row = crud.claim_run(engine=engine, pid=pid)
        if row is None:
            stop.wait(POLL_S)
            continue
        run_one(settings, engine, row.id, pid)


class WorkerPool:
    """Keeps ``settings.workers`` worker processes alive, settles the runs of any that die, and stops
    them gracefully."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.ctx = mp.get_context("spawn")
        self.procs: list[mp.process.BaseProcess] = []
        self.engine = make_engine(settings.url)
        self.lock = threading.Lock()
        self.stopping = False
        self.deadline: float | None = None  # [s, monotonic] when a stop's grace period ends

    def start(self) -> None:
        runs_dir(self.settings).mkdir(parents=True, exist_ok=True)
        spare = self._end_previous()
        self._reconcile(None, spare)
        crud.settle_orphans(engine=self.engine, pids=None, spare=spare, reason="the service stopped during the run")
        held = set(crud.running_ids(engine=self.engine, pids=spare)) if spare else set()
        for stale in runs_dir(self.settings).glob(f"{ATTEMPT_PREFIX}*"):
            if stale.name.removeprefix(ATTEMPT_PREFIX).rsplit("-", 1)[0] not in held:
                shutil.rmtree(stale, ignore_errors=True)
        for _ in range(self.settings.workers):
            self._spawn()

    def _end_previous(self) -> set[int]:
        """End the workers whose service died (they are ours to stop: their service cannot); the pids
        of workers of another live service on this database, which are left alone, are returned."""
        orphans, gone, spare = [], set(), set()
        for w in crud.list_workers(engine=self.engine):
            if same_process(w.parent_pid, w.parent_started):
                spare.add(w.pid)
                continue
            gone.add(w.pid)
            if same_process(w.pid, w.started):
                with contextlib.suppress(psutil.NoSuchProcess):  # its own watch may end it meanwhile
                    orphans.append(psutil.Process(w.pid))
        for p in orphans:
            log.warning("ending worker %d of a service that died", p.pid)
            with contextlib.suppress(psutil.NoSuchProcess):
                p.terminate()
        _, alive = psutil.wait_procs(orphans, timeout=END_PREVIOUS_S)
        for p in alive:
            with contextlib.suppress(psutil.NoSuchProcess):
                p.kill()
        psutil.wait_procs(alive, timeout=END_PREVIOUS_S)
        crud.forget_workers(engine=self.engine, pids=gone)
        return spare

    def _reconcile(self, pids: set[int] | None, spare: set[int] = frozenset()) -> None:
        """Record the outcome of runs of ended workers ``pids`` (all but ``spare`` when None) whose
        folder was moved into place but whose commit never came."""
        for run_id in crud.running_ids(engine=self.engine, pids=pids, spare=spare):
            metrics = data_path(self.settings, run_id, "metrics.json")
            if metrics.is_file():
                status = json.loads(metrics.read_text()).get("status", RunStatus.FAILED)
                crud.record_outcome(engine=self.engine, run_id=run_id, status=status)

    def _spawn(self) -> None:
        p = self.ctx.Process(target=worker_main, args=(self.settings.model_dump_json(), os.getpid()), daemon=True)
        p.start()
        crud.register_worker(
            engine=self.engine,
            pid=p.pid,
            started=process_started(p.pid) or time.time(),
            parent_pid=os.getpid(),
            parent_started=process_started(os.getpid()) or time.time(),
        )
        self.procs.append(p)

    def supervise(self) -> None:
        """Replace dead workers; their runs are retried or failed with the reason."""
        with self.lock:
            if self.stopping:
                return  # stop() settles every worker's run
            for p in [p for p in self.procs if not p.is_alive()]:
                self.procs.remove(p)
                code = p.exitcode
                how = f"signal {-code}" if code is not None and code < 0 else f"exit {code}"
                self._reconcile({p.pid})
                crud.settle_orphans(engine=self.engine, pids={p.pid}, reason=f"worker process {p.pid} died ({how})")
                crud.forget_workers(engine=self.engine, pids={p.pid})
                self._spawn()

    @property
    def alive(self) -> int:
        return sum(p.is_alive() for p in self.procs)

    def drain(self) -> None:
        """Claim nothing more: every worker finishes its run (SIGTERM), none is replaced, and the
        grace period of ``settings.shutdown_grace_s`` starts. Called as the stop signal arrives."""
        with self.lock:
            if self.deadline is not None:
                return
            self.stopping = True
            self.deadline = time.monotonic() + self.settings.shutdown_grace_s
            for p in self.procs:
                if p.is_alive():
                    p.terminate()

    def stop(self) -> None:
        """Let running runs finish within the grace period; put the rest back in the queue."""
        self.drain()
        with self.lock:
            for p in self.procs:
                p.join(timeout=max(0.0, self.deadline - time.monotonic()))
            late = [p for p in self.procs if p.is_alive()]
            for p in late:
                p.kill()
                p.join()
            pids = {p.pid for p in self.procs}
            self._reconcile(pids)
            # Also the runs of a worker that ended in the grace period without recording its outcome.
            requeued = crud.requeue(engine=self.engine, pids=pids)
            if requeued:
                log.warning("%d runs did not finish within the grace period: queued again", len(requeued))
            crud.forget_workers(engine=self.engine, pids=pids)
            self.procs.clear()
