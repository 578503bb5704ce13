"""Error measures shared by every application: peaks, settling, string stability."""

from __future__ import annotations

import numpy as np


def settling_time(t: np.ndarray, errors: np.ndarray, tol: float) -> float | None:
    """First time after which every error stays below ``tol`` in magnitude.

    Parameters
    ----------
    t : (K,) ndarray
        Sample times [s].
    errors : (K, M) ndarray
        One column per agent (any unit; ``tol`` in the same unit).
    tol : float
        Settling band half-width.

    Returns
    -------
    float or None
        ``t[0]`` if the errors never leave the band, None if they are
        outside it at the last sample or there are no samples (a run that
        ended before the phase whose settling is asked for). A NaN error is
        outside the band.
    """
    if len(t) == 0:
        return None
    # "Not inside" rather than ">= tol": a NaN compares false both ways and must count as outside,
    # so that a run whose state went non-finite is never called settled.
    outside = np.any(~(np.abs(np.asarray(errors)) < tol), axis=tuple(range(1, np.ndim(errors))))
    if not outside.any():
        return float(t[0])
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return None
    return float(t[last + 1])


def string_stability_ratio(peaks: np.ndarray) -> float | None:
    r"""Largest amplification of the error peak along a string.

    .. math:: \max_{i \ge 2} \sup_t |\varepsilon_i| / \sup_t |\varepsilon_{i-1}|

    Parameters
    ----------
    peaks : (M,) ndarray
        ``sup_t |eps_i|`` for followers 1..M in platoon order.

    Returns
    -------
    float or None
        None when fewer than two followers or when no predecessor had an error.
    """
    peaks = np.asarray(peaks, dtype=float)
    if peaks.size < 2:
        return None
    prev, cur = peaks[:-1], peaks[1:]
    ok = prev > 0
    if not ok.any():
        return None
    return float(np.max(cur[ok] / prev[ok]))


def interval_measure(intervals: list[tuple[float, float]]) -> float:
    """Total length [s] of a union of ``(start, end)`` intervals."""
    total, reach = 0.0, -np.inf
    for a, b in sorted(intervals):
        a = max(a, reach)
        if b > a:
            total += b - a
            reach = b
    return total
