"""A batch's results: one row per task, the per-point summary, and how both are written.

Columns of ``results.csv`` / ``results.parquet``: ``task``, ``point``,
``key``, one per axis path, ``seed``, ``status``, ``reason``, one per
collected metric, ``wall_time_s``. Everything but ``wall_time_s`` is a
function of the sweep alone, so the same sweep gives the same table on any
scheduler. ``summary.csv`` has a row per point: its tasks, the fraction of
each status, and each metric's mean, minimum and maximum over the seeds,
with ``settled_fraction`` where ``settling_time_s`` is collected.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from platoon.batch.sweep import Plan
from platoon.statuses import RunStatus

PENDING = "pending"
"""The status of a task that has no row yet."""


def metric_names(plan: Plan, rows: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The collected metrics: the sweep's list, or every scalar metric any row has (in first-seen order)."""
    if plan.metrics:
        return list(plan.metrics)
    names: list[str] = []
    for task in plan.tasks:
        for name in rows.get(task.key, {}).get("metrics", {}):
            if name not in names:
                names.append(name)
    return names


def table(plan: Plan, rows: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per task of ``plan``, from the rows by key (a task without one is ``pending``)."""
    names = metric_names(plan, rows)
    out = []
    for task in plan.tasks:
        row = rows.get(task.key)
        line: dict[str, Any] = {"task": task.index, "point": task.point, "key": task.key}
        line.update({axis: task.values.get(axis) for axis in plan.axes})
        line["seed"] = task.seed
        line["status"] = row["status"] if row else PENDING
        line["reason"] = row.get("reason") if row else None
        values = row.get("metrics", {}) if row else {}
        line.update({name: values.get(name) for name in names})
        line["wall_time_s"] = row.get("wall_time_s") if row else None
        out.append(line)
    return out


def unknown_metrics(plan: Plan, rows: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The sweep's metrics that no row which ran has: a typo, or a metric of another kind."""
    ran = [r for r in rows.values() if r.get("status") not in (RunStatus.REFUSED, RunStatus.FAILED, PENDING)]
    if not ran:
        return []
    return [m for m in plan.metrics if not any(m in r.get("metrics", {}) for r in ran)]


def _cell(value: Any) -> Any:
    if isinstance(value, list | dict):
        return json.dumps(value)
    return value


def to_csv(lines: Sequence[Mapping[str, Any]]) -> str:
    """The table as CSV text; an empty cell where a value is missing."""
    buf = io.StringIO()
    if not lines:
        return ""
    writer = csv.DictWriter(buf, fieldnames=list(lines[0]), lineterminator="\n")
    writer.writeheader()
    for line in lines:
        writer.writerow({k: "" if v is None else _cell(v) for k, v in line.items()})
    return buf.getvalue()


def _column(values: list[Any]) -> list[Any]:
    """One Arrow-typable column: numbers stay numbers; a column that mixes kinds becomes text."""
    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} or kinds <= {bool} or kinds <= {str}:
        return values
    return [None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values]


def write_table(lines: Sequence[Mapping[str, Any]], folder: Path, stem: str = "results") -> list[Path]:
    """``STEM.csv`` and ``STEM.parquet`` in ``folder``, each written to a temporary name and renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder.mkdir(parents=True, exist_ok=True)
    csv_path, parquet_path = folder / f"{stem}.csv", folder / f"{stem}.parquet"
    tmp = csv_path.with_name(csv_path.name + ".tmp")
    tmp.write_text(to_csv(lines), encoding="utf-8")
    tmp.replace(csv_path)
    names = list(lines[0]) if lines else []
    arrow = pa.table({n: _column([line[n] for line in lines]) for n in names})
    tmp = parquet_path.with_name(parquet_path.name + ".tmp")
    pq.write_table(arrow, tmp)
    tmp.replace(parquet_path)
    return [csv_path, parquet_path]


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def summary(plan: Plan, lines: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """A row per point over its seeds: status fractions and each metric's mean, min and max."""
    names = [
        n
        for n in (lines[0] if lines else {})
        if n not in _FIXED and n not in plan.axes and any(_number(line[n]) is not None for line in lines)
    ]
    by_point: dict[int, list[Mapping[str, Any]]] = {}
    for line in lines:
        by_point.setdefault(line["point"], []).append(line)
    statuses = [s for s in (*RunStatus, PENDING) if any(line["status"] == s for line in lines)]
    out = []
    for point, group in by_point.items():
        row: dict[str, Any] = {"point": point, **{axis: group[0][axis] for axis in plan.axes}, "tasks": len(group)}
        for status in statuses:
            row[f"{status}_fraction"] = sum(line["status"] == status for line in group) / len(group)
        if "settling_time_s" in names:
            row["settled_fraction"] = sum(_number(line["settling_time_s"]) is not None for line in group) / len(group)
        for name in names:
            values = [v for v in (_number(line[name]) for line in group) if v is not None]
            row[f"{name}_mean"] = sum(values) / len(values) if values else None
            row[f"{name}_min"] = min(values) if values else None
            row[f"{name}_max"] = max(values) if values else None
        out.append(row)
    return out


_FIXED = ("task", "point", "key", "seed", "status", "reason", "wall_time_s")
