"""Compare a batch's results table with the same sweep's tasks run locally.

The service's ``GET /v1/batches/{id}/results`` and ``platoon batch``'s
``results.csv`` both hold one row per task; :func:`local_rows` runs (some of)
the sweep's tasks in this process with :func:`platoon.batch.task.run_task`,
and :func:`mismatches` lists every task whose status or metric differs. The
metrics are the same deterministic computation wherever it runs, so they are
compared exactly (a NaN equals a NaN).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from platoon.batch.sweep import load_sweep
from platoon.batch.task import run_task


def lines_from_json(document: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The rows of ``GET /v1/batches/{id}/results`` (``{"columns", "rows"}``) as one mapping per task."""
    return [dict(zip(document["columns"], row, strict=True)) for row in document["rows"]]


def lines_from_csv(text: str, axes: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The rows of a results CSV (the service's ``format=csv`` or ``platoon batch``'s ``results.csv``).

    Cells that read as numbers become numbers (a float's text round-trips
    exactly), empty cells None; the ``axes`` columns are left as text when
    they do not read as numbers.
    """
    out = []
    for row in csv.DictReader(io.StringIO(text)):
        line: dict[str, Any] = {}
        for name, cell in row.items():
            line[name] = None if cell == "" else _number(cell) if name not in ("key", "status", "reason") else cell
        out.append(line)
    return out


def _number(cell: str) -> Any:
    for kind in (int, float):
        try:
            return kind(cell)
        except ValueError:
            pass
    return cell


def local_rows(sweep: Mapping[str, Any], tasks: Iterable[int] | None = None) -> dict[int, dict[str, Any]]:
    """The rows of the sweep's tasks (all, or the indices ``tasks``) run here, by task index."""
    plan = load_sweep(sweep)
    wanted = set(range(len(plan.tasks))) if tasks is None else set(tasks)
    return {t.index: run_task(t.scenario) for t in plan.tasks if t.index in wanted}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def mismatches(
    lines: Sequence[Mapping[str, Any]], local: Mapping[int, Mapping[str, Any]], metrics: Sequence[str]
) -> list[str]:
    """Every difference between a table's rows and the local rows of the same tasks, as words; empty when none."""
    by_task = {line["task"]: line for line in lines}
    out = []
    for index, row in local.items():
        line = by_task.get(index)
        if line is None:
            out.append(f"task {index}: not in the table")
            continue
        if line["status"] != row["status"]:
            out.append(f"task {index}: status {line['status']!r} here, {row['status']!r} locally")
        for name in metrics:
            here, there = line.get(name), row["metrics"].get(name)
            if not _same(here, there):
                out.append(f"task {index}: {name} = {here!r} here, {there!r} locally")
    return out
