"""Safety and comfort of a platoon run: per-vehicle figures, and the conditions that make a run ``unsafe``.

A *violation* is one vehicle meeting one condition of
:data:`platoon.scenario.platoon.SAFETY_CONDITIONS`, kept as its first time,
the worst value it reached and when: ``{"condition", "vehicle", "t_s",
"worst", "t_worst_s", "detail"}``. The conditions the states show are found
here, at the record times, on every backend; a simulator adds what it alone
sees (SUMO's collisions and emergency braking, a member SUMO put elsewhere).
A run that would succeed ends ``unsafe`` when it met a condition of
``metrics.fail_on``; collisions, mismatches and reversing always count.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.scenario.platoon import ALWAYS_FAIL

MOVING = 0.5  # [m/s] below this a time gap is not defined (standstill)
REVERSE_TOL = 1e-3  # [m/s] a speed this far below zero is backing up, not the rounding of a standstill
LIMIT_SLACK = 1e-6  # [-] relative slack on a limit, for rounding


class ViolationLog:
    """The first time each vehicle met each condition, and the worst value it reached.

    Backends note what they see step by step (:meth:`note`); recorded series
    are added whole (:meth:`series`).
    """

    def __init__(self) -> None:
        self._found: dict[tuple[str, str], dict[str, Any]] = {}

    def note(
        self,
        condition: str,
        t: float,
        hit: np.ndarray,
        value: np.ndarray,
        names: Sequence[str],
        detail: str,
        *,
        worst: str = "max",
    ) -> None:
        """Record, at time ``t`` [s], the vehicles where ``hit`` (M,) is true, with their ``value`` (M,).

        ``detail`` is formatted with ``{worst}``; ``worst`` says which end of
        ``value`` is the worst (``max`` or ``min``).
        """
        for j in np.flatnonzero(hit):
            self._keep(condition, names[j], float(t), float(value[j]), detail, worst)

    def series(
        self,
        condition: str,
        t: np.ndarray,
        hit: np.ndarray,
        value: np.ndarray,
        names: Sequence[str],
        detail: str,
        *,
        worst: str = "max",
    ) -> None:
        """Record every column of ``hit`` (K, M) that is ever true: its first time and its worst ``value``."""
        for j in np.flatnonzero(hit.any(axis=0)):
            rows = np.flatnonzero(hit[:, j])
            vals = value[rows, j]
            k = rows[int(np.argmax(vals) if worst == "max" else np.argmin(vals))]
            self._keep(condition, names[j], float(t[rows[0]]), float(value[rows[0], j]), detail, worst)
            self._keep(condition, names[j], float(t[k]), float(value[k, j]), detail, worst)

    def _keep(self, condition: str, vehicle: str, t: float, value: float, detail: str, worst: str) -> None:
        entry = self._found.get((condition, vehicle))
        if entry is None:
            self._found[(condition, vehicle)] = {
                "condition": condition,
                "vehicle": vehicle,
                "t_s": t,
                "worst": value,
                "t_worst_s": t,
                "detail": detail.format(worst=value),
            }
            return
        entry["t_s"] = min(entry["t_s"], t)
        if (value > entry["worst"]) if worst == "max" else (value < entry["worst"]):
            entry.update(worst=value, t_worst_s=t, detail=detail.format(worst=value))

    def entries(self) -> list[dict[str, Any]]:
        """Every violation, by time of first occurrence."""
        return sorted(self._found.values(), key=lambda v: (v["t_s"], v["condition"], v["vehicle"]))


def safety(
    problem: PlatoonProblem, t: np.ndarray, X: np.ndarray, u: np.ndarray, gaps: np.ndarray, found: ViolationLog
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Safety and comfort figures of a run; the violations the recorded states show are added to ``found``.

    Parameters
    ----------
    t : (K,) ndarray
        Record times [s].
    X : (K, n, 3) ndarray
        States ``[p, v, a]``.
    u : (K, n) ndarray
        Commanded accelerations [m/s^2].
    gaps : (K, N) ndarray
        Bumper-to-bumper gaps of the followers to the vehicle ahead [m].
    found
        The run's violations so far (a simulator's own).

    Returns
    -------
    overall : dict
        ``peak_abs_accel_mps2``, ``peak_abs_jerk_mps3``, ``rms_accel_mps2`` over every vehicle;
        ``min_time_gap_s``, ``min_ttc_s``, ``time_below_time_gap_s`` over the followers;
        ``saturated_fraction`` of (vehicle, sample) pairs at a limit.
    per_follower : list of dict
        The same figures of each follower.
    """
    spec = problem.scenario.metrics
    ro = problem.roles
    fol, ahead = ro["followers"], ro["ahead"]
    ids, followers = problem.ids, problem.follower_ids
    fleet, limits = problem.fleet, problem.limits
    v, a = X[..., 1], X[..., 2]
    b = fleet.linearising_input(u, v, a)
    jerk = fleet.jerk(v, a, b)
    dt = np.diff(t, append=t[-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        time_gap = np.where(v[:, fol] > MOVING, gaps / v[:, fol], np.inf)
        closing = v[:, fol] - v[:, ahead]
        ttc = np.where(closing > 0, gaps / closing, np.inf)
    below = time_gap < spec.min_time_gap
    band = limits.jerk_band
    at_limit = (
        (u <= limits.min_accel * (1 - LIMIT_SLACK))
        | (u >= limits.max_accel * (1 - LIMIT_SLACK))
        | (np.abs(u - a) >= band * (1 - LIMIT_SLACK))
        | (b <= fleet.force_min)
        | (b >= fleet.force_max)
    )

    # Per vehicle in one pass each. The columns are made contiguous so that every mean sums its column
    # pairwise, as numpy sums a single column: the figures stay what a per-vehicle loop gives.
    peak_accel, peak_jerk = np.abs(a).max(axis=0), np.abs(jerk).max(axis=0)
    rms = np.sqrt(np.mean(np.ascontiguousarray((a**2).T), axis=1))
    saturated = np.mean(np.ascontiguousarray(at_limit.T), axis=1)
    min_gap, min_ttc = _finite_min(time_gap, axis=0), _finite_min(ttc, axis=0)
    below_s = np.zeros(fol.size)
    for k in np.flatnonzero(below.any(axis=0)):
        below_s[k] = dt[below[:, k]].sum()
    per_follower = [
        {
            "peak_abs_accel_mps2": float(peak_accel[j]),
            "peak_abs_jerk_mps3": float(peak_jerk[j]),
            "rms_accel_mps2": float(rms[j]),
            "saturated_fraction": float(saturated[j]),
            "min_time_gap_s": min_gap[k],
            "min_ttc_s": min_ttc[k],
            "time_below_time_gap_s": float(below_s[k]),
        }
        for k, j in enumerate(fol.tolist())
    ]
    overall = {
        "peak_abs_accel_mps2": float(np.abs(a).max()),
        "peak_abs_jerk_mps3": float(np.abs(jerk).max()),
        "rms_accel_mps2": float(np.sqrt(np.mean(a**2))),
        "min_time_gap_s": _finite_min(time_gap),
        "min_ttc_s": _finite_min(ttc),
        "time_below_time_gap_s": max((p["time_below_time_gap_s"] for p in per_follower), default=0.0),
        "saturated_fraction": float(at_limit.mean()),
    }
    slack = 1 + LIMIT_SLACK
    found.series("collision", t, gaps <= 0.0, gaps, followers, "bumper gap {worst:.3g} m", worst="min")
    found.series("time_gap", t, below, time_gap, followers, "time gap {worst:.3g} s", worst="min")
    found.series("ttc", t, ttc < spec.min_ttc, ttc, followers, "time to collision {worst:.3g} s", worst="min")
    beyond = (a > limits.max_accel * slack) | (a < limits.min_accel * slack)
    found.series("accel", t, beyond, np.abs(a), ids, "|a| = {worst:.3g} m/s^2")
    found.series("reversing", t, v < -REVERSE_TOL, v, ids, "speed {worst:.3g} m/s", worst="min")
    max_jerk = band / fleet.tau
    found.series("jerk", t, np.abs(jerk) > max_jerk * slack, np.abs(jerk), ids, "|jerk| = {worst:.3g} m/s^3")
    return overall, per_follower


def _finite_min(values: np.ndarray, axis: int | None = None) -> float | list[float | None] | None:
    """The least finite value, None where there is none; with ``axis``, a list of them along it."""
    least = np.where(np.isfinite(values), values, np.inf).min(axis=axis, initial=np.inf)
    if axis is None:
        return float(least) if np.isfinite(least) else None
    return [float(m) if np.isfinite(m) else None for m in least.tolist()]


def verdict(found: Sequence[dict[str, Any]], fail_on: Sequence[str]) -> str | None:
    """Why a run that met a condition of ``fail_on`` (or one that always fails) is unsafe, else None."""
    failing = [v for v in found if v["condition"] in {*fail_on, *ALWAYS_FAIL}]
    if not failing:
        return None
    head = "; ".join(f"{v['condition']} of {v['vehicle']} at t = {v['t_s']:.6g} s ({v['detail']})" for v in failing[:3])
    more = f"; and {len(failing) - 3} more" if len(failing) > 3 else ""
    return f"unsafe: {head}{more}"
