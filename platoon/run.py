"""The one entry point every door (command line, service, pytest plugin) calls."""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable
from pathlib import Path

from platoon.results import RunResult, write_run_folder
from platoon.scenario.kinds import Scenario
from platoon.sim import backend_for

log = logging.getLogger(__name__)


def run(
    scenario: Scenario,
    *,
    out: Path | None = None,
    plots: bool = True,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Simulate a validated scenario; optionally write its run folder.

    Parameters
    ----------
    scenario
        A validated scenario (:func:`platoon.scenario.load_scenario`).
    out
        Run folder to write; nothing is written when None.
    plots
        Whether the run folder gets ``plots/*.png``.
    progress
        Called with the simulated time reached [s].

    Returns
    -------
    RunResult
        Also for runs that failed or diverged, with what was computed.
    """
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = backend_for(scenario)(scenario, progress)
    notes = [str(w.message) for w in caught]
    for note in notes:
        log.warning("%s", note)
    result.metrics = {
        "kind": scenario.kind,
        "backend": scenario.backend,
        "status": result.status,
        "message": result.message,
        "wall_time_s": time.perf_counter() - start,
        "warnings": notes,
        **result.metrics,
    }
    if out is not None:
        write_run_folder(result, Path(out), plots=plots)
    return result
