"""Control laws side by side: one sub-run per law of ``compare``, a comparison table and overlay plots.

Every sub-run is the scenario with that law as its ``controller``: the same
vehicles, leader input, graph events, random failures and V2V seeds, on the
same backend. A sub-run whose law cannot be designed for the scenario, or
that fails, becomes a row with its status and reason; the others still run.
The comparison's own status is the worst of its sub-runs', so that it never
reads ``succeeded`` while one of them collided or diverged.

The run folder holds ``comparison.csv`` (one row per law: status and every
scalar figure, safety and comfort included), ``timeseries.csv`` with every
sub-run's series under agent ids ``LABEL/VEHICLE``, ``plots/compare_*.png``
and ``runs/LABEL/``, each sub-run's own run folder.
"""

from __future__ import annotations

import csv
import io
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from platoon.errors import PlatoonError
from platoon.results import RunResult, Trajectory
from platoon.scenario.platoon import PlatoonScenario
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

# Worst first: the comparison reports the first of these that any sub-run ended with.
SEVERITY = (
    RunStatus.CANCELLED,
    RunStatus.UNSAFE,
    RunStatus.DIVERGED,
    RunStatus.FAILED,
    RunStatus.REFUSED,
    RunStatus.SUCCEEDED,
)
TABLE_FIRST = ("label", "law", "status", "message")
OVERLAYS = (
    ("compare_gap_errors.png", "gap_err", "max_i |gap error| [m]", "Largest predecessor-gap error"),
    ("compare_spacing_errors.png", "eps", "max_i |eps_i| [m]", "Largest spacing error"),
    ("compare_accelerations.png", "a", "a of the last follower [m/s^2]", "Acceleration of the last follower"),
    ("compare_gaps.png", "gap", "min_i gap [m]", "Smallest bumper gap"),
)


def labels(scenario: PlatoonScenario) -> list[str]:
    """A label per compared law: its name, numbered where a law appears more than once."""
    names = [law.law for law in scenario.compare]
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if names.count(name) == 1 else f"{name}-{seen[name]}")
    return out


def compare(
    scenario: PlatoonScenario,
    simulate: Callable[[PlatoonScenario, Path | None, Callable[[float], None] | None], RunResult],
    out: Path | None,
    plots: bool,
    progress: Callable[[float], None] | None,
) -> RunResult:
    """Run every law of ``scenario.compare`` and gather the comparison.

    Parameters
    ----------
    simulate
        ``simulate(sub_scenario, folder, progress) -> RunResult``: one ordinary
        run (:func:`platoon.run.run`), writing ``folder`` when not None.
    out
        The comparison's run folder; sub-runs go to ``out/runs/LABEL``.
    plots
        Whether sub-runs write their own plots.
    progress
        Called with a time [s] on ``[0, duration]`` that covers all sub-runs in turn.
    """
    names = labels(scenario)
    n = len(names)
    results: dict[str, RunResult | None] = {}
    rows: list[dict[str, Any]] = []
    for k, (label, (_, sub)) in enumerate(zip(names, scenario.variants(), strict=True)):
        each = None
        if progress is not None:

            def each(t: float, k: int = k) -> None:
                progress((k + t / scenario.duration) * scenario.duration / n)

        folder = None if out is None else out / "runs" / label
        try:
            result = simulate(sub, folder, each)
        except Exception as exc:  # one law's fault, even a bug, must not cost the other laws their runs
            if isinstance(exc, PlatoonError):
                log.warning("compare: %s refused: %s", label, exc)
                reason = str(exc)
            else:
                log.exception("compare: %s failed", label)
                reason = f"{type(exc).__name__}: {exc}"
            results[label] = None
            rows.append({"label": label, "law": sub.controller.law, "status": RunStatus.FAILED, "message": reason})
            continue
        results[label] = result
        rows.append(_row(label, sub.controller.law, result))
        if result.status == RunStatus.CANCELLED:
            break  # stopped on request: the laws after it are not run
    status = next(s for s in SEVERITY if any(r["status"] == s for r in rows))
    bad = [f"{r['label']}: {r['status']}" for r in rows if r["status"] != RunStatus.SUCCEEDED]
    if len(rows) < n:
        bad.append(f"not run: {', '.join(names[len(rows) :])}")
    message = "; ".join(bad)
    metrics = {"compared": names, "comparison": rows}
    trajectory = _joined(scenario, results)
    first = next((r for r in results.values() if r is not None), None)
    return RunResult(
        scenario,
        status,
        message,
        metrics,
        trajectory,
        marks=[] if first is None else first.marks,
        plotter=lambda res, folder: overlay_plots(res, folder, results),
        attachments={"comparison.csv": _csv(rows)},
    )


def _row(label: str, law: str, result: RunResult) -> dict[str, Any]:
    """The table's row of one sub-run: every scalar figure of its metrics."""
    row: dict[str, Any] = {"label": label, "law": law, "status": result.status, "message": result.message}
    for key, value in result.metrics.items():
        if key in row or key in ("kind", "backend", "status", "message"):
            continue
        if isinstance(value, bool | int | float | str) or value is None:
            row[key] = value
    return row


def _csv(rows: list[dict[str, Any]]) -> str:
    columns = list(TABLE_FIRST)
    for row in rows:
        columns += [c for c in row if c not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: ("" if row.get(c) is None else row.get(c)) for c in columns})
    return buf.getvalue()


def _joined(scenario: PlatoonScenario, results: dict[str, RunResult | None]) -> Trajectory:
    """Every sub-run's series on one time axis (the longest), agents ``LABEL/VEHICLE``; NaN past a run's end."""
    done = {label: r for label, r in results.items() if r is not None}
    if not done:
        return Trajectory(np.zeros(0), [], {})
    t = max((r.trajectory.t for r in done.values()), key=len)
    names = sorted({c for r in done.values() for c in r.trajectory.columns})
    agents: list[str] = []
    blocks: dict[str, list[np.ndarray]] = {c: [] for c in names}
    for label, r in done.items():
        tr = r.trajectory
        agents += [f"{label}/{a}" for a in tr.agents]
        for c in names:
            block = np.full((t.size, len(tr.agents)), np.nan)
            if c in tr.columns:
                block[: tr.t.size] = tr.columns[c]
            blocks[c].append(block)
    return Trajectory(t, agents, {c: np.concatenate(b, axis=1) for c, b in blocks.items()})


def overlay_plots(result: RunResult, folder: Path, results: dict[str, RunResult | None]) -> list[Path]:
    """One figure per quantity of :data:`OVERLAYS`, one line per law."""
    from platoon.core import plots

    done = {label: r for label, r in results.items() if r is not None and r.trajectory.t.size}
    if not done:
        return []
    out = []
    for fname, column, ylabel, title in OVERLAYS:
        curves, names = [], []
        for label, r in done.items():
            series = _summary(r, column)
            if series is not None:
                curves.append(series)
                names.append(label)
        if not curves:
            continue
        t = max((done[n].trajectory.t for n in names), key=len)
        values = np.full((t.size, len(curves)), np.nan)
        for k, c in enumerate(curves):
            values[: c.size, k] = c
        out.append(
            plots.single(folder / fname, t, values, names, ylabel, f"{result.scenario.name}: {title}", result.marks)
        )
    return out


def _summary(result: RunResult, column: str) -> np.ndarray | None:
    """The one line a law contributes to an overlay of ``column``, (K,)."""
    tr = result.trajectory
    followers = [p["id"] for p in result.metrics.get("per_vehicle", [])]
    if not followers:
        return None
    cols = [tr.agents.index(f) for f in followers]
    if column == "gap":
        lengths = {v.id: v.length for v in result.scenario.vehicles}
        ahead = {m: ms[k - 1] for ms in result.scenario.platoons.values() for k, m in enumerate(ms) if k}
        p = tr.columns["p"]
        gaps = [p[:, tr.agents.index(ahead[f])] - p[:, tr.agents.index(f)] - lengths[ahead[f]] for f in followers]
        return np.min(gaps, axis=0)
    if column not in tr.columns:
        return None
    values = tr.columns[column][:, cols]
    if column == "a":
        return values[:, -1]
    return np.max(np.abs(values), axis=1)
