"""Batches: a sweep in, one queued run per distinct scenario, a results table out.

A batch is planned and validated whole before anything is queued (one refused
point refuses the batch, naming the axis, the point and the field), then its
runs go into the ordinary run queue in one transaction: the same workers, the
same per-run limits and the same per-key queue limit as single runs.
"""

from __future__ import annotations

import json
import math
import shutil
from collections import defaultdict
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, HTTPException, Query, Response

from platoon.batch.sweep import Plan, SweepSpec, Task, load_sweep
from platoon.batch.table import table, to_csv, unknown_metrics
from platoon.batch.task import row_of
from platoon.errors import BudgetError, ScenarioError
from platoon.scenario.builtins import BUILTINS
from platoon.statuses import RunStatus
from services import crud
from services.api.deps import CallerDep, EngineDep, PageDep, SettingsDep, plain_text
from services.api.routes.scenarios import LOCATION, answer_allow, refuse, service_limits
from services.models import BatchAccepted, BatchesPublic, BatchPublic, BatchResults, BatchSummary, Message, SweepJson
from services.worker import data_path

router = APIRouter(prefix="/v1/batches", tags=["batches"])

NOT_FOUND = {404: {"model": Message, "description": "no such batch"}}
ACTIVE = (RunStatus.QUEUED, RunStatus.RUNNING)
DELETED = "deleted"
"""The status of a task whose run was deleted (``DELETE /v1/runs/{id}``) after the batch queued it."""


def stored_base(engine, base: str) -> str | dict[str, Any]:
    """A string ``base`` as the service allows it: a built-in's name, or a stored scenario's mapping.

    Resolved here, where the database is at hand; client sweeps never name
    server files, so :func:`load_sweep` is told ``files=False`` as well.
    """
    if base in BUILTINS:
        return base
    try:
        found = crud.get_scenario(engine=engine, scenario_id=plain_text(base)) if len(base) <= 36 else None
    except ValueError:  # a control character: no stored id has one, and PostgreSQL must not see it
        found = None
    if found is None:
        raise refuse(ScenarioError([("base", f"{base!r} is neither a built-in scenario nor a stored scenario id")]))
    return json.loads(found.body)


def get_or_404(engine, batch_id: str):
    row = crud.get_batch(engine=engine, batch_id=batch_id)
    if row is None:
        raise HTTPException(status_code=404, detail=f"no batch {batch_id!r}")
    return row


def view(row, tasks: list) -> BatchPublic:
    """The batch's public view from its row and its ``(task, run)`` pairs."""
    described = json.loads(row.description)
    counts = dict.fromkeys([*map(str, RunStatus), DELETED], 0)
    runs: dict[str, Any] = {}
    for task, run in tasks:
        counts[run.status if run is not None else DELETED] += 1
        runs.setdefault(task.run_id, run)
    # An ended run counts as complete: a refused or failed run keeps the progress it had, and the
    # batch's bar would otherwise never fill although nothing is left to do.
    progress = [1.0 if r is None or r.status not in ACTIVE else r.progress for r in runs.values()]
    return BatchPublic(
        id=row.id,
        name=row.name,
        title=described.get("title", ""),
        base=described.get("base", ""),
        axes=described.get("axes", []),
        metrics=described.get("metrics", []),
        plots=row.plots,
        created_at=row.created_at,
        tasks=len(tasks),
        points=len({task.point for task, _ in tasks}),
        simulations=len(runs),
        counts=counts,
        progress=min(max(sum(progress) / len(progress), 0.0), 1.0) if progress else 1.0,
        done=all(r is None or r.status not in ACTIVE for r in runs.values()),
        run_ids=list(runs),
    )


def views(engine, rows) -> list[BatchPublic]:
    by_batch: dict[str, list] = defaultdict(list)
    for task, run in crud.batch_runs(engine=engine, batch_ids=[r.id for r in rows]):
        by_batch[task.batch_id].append((task, run))
    return [view(row, by_batch[row.id]) for row in rows]


@router.post(
    "",
    response_model=BatchAccepted,
    status_code=202,
    responses={
        202: {"description": "queued; ``Location`` is the batch", "headers": LOCATION},
        413: {"description": "more tasks than PLATOON_MAX_BATCH_TASKS, or a point beyond the per-run limits"},
        422: {"description": "invalid sweep: field paths (the axis) and reasons"},
        429: {"description": "the batch's runs would exceed the queued runs allowed for this key"},
    },
)
def create_batch(
    body: Annotated[SweepJson, Body()],
    response: Response,
    engine: EngineDep,
    settings: SettingsDep,
    key: CallerDep,
    plots: Annotated[bool, Query(description="whether the batch's runs write PNG plots")] = False,
) -> BatchAccepted:
    """Plan a sweep, validate every task, and queue one run per distinct scenario, all or nothing."""
    source = dict(body)
    base = source.get("base")
    if isinstance(base, str):
        source["base"] = stored_base(engine, base)
    try:
        # files=False: a base the route did not resolve names no file on this server.
        plan = load_sweep(source, limits=service_limits(settings), max_tasks=settings.max_batch_tasks, files=False)
    except BudgetError as exc:
        raise refuse(exc, status=413) from None
    except ScenarioError as exc:
        raise refuse(exc) from None
    unique = plan.unique()
    queued = crud.count_queued(engine=engine, key_id=key)
    if queued + len(unique) > settings.max_queued_per_key:
        raise HTTPException(
            status_code=429,
            detail=f"the batch's {len(unique)} runs and the {queued} queued for this key would exceed "
            f"{settings.max_queued_per_key}",
        )
    described = plan.describe()
    if isinstance(base, str):
        # The id or built-in the client named, not the stored mapping it stood for.
        described["base"] = described["sweep"]["base"] = base
    row = crud.create_batch(
        engine=engine,
        name=plan.spec.name,
        key_id=key,
        plots=plots,
        description=described,
        runs=[
            crud.NewRun(
                key=k,
                name=str(t.scenario.get("name", plan.base_name))[:128],
                kind=str(t.scenario.get("kind", plan.kind)),
                backend=str(t.scenario.get("backend", "")),
                scenario=t.scenario,
            )
            for k, t in unique.items()
        ],
        tasks=[crud.NewTask(task=t.index, point=t.point, seed=t.seed, values=t.values, key=t.key) for t in plan.tasks],
    )
    response.headers["Location"] = str(router.url_path_for("get_batch", batch_id=row.id))
    return BatchAccepted(id=row.id, tasks=len(plan.tasks), simulations=len(unique))


@router.get("", response_model=BatchesPublic)
def list_batches(engine: EngineDep, _: CallerDep, page: PageDep) -> BatchesPublic:
    """The batches, newest first, each with its counts and progress (without its run ids)."""
    rows, count = crud.list_batches(engine=engine, limit=page.limit, offset=page.offset)
    data = [BatchSummary(**v.model_dump(exclude={"run_ids"})) for v in views(engine, rows)]
    return BatchesPublic(data=data, count=count)


@router.get("/{batch_id}", response_model=BatchPublic, responses=NOT_FOUND)
def get_batch(batch_id: str, engine: EngineDep, _: CallerDep) -> BatchPublic:
    return views(engine, [get_or_404(engine, batch_id)])[0]


def task_row(settings, run) -> dict[str, Any]:
    """A task's row (:func:`row_of`) from its run: its ``metrics.json`` once it has one, its status and error before."""
    if run is None:
        return {"status": DELETED, "reason": "its run was deleted", "metrics": {}, "wall_time_s": None}
    path = data_path(settings, run.id, "metrics.json")
    # A run folder exists exactly when its outcome is recorded (the worker moves it in that transaction).
    if run.status not in ACTIVE and path.is_file():
        return row_of(json.loads(path.read_text(encoding="utf-8")))
    return {"status": run.status, "reason": run.error, "metrics": {}, "wall_time_s": None}


def results_table(settings, engine, batch_id: str) -> tuple[list[dict[str, Any]], list[str]]:
    """The batch's results table, built by :func:`platoon.batch.table.table` from what its runs hold now, and
    the sweep's metrics that no run which ran has (:func:`platoon.batch.table.unknown_metrics`).

    The plan is rebuilt from the stored tasks without validating anything
    again: the table reads only the tasks' places, values, seeds and keys.
    """
    row = get_or_404(engine, batch_id)
    described = json.loads(row.description)
    pairs = crud.batch_runs(engine=engine, batch_ids=[batch_id])
    tasks = [Task(t.task, t.point, json.loads(t.values), t.seed, {}, t.key) for t, _ in pairs]
    plan = Plan(
        SweepSpec.model_construct(name=row.name),
        list(described.get("axes", [])),
        tasks,
        list(described.get("metrics", [])),
        str(described.get("kind", "")),
        str(described.get("base", "")),
    )
    rows: dict[str, dict[str, Any]] = {}
    for task, run in pairs:
        if task.key not in rows:
            rows[task.key] = task_row(settings, run)
    return table(plan, rows), unknown_metrics(plan, rows)


def _json_cell(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


@router.get(
    "/{batch_id}/results",
    response_model=BatchResults,
    responses={
        **NOT_FOUND,
        200: {
            "description": "the table as JSON (``format=json``) or CSV (``format=csv``, ``platoon batch``'s columns)",
            "content": {"text/csv": {"schema": {"type": "string"}}},
        },
    },
)
def get_results(
    batch_id: str,
    engine: EngineDep,
    settings: SettingsDep,
    _: CallerDep,
    format: Annotated[Literal["json", "csv"], Query(description="json: columns and rows; csv: text/csv")] = "json",
):
    """One row per task: ``task, point, key``, each axis, ``seed, status, reason``, each metric, ``wall_time_s``.

    A task whose run has not ended (or ended without results: cancelled before
    it ran, or failed by an exception) has its run's status, its error as the
    reason, and no metrics; the table is the same however far the batch is.
    ``unknown_metrics`` names the sweep's metrics no run has, as ``platoon
    batch`` warns of them.
    """
    lines, unknown = results_table(settings, engine, batch_id)
    if format == "csv":
        # A value the client sent may hold a lone surrogate, which UTF-8 cannot encode: escaped instead.
        return Response(to_csv(lines).encode("utf-8", "backslashreplace"), media_type="text/csv")
    columns = list(lines[0]) if lines else []
    rows = [[_json_cell(v) for v in line.values()] for line in lines]
    return BatchResults(columns=columns, rows=rows, unknown_metrics=unknown)


@router.post("/{batch_id}/cancel", response_model=BatchPublic, responses=NOT_FOUND)
def cancel_batch(batch_id: str, engine: EngineDep, _: CallerDep) -> BatchPublic:
    """Cancel every queued or running run of the batch; the runs that ended keep their outcomes."""
    row = get_or_404(engine, batch_id)
    crud.cancel_batch(engine=engine, batch_id=batch_id)
    return views(engine, [row])[0]


@router.delete(
    "/{batch_id}",
    status_code=204,
    response_class=Response,
    responses={
        204: {"description": "the batch, its runs and their files are gone"},
        **NOT_FOUND,
        409: {"model": Message, "description": "a run of the batch is queued or running: cancel the batch first"},
    },
)
def delete_batch(batch_id: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> Response:
    """Delete a batch whose runs have all ended: its rows, its runs' rows and their folders."""
    get_or_404(engine, batch_id)
    ids = crud.delete_batch(engine=engine, batch_id=batch_id)
    if ids is None:
        raise HTTPException(
            status_code=409,
            detail=f"batch {batch_id!r} has queued or running runs: cancel it first "
            f"(POST /v1/batches/{batch_id}/cancel)",
        )
    # The rows go first, as for one run: once they are gone nothing serves or claims the runs.
    for run_id in ids:
        shutil.rmtree(data_path(settings, run_id), ignore_errors=True)
    return Response(status_code=204)


answer_allow(router)
