"""What every backend shares: record times, whole-run integration with a check hook, the divergence check."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from platoon.core.expint import Fallback
from platoon.core.integrate import Check, IntegrationResult, Piece, Progress, Substeps, integrate
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)


def record_times(duration: float, interval: float) -> np.ndarray:
    """``0, interval, 2 interval, ...`` up to and including ``duration`` [s], strictly increasing, ending
    at ``duration`` itself."""
    n = int(np.floor(duration / interval + 1e-9))
    times = np.arange(n + 1) * interval
    if n > 0 and np.isclose(times[-1], duration):
        # n interval rounds a hair past the duration as often as short of it (3 x 0.1 > 0.3): it is the end.
        times[-1] = duration
        return times
    return np.append(times, duration) if times[-1] < duration else times


# An adaptive solver may take this many times the steps the run's budget counts (duration / integrator.step),
# and at least ADAPTIVE_MIN_STEPS: its own steps are not known before it runs, the budget's are.
ADAPTIVE_STEPS_PER_BUDGETED = 10
ADAPTIVE_MIN_STEPS = 10_000


def adaptive_step_bound(duration: float, step: float) -> int:
    """The most steps an adaptive solver takes over a run of ``duration`` [s] budgeted at ``step`` [s]."""
    return max(ADAPTIVE_MIN_STEPS, ADAPTIVE_STEPS_PER_BUDGETED * math.ceil(duration / step))


def sample_stride(step: float, interval: float) -> int:
    """Every how many steps of ``step`` [s] a simulator on its own clock records (at least every step)."""
    return max(1, round(interval / step))


def integrate_run(
    piece: Piece,
    y0: np.ndarray,
    duration: float,
    integrator,
    breakpoints: Sequence[float],
    progress: Progress | None,
    check: Check | None = None,
    substeps: Substeps | None = None,
    fallback: Fallback | None = None,
) -> IntegrationResult:
    """Integrate a whole run with a scenario's integrator settings; a run that went wrong is logged and kept.

    Parameters
    ----------
    piece, y0, breakpoints, progress, check, substeps, fallback
        As :func:`platoon.core.integrate.integrate` takes them.
    duration
        [s].
    integrator
        A scenario's integrator section: ``method``, ``step``,
        ``record_interval``, ``rtol``, ``atol``.
    """
    res = integrate(
        piece,
        (0.0, duration),
        y0,
        record_times(duration, integrator.record_interval),
        method=integrator.method,
        step=integrator.step,
        breakpoints=breakpoints,
        rtol=integrator.rtol,
        atol=integrator.atol,
        check=check,
        progress=progress,
        substeps=substeps,
        fallback=fallback,
        max_solver_steps=adaptive_step_bound(duration, integrator.step),
    )
    if res.status not in (RunStatus.SUCCEEDED, RunStatus.CANCELLED):  # a stop on request is not a fault
        log.warning("%s", res.message)
    return res


def divergence(
    t: float,
    values: np.ndarray,
    names: Sequence[str],
    threshold: float,
    *,
    quantity: str,
    unit: str,
    field: str,
) -> str | None:
    """Why a run diverged at ``t`` [s] when one of ``values`` (one per agent) exceeds ``threshold`` in
    magnitude, else None.

    ``quantity`` and ``unit`` say what the values are; ``field`` is the
    scenario field that sets the threshold. A NaN value exceeds every threshold.
    """
    magnitude = np.abs(values)
    k = int(np.argmax(magnitude))  # the first NaN where there is one
    # "Not within" rather than "> threshold": a NaN value compares false both ways and has diverged.
    if not magnitude[k] <= threshold:
        return (
            f"diverged at t = {t:.6g} s: {quantity} of {names[k]} is {magnitude[k]:.4g} {unit} "
            f"({field} = {threshold:g} {unit})"
        )
    return None
