"""Worker processes: each claims queued runs from the database and runs them (one SUMO per process)."""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import signal
import time
from pathlib import Path

from platoon.errors import RunCancelled
from platoon.statuses import RunStatus
from services import crud
from services.core.config import Settings
from services.core.db import make_engine

log = logging.getLogger(__name__)

POLL_S = 0.1  # [s] idle wait between looks at the queue
PROGRESS_EVERY_S = 0.3  # [s] how often progress reaches the database
WORKER_NICENESS = 10  # [-] added to the workers' scheduling niceness


def run_one(settings: Settings, run_id: str) -> None:
    """Run a claimed run to its end and record the outcome (results written atomically by run())."""
    from platoon import load_scenario, run

    engine = make_engine(settings.url)
    row = crud.get_run(engine=engine, run_id=run_id)
    assert row is not None
    folder = settings.data_dir / "runs" / run_id
    scenario = load_scenario(json.loads(row.scenario))
    last = [0.0]

    def progress(t: float) -> None:
        if time.monotonic() - last[0] < PROGRESS_EVERY_S:
            return
        last[0] = time.monotonic()
        if (
            crud.set_progress(engine=engine, run_id=run_id, progress=min(t / scenario.duration, 0.999))
            == RunStatus.CANCELLED
        ):
            raise RunCancelled(f"run {run_id} cancelled")

    try:
        result = run(scenario, out=folder, plots=row.plots, progress=progress)
    except RunCancelled:
        return
    except Exception as exc:
        crud.finish_run(engine=engine, run_id=run_id, status=RunStatus.FAILED, error=f"{type(exc).__name__}: {exc}")
        return
    crud.finish_run(engine=engine, run_id=run_id, status=result.status, error=result.message or None)


def worker_main(settings_json: str) -> None:
    """A worker's loop: claim, run, repeat; exits on SIGTERM between runs."""
    settings = Settings.model_validate_json(settings_json)
    # Simulations yield the CPU to the API process: it must answer while every core runs a run.
    os.nice(WORKER_NICENESS)
    engine = make_engine(settings.url)
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    while not stop["now"]:
        row = crud.claim_run(engine=engine, pid=os.getpid())
        if row is None:
            time.sleep(POLL_S)
            continue
        run_one(settings, row.id)


class WorkerPool:
    """Keeps ``settings.workers`` worker processes alive and settles the runs of any that die."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.ctx = mp.get_context("spawn")
        self.procs: list[mp.process.BaseProcess] = []
        self.engine = make_engine(settings.url)

    def start(self) -> None:
        (self.settings.data_dir / "runs").mkdir(parents=True, exist_ok=True)
        # A restart finds runs left running by a crash: their workers are gone.
        crud.settle_orphans(engine=self.engine, pids=None, reason="the service stopped during the run")
        for _ in range(self.settings.workers):
            self._spawn()

    def _spawn(self) -> None:
        p = self.ctx.Process(target=worker_main, args=(self.settings.model_dump_json(),), daemon=True)
        p.start()
        self.procs.append(p)

    def supervise(self) -> None:
        """Replace dead workers; their runs are retried or failed with the reason."""
        dead = [p for p in self.procs if not p.is_alive()]
        for p in dead:
            self.procs.remove(p)
            code = p.exitcode
            how = f"signal {-code}" if code is not None and code < 0 else f"exit {code}"
            reason = f"worker process {p.pid} died ({how})"
            crud.settle_orphans(engine=self.engine, pids={p.pid}, reason=reason)
            self._spawn()

    @property
    def alive(self) -> int:
        return sum(p.is_alive() for p in self.procs)

    def stop(self) -> None:
        for p in self.procs:
            p.terminate()
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
        self.procs.clear()


def data_path(settings: Settings, run_id: str, *parts: str) -> Path:
    """A file of a run's folder; ids are uuids generated here, never paths from users."""
    return settings.data_dir.joinpath("runs", run_id, *parts)
