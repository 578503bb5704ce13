"""The one entry point every door (command line, service, pytest plugin) calls."""

from __future__ import annotations

import logging
import time
import warnings
from pathlib import Path

import numpy as np

from platoon.backends import backend_entry
from platoon.core.integrate import Progress
from platoon.errors import DesignError, StepSizeError
from platoon.results import RunResult, Trajectory, write_run_folder
from platoon.scenario.base import ScenarioBase
from platoon.scenario.kinds import kind_entry
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)


def run(
    scenario: ScenarioBase,
    *,
    out: Path | None = None,
    plots: bool = True,
    progress: Progress | None = None,
) -> RunResult:
    """Assemble a validated scenario once, simulate it on its backend, and optionally write its run folder.

    Parameters
    ----------
    scenario
        A validated scenario (:func:`platoon.load_scenario`).
    out
        Run folder to write; nothing is written when None.
    plots
        Whether the run folder gets ``plots/*.png``.
    progress
        Called with the simulated time reached [s]; may raise
        :class:`platoon.errors.RunStopped` to end the run there, ``cancelled``
        with what it recorded.

    Returns
    -------
    RunResult
        Also for runs that failed or diverged, with what was computed, and for
        scenarios whose design or integration step is refused before anything
        runs (status ``refused``, the refusal's words as the message, nothing
        recorded): a loop over scenarios needs no ``try``.
    """
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if scenario.variants():
            result = _compare(scenario, out, plots, progress)
        else:
            try:
                problem = kind_entry(scenario.kind).assemble(scenario)
                result = backend_entry(scenario.kind, scenario.backend).simulate(problem, progress)
            except (DesignError, StepSizeError) as exc:
                result = refused(scenario, exc)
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


def refused(scenario: ScenarioBase, exc: Exception) -> RunResult:
    """The result of a scenario refused before it ran: its reason and the refusal's type, no samples."""
    empty = Trajectory(np.zeros(0), [], {})
    return RunResult(scenario, RunStatus.REFUSED, str(exc), {"refused_by": type(exc).__name__}, empty)


def _compare(scenario: ScenarioBase, out: Path | None, plots: bool, progress: Progress | None) -> RunResult:
    """The runs a comparing scenario stands for, one :func:`run` each (:mod:`platoon.apps.platoon.compare`);
    each sub-run records its own warnings."""
    from platoon.apps.platoon.compare import compare

    def simulate(sub: ScenarioBase, folder: Path | None, each: Progress | None) -> RunResult:
        return run(sub, out=folder, plots=plots, progress=each)

    return compare(scenario, simulate, None if out is None else Path(out), plots, progress)
