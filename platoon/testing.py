"""Checks of platoon runs for a user's own pytest suite, and the run cache behind the ``platoon_run`` fixture.

The fixture comes with the package's pytest plugin (:mod:`platoon.pytest_plugin`,
loaded by pytest whenever the package is installed)::

    from platoon.testing import assert_converges

    def test_my_platoon(platoon_run):
        result = platoon_run("hu2020-platoon-pf", overrides={"vehicles.1.tau": 0.4})
        assert_converges(result, tol_m=1e-3, by_s=30)

Every ``assert_*`` function takes a :class:`platoon.results.RunResult` of a
platoon run (``kind: platoon``) and raises :class:`AssertionError` naming the
vehicle, the time [s], the amount and the bound of each violation, worst first.
A result of another kind is a :class:`TypeError`; a bound that is not a finite
number, or a quantity the result did not record, is a :class:`ValueError`.
Followers are every platoon member but its leader, in platoon order
(``result.scenario.platoons``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np

from platoon.apps.platoon.safety import MOVING
from platoon.backends import backends_for
from platoon.results import RunResult, write_run_folder
from platoon.run import run
from platoon.scenario.base import ScenarioBase
from platoon.scenario.load import load_scenario
from platoon.statuses import RunStatus

__all__ = [
    "RunCache",
    "assert_converges",
    "assert_min_gap",
    "assert_min_time_gap",
    "assert_no_collision",
    "assert_peak_accel",
    "assert_string_stable",
    "resolved_key",
]

SHOWN = 5  # violations written out in one message; the rest are counted

Measure = Literal["spacing", "gap", "accel"]
_MEASURES: dict[str, tuple[str, str, str]] = {
    # measure: (trajectory column, what it is, unit)
    "spacing": ("eps", "|spacing error|", "m"),
    "gap": ("gap_err", "|gap error|", "m"),
    "accel": ("a", "|acceleration|", "m/s^2"),
}


def resolved_key(scenario: ScenarioBase) -> str:
    """The canonical JSON of a validated scenario: equal for two scenarios exactly when they resolve alike.

    Parameters
    ----------
    scenario
        A validated scenario (:func:`platoon.load_scenario`).

    Returns
    -------
    str
        Its resolved form (every default filled in) as JSON with sorted keys.
    """
    return json.dumps(scenario.resolved(), sort_keys=True, separators=(",", ":"))


class RunCache:
    """Runs scenarios once per resolved scenario and hands out the shared results.

    This is what the ``platoon_run`` fixture calls. Two calls whose scenarios
    resolve to the same scenario (the same canonical JSON of the validated
    model, after overrides and backend) return the same
    :class:`~platoon.results.RunResult` object, so a suite that checks one
    run in several tests simulates it once. Tests share that object: treat
    it as read-only.

    Parameters
    ----------
    folder
        Called once, on the first call that asks for a run folder; returns
        the folder under which run folders are written.
    default_backend
        The backend of every call that names none, for scenario kinds that
        have a backend of that name (``--platoon-backend``); kinds that have
        none keep their own. None: each scenario's own backend.
    """

    def __init__(self, folder: Callable[[], Path], default_backend: str | None = None) -> None:
        self._folder = folder
        self._base: Path | None = None
        self.default_backend = default_backend
        self._results: dict[str, RunResult] = {}

    def __len__(self) -> int:
        """How many distinct scenarios were simulated."""
        return len(self._results)

    def __call__(
        self,
        scenario: str | Path | Mapping[str, Any] | ScenarioBase,
        overrides: Mapping[str, Any] | None = None,
        backend: str | None = None,
        *,
        out: bool = False,
        plots: bool = False,
    ) -> RunResult:
        """The result of a scenario's run, simulated on the first call that resolves to it.

        Parameters
        ----------
        scenario
            A built-in name, a YAML / JSON file path, a mapping or a validated scenario.
        overrides
            ``{dotted.path: value}``, as ``platoon run --set`` takes them
            (``{"vehicles.1.tau": 0.4}``: vehicle 1's engine lag [s]).
        backend
            The backend to run on; None: the ``--platoon-backend`` option's, else the scenario's own.
        out
            Whether the run gets a run folder (``scenario.json``, ``metrics.json``,
            ``timeseries.csv``) under the session's temporary folder;
            ``result.out_dir`` then says where. Nothing is written otherwise.
        plots
            Whether that folder gets ``plots/*.png`` (only with ``out``).

        Returns
        -------
        RunResult
            Shared with every other call that resolves to the same scenario.

        Raises
        ------
        ScenarioError
            The scenario, an override or the backend is refused (naming the field).
            A design or integration step refused before anything runs is a
            result with status ``refused`` (:func:`platoon.run.run`).
        """
        model = load_scenario(scenario, overrides, backend=backend)
        default = self.default_backend
        if backend is None and default not in (None, model.backend) and default in backends_for(model.kind):
            model = load_scenario(model, backend=default)
        key = resolved_key(model)
        result = self._results.get(key)
        if result is None:
            result = self._results[key] = run(model)
        if out and (result.out_dir is None or (plots and "plots" not in result.metrics)):
            if self._base is None:
                self._base = self._folder()
            digest = hashlib.sha256(key.encode()).hexdigest()[:12]
            write_run_folder(result, self._base / f"{model.name}-{digest}", plots=plots)
        return result


def _platoon_of(result: RunResult, check: str) -> dict[str, list[str]]:
    """The platoons of a platoon run's scenario; a result of another kind is a TypeError."""
    scenario = getattr(result, "scenario", None)
    kind = getattr(scenario, "kind", None)
    if kind != "platoon":
        what = f"a {kind!r} run" if kind is not None else f"a {type(result).__name__}"
        raise TypeError(f"{check} checks a platoon run (kind 'platoon'), not {what}")
    if result.status == RunStatus.REFUSED:
        # Nothing was recorded: a bound on the samples would hold for none and pass.
        raise AssertionError(f"{check}: the run was refused before it started: {result.message}")
    return scenario.platoons


def _followers(result: RunResult, check: str) -> list[tuple[str, str]]:
    """``(predecessor, follower)`` id pairs of every platoon, in platoon order."""
    return [(ahead, me) for members in _platoon_of(result, check).values() for ahead, me in itertools.pairwise(members)]


def _column(result: RunResult, name: str, check: str) -> np.ndarray:
    """A recorded (K, A) series; a result without it is a ValueError naming what it has."""
    columns = result.trajectory.columns
    if name not in columns:
        raise ValueError(f"{check}: the run recorded no {name!r} column (it has {sorted(columns)})")
    return np.asarray(columns[name], dtype=float)


def _bound(value: float, name: str, check: str, *, positive: bool = False) -> float:
    """A bound as a float; one that is negative (or zero where ``positive``) or not finite is a ValueError."""
    value = float(value)
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        wanted = "a positive" if positive else "a non-negative"
        raise ValueError(f"{check}: {name} must be {wanted} finite number, got {value!r}")
    return value


def _worst_first(amounts: np.ndarray, larger_is_worse: bool) -> np.ndarray:
    """Sort keys that put a non-finite amount (a diverged state) first, then the worst."""
    key = amounts if larger_is_worse else -amounts
    return np.where(np.isfinite(amounts), key, np.inf)


def _fail(headline: str, rows: list[tuple[float, str]]) -> None:
    """Raise AssertionError: the headline, then the worst ``SHOWN`` rows (``(severity, text)``), then a count."""
    rows = sorted(rows, key=lambda r: r[0], reverse=True)
    lines = [f"  {text}" for _, text in rows[:SHOWN]]
    if len(rows) > SHOWN:
        lines.append(f"  and {len(rows) - SHOWN} more")
    raise AssertionError("\n".join([headline, *lines]))


def assert_converges(result: RunResult, tol_m: float, by_s: float) -> None:
    """Assert that every follower's spacing error stays within ``tol_m`` from ``by_s`` to the end.

    Parameters
    ----------
    result
        A platoon run.
    tol_m
        Bound on ``|eps_i|`` [m], the trajectory's ``eps`` column; strict (``|eps_i| < tol_m``).
    by_s
        Time from which the bound holds [s], to the end of the run.

    Raises
    ------
    AssertionError
        When the run did not succeed, ended before ``by_s``, or a follower's
        ``|eps_i|`` reached ``tol_m`` at or after ``by_s`` (its worst value and when).
    """
    __tracebackhide__ = True
    check = "assert_converges"
    tol_m = _bound(tol_m, "tol_m", check, positive=True)
    by_s = _bound(by_s, "by_s", check)
    pairs = _followers(result, check)
    t = result.trajectory.t
    t_end = float(t[-1]) if t.size else 0.0
    if result.status != RunStatus.SUCCEEDED:
        raise AssertionError(f"{check}: the run ended {result.status} at t = {t_end:.6g} s: {result.message}")
    if t_end < by_s:
        raise AssertionError(f"{check}: the run ended at t = {t_end:.6g} s, before by_s = {by_s:.6g} s")
    eps = _column(result, "eps", check)
    after = t >= by_s
    times = t[after]
    agents = result.trajectory.agents
    rows = []
    for _, vid in pairs:
        series = np.abs(eps[after, agents.index(vid)])
        bad = ~(series < tol_m)  # NaN counts: a follower that lost its state has not converged
        if bad.any():
            severity = _worst_first(series, larger_is_worse=True)
            k = int(np.argmax(severity))
            first = float(times[np.argmax(bad)])
            rows.append(
                (
                    float(severity[k]),
                    f"{vid} at t = {times[k]:.6g} s: |spacing error| = {series[k]:.6g} m "
                    f"(first at or above the bound at t = {first:.6g} s)",
                )
            )
    if rows:
        _fail(f"{check}: spacing error not within {tol_m:.4g} m from t = {by_s:.6g} s on:", rows)


def assert_string_stable(
    result: RunResult,
    max_ratio: float = 1.0,
    *,
    atol: float = 0.0,
    measure: Measure = "spacing",
) -> None:
    r"""Assert that the peak of a measure does not grow from follower to follower along each platoon.

    For consecutive followers i-1, i of a platoon (the leader excluded):

    .. math:: \sup_t |x_i(t)| \le \mathrm{max\_ratio} \, \sup_t |x_{i-1}(t)| + \mathrm{atol}

    With ``atol = 0`` and ``measure="spacing"`` this holds exactly when the
    run's ``string_stability_ratio`` is at most ``max_ratio``, except that a
    follower behind one whose peak is 0 fails here as soon as its own peak
    exceeds ``atol``, where the metric leaves that pair out.

    Parameters
    ----------
    result
        A platoon run.
    max_ratio
        Largest admitted ratio of consecutive peaks [-]; 1.0 is strict non-increase, 1.05 admits 5 %.
    atol
        Absolute slack [m, or m/s^2 for ``accel``], for peaks at the level of rounding.
    measure
        ``"spacing"``: spacing error ``eps`` [m]; ``"gap"``: the error of the
        gap to the predecessor, ``gap_err`` [m]; ``"accel"``: acceleration ``a`` [m/s^2].

    Raises
    ------
    AssertionError
        For each follower whose peak exceeds the bound: its peak, when, and its predecessor's peak.
    """
    __tracebackhide__ = True
    check = "assert_string_stable"
    if measure not in _MEASURES:
        raise ValueError(f"{check}: measure must be one of {sorted(_MEASURES)}, got {measure!r}")
    max_ratio = _bound(max_ratio, "max_ratio", check, positive=True)
    atol = _bound(atol, "atol", check)
    column, what, unit = _MEASURES[measure]
    pairs = _followers(result, check)
    values = np.abs(_column(result, column, check))
    t = result.trajectory.t
    if t.size == 0:
        raise AssertionError(f"{check}: the run recorded no samples")
    agents = result.trajectory.agents
    followers = {vid for _, vid in pairs}
    rows = []
    for ahead, vid in pairs:
        if ahead not in followers:
            continue  # a platoon's first follower has only the leader ahead
        mine, theirs = values[:, agents.index(vid)], values[:, agents.index(ahead)]
        severity = _worst_first(mine, larger_is_worse=True)
        k = int(np.argmax(severity))
        peak, before = float(mine[k]), float(np.max(_worst_first(theirs, larger_is_worse=True)))
        bound = max_ratio * before + atol
        if not peak <= bound:
            ratio = peak / before if before > 0 else math.inf
            rows.append(
                (
                    ratio,
                    f"{vid} at t = {t[k]:.6g} s: peak {what} = {peak:.6g} {unit}, {ratio:.4g} x {ahead}'s "
                    f"{before:.6g} {unit} (bound {bound:.6g} {unit}: {max_ratio:.4g} x + {atol:.4g})",
                )
            )
    if rows:
        _fail(f"{check}: peak {what} grows along the platoon ({measure}):", rows)


def _gaps(result: RunResult, pairs: list[tuple[str, str]], check: str) -> np.ndarray:
    """Bumper-to-bumper gap of each follower to its predecessor [m]; (K, len(pairs)).

    The simulator's own gap (``gap``: SUMO's radar) where it recorded one,
    else the recorded positions less the predecessor's length, as the run's
    ``min_gap_m`` is computed.
    """
    agents = result.trajectory.agents
    p = _column(result, "p", check)
    lengths = {v.id: v.length for v in result.scenario.vehicles}
    model = np.stack(
        [p[:, agents.index(ahead)] - p[:, agents.index(vid)] - lengths[ahead] for ahead, vid in pairs], axis=-1
    )
    sensed = result.trajectory.columns.get("gap")
    if sensed is None:
        return model
    sensed = np.asarray(sensed, dtype=float)[:, [agents.index(vid) for _, vid in pairs]]
    return np.where(np.isnan(sensed), model, sensed)


def _lowest(
    t: np.ndarray, series: np.ndarray, vids: list[str], bound: float, what: str, unit: str
) -> list[tuple[float, str]]:
    """One row per column whose minimum is below ``bound`` (or non-finite): the minimum and when."""
    rows = []
    for j, vid in enumerate(vids):
        column = series[:, j]
        severity = _worst_first(column, larger_is_worse=False)
        k = int(np.argmax(severity))
        if not column[k] >= bound:
            rows.append((float(severity[k]), f"{vid} at t = {t[k]:.6g} s: {what} = {column[k]:.6g} {unit}"))
    return rows


def assert_min_gap(result: RunResult, m: float) -> None:
    """Assert that every follower keeps at least ``m`` of bumper-to-bumper gap to its predecessor.

    Parameters
    ----------
    result
        A platoon run.
    m
        Smallest admitted gap [m] (rear bumper of the vehicle ahead to the front bumper).

    Raises
    ------
    AssertionError
        For each follower whose gap fell below ``m``: its smallest gap and when.
    """
    __tracebackhide__ = True
    check = "assert_min_gap"
    m = _bound(m, "m", check)
    pairs = _followers(result, check)
    gaps = _gaps(result, pairs, check)
    rows = _lowest(result.trajectory.t, gaps, [vid for _, vid in pairs], m, "bumper gap", "m")
    if rows:
        _fail(f"{check}: bumper gap below {m:.4g} m:", rows)


def assert_min_time_gap(result: RunResult, s: float, *, moving_mps: float = MOVING) -> None:
    """Assert that every follower keeps a time gap (bumper gap / own speed) of at least ``s`` while moving.

    Parameters
    ----------
    result
        A platoon run.
    s
        Smallest admitted time gap [s].
    moving_mps
        Samples at which the follower is not faster than this [m/s] are left
        out (at rest a time gap is undefined); the default is the run's own
        for ``min_time_gap_s``, 0.5 m/s.

    Raises
    ------
    AssertionError
        For each follower whose time gap fell below ``s``: its smallest time gap and when.
    """
    __tracebackhide__ = True
    check = "assert_min_time_gap"
    s = _bound(s, "s", check)
    moving_mps = _bound(moving_mps, "moving_mps", check)
    pairs = _followers(result, check)
    gaps = _gaps(result, pairs, check)
    agents = result.trajectory.agents
    v = _column(result, "v", check)[:, [agents.index(vid) for _, vid in pairs]]
    with np.errstate(divide="ignore", invalid="ignore"):
        time_gap = np.where(v > moving_mps, gaps / v, np.inf)
    time_gap = np.where(np.isnan(v) | np.isnan(gaps), np.nan, time_gap)
    rows = _lowest(result.trajectory.t, time_gap, [vid for _, vid in pairs], s, "time gap", "s")
    if rows:
        _fail(f"{check}: time gap below {s:.4g} s (at speeds above {moving_mps:.4g} m/s):", rows)


def assert_no_collision(result: RunResult) -> None:
    """Assert that no follower touched its predecessor and that the run reported no collision.

    Three sources are read: the run's ``collision`` violations (what the
    simulator saw, SUMO's included), a bumper gap of 0 m or less in the
    trajectory, and the metrics ``collisions`` / ``collided_vehicles``.

    Parameters
    ----------
    result
        A platoon run.

    Raises
    ------
    AssertionError
        For each vehicle that collided: when, and its bumper gap [m].
    """
    __tracebackhide__ = True
    check = "assert_no_collision"
    pairs = _followers(result, check)
    t = result.trajectory.t
    reported = {
        entry["vehicle"]: entry for entry in result.metrics.get("violations", []) if entry["condition"] == "collision"
    }
    gaps = _gaps(result, pairs, check) if t.size else np.empty((0, len(pairs)))
    rows: dict[str, tuple[float, str]] = {}
    for j, (ahead, vid) in enumerate(pairs):
        touched = np.flatnonzero(~(gaps[:, j] > 0.0))
        entry = reported.get(vid)
        if entry is None and touched.size == 0:
            continue
        t_hit = min(([entry["t_s"]] if entry else []) + ([float(t[touched[0]])] if touched.size else []))
        k = min(int(np.searchsorted(t, t_hit)), t.size - 1)
        gap = f"bumper gap to {ahead} = {gaps[k, j]:.6g} m" if t.size else "no samples"
        why = f" ({entry['detail']})" if entry else ""
        rows[vid] = (-t_hit, f"{vid} at t = {t_hit:.6g} s: {gap}{why}")
    for vid, entry in reported.items():
        # A leader is in no pair: SUMO can still see it run into traffic ahead.
        rows.setdefault(vid, (-entry["t_s"], f"{vid} at t = {entry['t_s']:.6g} s: {entry['detail']}"))
    counted = set(result.metrics.get("collided_vehicles", [])) | set(result.metrics.get("sumo_collisions", []))
    for vid in sorted(counted - set(rows)):
        rows[vid] = (-math.inf, f"{vid}: counted in the run's collisions (no time recorded)")
    if rows:
        _fail(f"{check}: {len(rows)} vehicle(s) collided, first collision first:", list(rows.values()))


def assert_peak_accel(result: RunResult, mps2: float) -> None:
    """Assert that no vehicle, leaders included, accelerates or brakes harder than ``mps2``.

    Parameters
    ----------
    result
        A platoon run.
    mps2
        Bound on ``|a_i(t)|`` [m/s^2], the trajectory's ``a`` column; ``|a_i| <= mps2``.

    Raises
    ------
    AssertionError
        For each vehicle whose ``|a_i|`` exceeded ``mps2``: its peak and when.
    """
    __tracebackhide__ = True
    check = "assert_peak_accel"
    mps2 = _bound(mps2, "mps2", check)
    platoons = _platoon_of(result, check)
    agents = result.trajectory.agents
    a = np.abs(_column(result, "a", check))
    t = result.trajectory.t
    rows = []
    for vid in (vid for members in platoons.values() for vid in members):
        series = a[:, agents.index(vid)]
        if series.size == 0:
            continue
        severity = _worst_first(series, larger_is_worse=True)
        k = int(np.argmax(severity))
        if not series[k] <= mps2:
            rows.append((float(severity[k]), f"{vid} at t = {t[k]:.6g} s: |acceleration| = {series[k]:.6g} m/s^2"))
    if rows:
        _fail(f"{check}: |acceleration| above {mps2:.4g} m/s^2:", rows)
