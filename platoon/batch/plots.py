"""A batch's summary plots: each metric against each axis, and heat maps over a two-axis sweep.

``METRIC_by_AXIS.png`` is a box plot over every task at each value of the
axis (the seeds and the other axes make the spread); ``status_by_AXIS.png``
stacks the tasks' statuses per value; a sweep that varies exactly two axes
also gets ``METRIC_heatmap.png``, the mean over seeds at each pair.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from platoon.batch.sweep import Plan
from platoon.core.plots import plt, save

MAX_DEFAULT_METRICS = 8
"""Metrics plotted when the sweep names none (every scalar one is collected)."""
STATUS_COLOURS = {
    "succeeded": "tab:green",
    "unsafe": "tab:orange",
    "diverged": "tab:red",
    "failed": "tab:purple",
    "refused": "tab:gray",
    "cancelled": "0.7",
    "pending": "0.9",
}


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", path)


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _order(values: Sequence[Any]) -> list[Any]:
    """An axis's distinct values, numbers in order, anything else as first seen."""
    distinct: list[Any] = []
    for v in values:
        if v not in distinct:
            distinct.append(v)
    if all(_number(v) is not None for v in distinct):
        return sorted(distinct)
    return distinct


def summary_plots(plan: Plan, lines: Sequence[Mapping[str, Any]], folder: Path) -> list[Path]:
    """Write the summary plots of a batch's table; returns their paths."""
    axes = [a for a in plan.axes if len(_order([line[a] for line in lines])) > 1]
    fixed = {"task", "point", "key", "seed", "status", "reason", "wall_time_s", *plan.axes}
    numeric = [
        n for n in (lines[0] if lines else {}) if n not in fixed and any(_number(row[n]) is not None for row in lines)
    ]
    metrics = numeric if plan.metrics else numeric[:MAX_DEFAULT_METRICS]
    out: list[Path] = []
    for axis in axes:
        out.append(_statuses(plan, lines, axis, folder))
        for metric in metrics:
            out.append(_box(plan, lines, axis, metric, folder))
    if len(axes) == 2:
        out += [_heatmap(plan, lines, axes, metric, folder) for metric in metrics]
    return out


def _box(plan: Plan, lines: Sequence[Mapping[str, Any]], axis: str, metric: str, folder: Path) -> Path:
    values = _order([line[axis] for line in lines])
    groups = [[v for row in lines if row[axis] == x and (v := _number(row[metric])) is not None] for x in values]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.6 * len(values) + 2), 3.6))
    ax.boxplot([g if g else [np.nan] for g in groups], showmeans=True)
    ax.set_xticks(range(1, len(values) + 1), [_label(v) for v in values], rotation=45 if len(values) > 8 else 0)
    ax.set_xlabel(axis)
    ax.set_ylabel(metric)
    ax.set_title(f"{plan.spec.name}: {metric} by {axis} (n = {', '.join(str(len(g)) for g in groups)})", fontsize=8)
    ax.grid(True, linewidth=0.4, alpha=0.6)
    return save(fig, folder / f"{_slug(metric)}_by_{_slug(axis)}.png")


def _statuses(plan: Plan, lines: Sequence[Mapping[str, Any]], axis: str, folder: Path) -> Path:
    values = _order([line[axis] for line in lines])
    statuses = [s for s in STATUS_COLOURS if any(row["status"] == s for row in lines)]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.6 * len(values) + 2), 3.6))
    bottom = np.zeros(len(values))
    for status in statuses:
        counts = np.array([sum(row[axis] == x and row["status"] == status for row in lines) for x in values], float)
        ax.bar(range(len(values)), counts, bottom=bottom, label=status, color=STATUS_COLOURS[status])
        bottom += counts
    ax.set_xticks(range(len(values)), [_label(v) for v in values], rotation=45 if len(values) > 8 else 0)
    ax.set_xlabel(axis)
    ax.set_ylabel("tasks")
    ax.set_title(f"{plan.spec.name}: statuses by {axis}", fontsize=8)
    ax.legend(fontsize=7)
    return save(fig, folder / f"status_by_{_slug(axis)}.png")


def _heatmap(plan: Plan, lines: Sequence[Mapping[str, Any]], axes: list[str], metric: str, folder: Path) -> Path:
    rows, cols = (_order([line[a] for line in lines]) for a in axes)
    grid = np.full((len(rows), len(cols)), np.nan)
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            cell = [
                v
                for row in lines
                if row[axes[0]] == r and row[axes[1]] == c and (v := _number(row[metric])) is not None
            ]
            if cell:
                grid[i, j] = float(np.mean(cell))
    fig, ax = plt.subplots(figsize=(max(4.5, 0.7 * len(cols) + 2.5), max(3.2, 0.5 * len(rows) + 1.5)))
    image = ax.imshow(grid, aspect="auto", origin="lower", cmap="viridis")
    fig.colorbar(image, ax=ax, label=f"mean {metric}")
    ax.set_xticks(range(len(cols)), [_label(c) for c in cols])
    ax.set_yticks(range(len(rows)), [_label(r) for r in rows])
    ax.set_xlabel(axes[1])
    ax.set_ylabel(axes[0])
    if grid.size <= 100:
        for i in range(len(rows)):
            for j in range(len(cols)):
                if math.isfinite(grid[i, j]):
                    dark = image.norm(grid[i, j]) < 0.5  # viridis is dark at its low end
                    ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7, color="w" if dark else "k")
    ax.set_title(f"{plan.spec.name}: mean {metric} over seeds", fontsize=8, pad=12)
    return save(fig, folder / f"{_slug(metric)}_heatmap.png")
