"""One task of a batch, as a worker process runs it: validate, run, and hand back a row.

:func:`run_task` is what a process pool or a Dask worker calls; it never
raises for a run that went wrong (that is the row's status), so that a
worker's death is the only thing its scheduler has to retry. Workers of a
local pool watch their parent and exit when it is gone (killed, say), so an
interrupted batch leaves no simulations running for nobody, and write what
the simulators print to the batch folder's ``workers.log``.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from pathlib import Path
from typing import Any

from platoon.results import metrics_document, write_run_folder
from platoon.statuses import RunStatus

PARENT_CHECK_S = 0.5  # [s] how often a pool worker looks whether the batch that started it still lives


def row_of(metrics: dict[str, Any], wall_time_s: float | None = None) -> dict[str, Any]:
    """A task's row from its run's metrics as ``metrics.json`` holds them.

    Returns
    -------
    dict
        ``status``, ``reason`` (None when it succeeded), ``metrics`` (every
        scalar figure: numbers, strings, booleans, None) and ``wall_time_s``
        (the run's own, without process start or writing).
    """
    scalars = {
        k: v
        for k, v in metrics.items()
        if k not in ("status", "message", "wall_time_s") and (isinstance(v, bool | int | float | str) or v is None)
    }
    return {
        "status": str(metrics.get("status", RunStatus.FAILED)),
        "reason": metrics.get("message") or None,
        "metrics": scalars,
        "wall_time_s": metrics.get("wall_time_s") if wall_time_s is None else wall_time_s,
    }


def run_task(
    scenario: dict[str, Any], folder: str | None = None, plots: bool = False, marker: str | None = None
) -> dict[str, Any]:
    """Run one resolved scenario and return its row (:func:`row_of`) plus ``pid``.

    Parameters
    ----------
    scenario
        The resolved scenario of the task.
    folder
        Its run folder, written when given (``--keep-runs``); when it cannot be
        written the row keeps the run's status and says why in
        ``metrics.run_folder_error``.
    plots
        Whether that folder gets plots.
    marker
        A file that exists while the task runs: when a worker dies, the
        tasks with a marker are the ones that were running.
    """
    from platoon import load_scenario, run

    start = time.perf_counter()
    # A batch's workers would print every run's warnings (a fallback switch, say) into one terminal;
    # each run keeps them in its metrics (``warnings``) instead.
    logger = logging.getLogger("platoon")
    level = logger.level
    logger.setLevel(logging.ERROR)
    if marker:
        Path(marker).write_text(str(os.getpid()))
    try:
        result = run(load_scenario(scenario), plots=plots)
        unwritten = None
        if folder:
            try:
                write_run_folder(result, Path(folder), plots=plots)
            except OSError as exc:
                # The run's row stands (it is the batch's result); the next batch into this folder runs it
                # again for the folder it lacks.
                unwritten = f"{type(exc).__name__}: {exc}"
        row = row_of(metrics_document(result.metrics))
        if unwritten:
            row["metrics"]["run_folder_error"] = unwritten
    except Exception as exc:  # a bug or a simulator's crash that escaped the run: the row says which
        reason = f"{type(exc).__name__}: {exc}"
        row = row_of({"status": RunStatus.FAILED, "message": reason}, time.perf_counter() - start)
    finally:
        logger.setLevel(level)
        if marker:
            Path(marker).unlink(missing_ok=True)
    row["pid"] = os.getpid()
    return row


def start_worker(parent: int, log: str | None = None) -> None:
    """A pool worker's initializer: exit soon after ``parent`` is gone; write the simulators' own output
    (SUMO's warnings go to the process's standard streams) to ``log`` instead of the batch's terminal."""
    if log:
        fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, daemon=True, name="platoon-batch-parent").start()
