"""Running a planned sweep: each simulation a task in its own worker process, on a local pool or Dask.

libsumo holds one simulation per process, so tasks never share a process at
once: the local pool is :class:`concurrent.futures.ProcessPoolExecutor`
(spawned workers, one task at a time each), Dask runs one thread per worker
process. The batch's own process stores each row as its task ends
(:class:`platoon.batch.store.BatchFolder`), so a batch killed at any moment
loses at most the tasks in flight and a second run into the same folder
runs only what is missing. A task whose worker dies is retried ``retries``
times; past them it is a ``failed`` row that the next run tries again.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from platoon.batch.store import BatchFolder
from platoon.batch.sweep import Plan, Task
from platoon.batch.table import summary, table, to_csv, unknown_metrics, write_table
from platoon.batch.task import row_of, run_task, start_worker
from platoon.errors import PlatoonError
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

LINE_EVERY_S = 30.0  # [s] between progress lines where standard error is not a terminal

Rows = Iterator[tuple[str, dict[str, Any], bool]]
"""What an executor yields as tasks end: key, row, and whether the row is an outcome to store."""


@dataclass
class BatchOutcome:
    """What :func:`run_batch` did.

    Attributes
    ----------
    lines : list of dict
        The results table, one row per task (:func:`platoon.batch.table.table`).
    ran, skipped : int
        Simulations run now, and found done in the folder.
    lost : int
        Simulations whose worker died past the retries (run again next time).
    interrupted : bool
        Stopped by Ctrl-C; the table then has ``pending`` rows.
    unknown_metrics : list of str
        Metrics of the sweep that no run had (a typo, or another kind's).
    unwritten : int
        Simulations run now whose run folder (``keep_runs``) could not be
        written (``run_folder_error`` in their rows; run again to write them).
    plot_error : str or None
        Why the summary plots were not drawn.
    """

    folder: Path
    plan: Plan
    lines: list[dict[str, Any]]
    ran: int
    skipped: int
    lost: int
    interrupted: bool
    wall_time_s: float
    files: list[Path] = field(default_factory=list)
    unknown_metrics: list[str] = field(default_factory=list)
    unwritten: int = 0
    plot_error: str | None = None

    def counts(self) -> dict[str, int]:
        """Tasks by status."""
        out: dict[str, int] = {}
        for line in self.lines:
            out[line["status"]] = out.get(line["status"], 0) + 1
        return out


def _lost(reason: str) -> dict[str, Any]:
    return row_of({"status": RunStatus.FAILED, "message": reason})


def _local(
    todo: list[Task],
    workers: int,
    retries: int,
    folder_for: Callable[[Task], str | None],
    plots: bool,
    fn: Callable[..., dict[str, Any]] = run_task,
    log: str | None = None,
) -> Rows:
    """Tasks on a local process pool; a pool that breaks (a worker died) is replaced for the rest.

    ``fn(scenario, folder, plots, marker)`` runs one task in a worker (:func:`run_task`); the workers'
    standard streams go to ``log`` when given. The tasks
    that were running when a worker died are suspects: one alone is charged an attempt; several
    run again one at a time, where a death names its task, so that one crashing simulation does
    not use up the retries of those that ran beside it.
    """
    pending = {t.key: t for t in todo}
    attempts = dict.fromkeys(pending, 0)
    alone: set[str] = set()
    markers = Path(tempfile.mkdtemp(prefix="platoon-batch-"))
    ctx = mp.get_context("spawn")  # a forked worker would inherit this process's threads and open files
    try:
        while pending:
            solo = next((k for k in pending if k in alone), None)
            batch = [pending[solo]] if solo else list(pending.values())
            pool = ProcessPoolExecutor(
                min(workers, len(batch)), mp_context=ctx, initializer=start_worker, initargs=(os.getpid(), log)
            )
            futures = {pool.submit(fn, t.scenario, folder_for(t), plots, str(markers / t.key)): t for t in batch}
            broken = False
            try:
                waiting = set(futures)
                while waiting and not broken:
                    done, waiting = wait(waiting, return_when=FIRST_COMPLETED)
                    for fut in done:
                        try:
                            row = fut.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        del pending[futures[fut].key]
                        yield futures[fut].key, row, True
            except BaseException:
                _stop(pool)
                raise
            if not broken:
                pool.shutdown()
                continue
            _stop(pool)
            suspects = [t.key for t in batch if t.key in pending and (markers / t.key).exists()]
            for key in suspects:
                (markers / key).unlink(missing_ok=True)
            if len(suspects) > 1:
                alone.update(suspects)
                continue
            for key in suspects:
                attempts[key] += 1
                if attempts[key] > retries:
                    del pending[key]
                    yield key, _lost(f"its worker process died {attempts[key]} times (--retries {retries})"), False
    finally:
        shutil.rmtree(markers, ignore_errors=True)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: queued tasks are dropped and running ones killed (their rows are not stored)."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor has no public way to kill them
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.kill()
    for p in processes:
        p.join(timeout=5)


def _dask(
    todo: list[Task],
    workers: int,
    scheduler: str,
    retries: int,
    folder_for: Callable[[Task], str | None],
    plots: bool,
) -> Rows:
    """Tasks on ``dask.distributed``: a scheduler's address, or ``local`` for a :class:`LocalCluster`."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise PlatoonError("--scheduler needs Dask's distributed scheduler: pip install 'platoon[dask]'") from None
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,  # libsumo: one simulation per process at a time
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout=30)
    try:
        futures = {
            client.submit(
                run_task, t.scenario, folder_for(t), plots, key=f"platoon-{t.key}", pure=False, retries=retries
            ): t
            for t in todo
        }
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                yield task.key, fut.result(), True
            except Exception as exc:  # KilledWorker and the like: the cluster lost the task past its retries
                yield task.key, _lost(f"{type(exc).__name__}: {exc}"), False
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_batch(
    plan: Plan,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int = 1,
    keep_runs: bool = False,
    plots: bool = True,
    progress: bool = False,
) -> BatchOutcome:
    """Run every task of ``plan`` not yet done in ``out``, then write the results.

    Parameters
    ----------
    plan
        A planned sweep (:func:`platoon.batch.sweep.load_sweep`).
    out
        The batch folder (:mod:`platoon.batch.store`); running into it again
        skips what is done (with ``keep_runs``, what also has its run folder).
    workers
        Worker processes; default: this machine's cores.
    scheduler
        None for the local pool, ``local`` for a Dask ``LocalCluster`` of
        ``workers`` processes, or a Dask scheduler's address (``tcp://...``).
    retries
        How often a task whose worker died is tried again.
    keep_runs
        Write each task's run folder (with plots) to ``out/runs/KEY``; with a
        remote scheduler ``out`` must be a path the workers share.
    plots
        Write the summary plots (``out/plots``); one that cannot be drawn is
        ``plot_error`` in ``batch.json``, the tables written all the same.
    progress
        Show a progress bar on standard error (done, failed, remaining, ETA).

    Returns
    -------
    BatchOutcome
        Also after Ctrl-C (``interrupted``), with what was done.
    """
    start = time.perf_counter()
    workers = max(1, workers or os.cpu_count() or 1)
    folder = BatchFolder(out)
    folder.prepare()
    unique = plan.unique()
    rows = folder.done(set(unique))
    if keep_runs:  # a task whose run folder is missing (or was never written) is not done
        rows = {key: row for key, row in rows.items() if (folder.run_folder(key) / "metrics.json").is_file()}
    skipped = len(rows)
    todo = [t for key, t in unique.items() if key not in rows]
    folder.write_json("batch.json", {**plan.describe(), "state": "running"})

    def folder_for(task: Task) -> str | None:
        return str(folder.run_folder(task.key).resolve()) if keep_runs else None

    ran = lost = unwritten = 0
    interrupted = False
    bar = _Bar(len(unique), skipped, progress)
    try:
        if todo:
            rows_of = (
                _local(todo, workers, retries, folder_for, keep_runs, log=str(folder.root / "workers.log"))
                if scheduler is None
                else _dask(todo, workers, scheduler, retries, folder_for, keep_runs)
            )
            # Closed explicitly: Ctrl-C between two rows must still stop the pool or the cluster now.
            with contextlib.closing(rows_of):
                for key, row, outcome in rows_of:
                    rows[key] = row
                    if outcome:
                        folder.store(key, row)
                        ran += 1
                        unwritten += "run_folder_error" in row["metrics"]
                    else:
                        lost += 1
                    bar.update(row["status"])
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    lines = table(plan, rows)
    files = write_table(lines, folder.root)
    points = summary(plan, lines)
    summary_path = folder.root / "summary.csv"
    summary_path.write_text(to_csv(points), encoding="utf-8")
    files.append(summary_path)
    plot_error = None
    if plots and not interrupted:
        from platoon.batch.plots import summary_plots

        try:
            files += summary_plots(plan, lines, folder.plots)
        except Exception as exc:  # a figure that cannot be drawn must not leave the batch without its state
            plot_error = f"{type(exc).__name__}: {exc}"
            log.warning("%s: summary plots not drawn: %s", folder.root, plot_error)
    outcome = BatchOutcome(
        folder.root,
        plan,
        lines,
        ran,
        skipped,
        lost,
        interrupted,
        time.perf_counter() - start,
        files,
        unknown_metrics(plan, rows),
        unwritten,
        plot_error,
    )
    for name in outcome.unknown_metrics:
        log.warning("metric %r is not among the runs' metrics: its column is empty", name)
    folder.write_json(
        "batch.json",
        {
            **plan.describe(),
            "state": "interrupted" if interrupted else "done",
            "counts": outcome.counts(),
            "ran": ran,
            "skipped": skipped,
            "lost": lost,
            "wall_time_s": outcome.wall_time_s,
            "unknown_metrics": outcome.unknown_metrics,
            "unwritten_run_folders": unwritten,
            **({"plot_error": plot_error} if plot_error else {}),
        },
    )
    return outcome


class _Bar:
    """Done, failed and remaining simulations with an ETA on standard error: a bar on a terminal, else a
    line every :data:`LINE_EVERY_S` and at the end (a CI log or a file)."""

    def __init__(self, total: int, done: int, shown: bool) -> None:
        from tqdm import tqdm

        self.total, self.done, self.initial, self.failed = total, done, done, 0
        self.lines = shown and not sys.stderr.isatty()
        self.start = self.last = time.monotonic()
        self.tqdm = tqdm(
            total=total,
            initial=done,
            unit="run",
            desc="batch",
            disable=not (shown and sys.stderr.isatty()),
            bar_format="{desc}: {n}/{total} done, {postfix} |{bar}| [{elapsed}<{remaining}]",
            file=sys.stderr,
        )
        self.tqdm.set_postfix_str(self._counts(), refresh=False)

    def _counts(self) -> str:
        return f"{self.failed} not succeeded, {self.total - self.done} left"

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status != RunStatus.SUCCEEDED
        self.tqdm.set_postfix_str(self._counts(), refresh=False)
        self.tqdm.update(1)
        now = time.monotonic()
        if self.lines and (now - self.last >= LINE_EVERY_S or self.done == self.total):
            self.last = now
            rate = (self.done - self.initial) / max(now - self.start, 1e-9)  # [runs/s] in this invocation
            eta = (self.total - self.done) / rate
            print(
                f"batch: {self.done}/{self.total} done, {self._counts()}, ETA {eta:.0f} s", file=sys.stderr, flush=True
            )

    def close(self) -> None:
        self.tqdm.close()
