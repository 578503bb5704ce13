"""Runs: submit, list, watch, cancel, fetch results."""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Literal

from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import FileResponse, PlainTextResponse

from platoon.statuses import RunStatus
from services import crud
from services.api.deps import CallerDep, EngineDep, PageDep, SettingsDep
from services.api.routes.scenarios import check_limits, validated
from services.models import RunAccepted, RunCreate, RunPublic, RunsPublic
from services.worker import data_path

router = APIRouter(prefix="/v1/runs", tags=["runs"])

NOT_FOUND = {404: {"description": "no such run, or no such result yet"}}


def public(row) -> RunPublic:
    return RunPublic(
        id=row.id,
        status=row.status,
        name=row.name,
        kind=row.kind,
        backend=row.backend,
        progress=row.progress,
        error=row.error,
        attempts=row.attempts,
        created_at=row.created_at,
        started_at=row.started_at,
        finished_at=row.finished_at,
    )


def get_or_404(engine, run_id: str):
    row = crud.get_run(engine=engine, run_id=run_id)
    if row is None:
        raise HTTPException(status_code=404, detail=f"no run {run_id!r}")
    return row


@router.post(
    "",
    response_model=RunAccepted,
    status_code=202,
    responses={404: {}, 413: {}, 422: {}, 429: {"description": "too many queued runs for this key"}},
)
def create_run(body: RunCreate, engine: EngineDep, settings: SettingsDep, key: CallerDep) -> RunAccepted:
    if body.scenario_id is not None:
        stored = crud.get_scenario(engine=engine, scenario_id=body.scenario_id)
        if stored is None:
            raise HTTPException(status_code=404, detail=f"no scenario {body.scenario_id!r}")
        source = json.loads(stored.body)
    elif body.builtin is not None:
        from platoon.scenario.builtins import BUILTINS

        if body.builtin not in BUILTINS:
            raise HTTPException(status_code=404, detail=f"no built-in scenario {body.builtin!r}")
        source = body.builtin
    else:
        source = body.scenario
    scenario = validated(source, body.set or None, body.backend)
    check_limits(scenario, settings)
    if crud.count_queued(engine=engine, key_id=key) >= settings.max_queued_per_key:
        raise HTTPException(status_code=429, detail=f"{settings.max_queued_per_key} runs already queued for this key")
    row = crud.create_run(
        engine=engine,
        name=scenario.name,
        kind=scenario.kind,
        backend=scenario.backend,
        scenario=scenario.resolved(),
        key_id=key,
        plots=body.plots,
    )
    return RunAccepted(id=row.id, status=RunStatus.QUEUED)


@router.get("", response_model=RunsPublic)
def list_runs(
    engine: EngineDep,
    _: CallerDep,
    page: PageDep,
    status: RunStatus | None = None,
) -> RunsPublic:
    rows, count = crud.list_runs(engine=engine, status=status, limit=page.limit, offset=page.offset)
    return RunsPublic(data=[public(r) for r in rows], count=count)


@router.get("/{run_id}", response_model=RunPublic, responses=NOT_FOUND)
def get_run(run_id: str, engine: EngineDep, _: CallerDep) -> RunPublic:
    return public(get_or_404(engine, run_id))


@router.post("/{run_id}/cancel", response_model=RunPublic, responses=NOT_FOUND)
def cancel_run(run_id: str, engine: EngineDep, _: CallerDep) -> RunPublic:
    get_or_404(engine, run_id)
    return public(crud.cancel_run(engine=engine, run_id=run_id))


def result_file(settings, engine, run_id: str, *parts: str):
    get_or_404(engine, run_id)
    path = data_path(settings, run_id, *parts)
    if not path.is_file():
        raise HTTPException(status_code=404, detail=f"run {run_id!r} has no {'/'.join(parts)} (yet)")
    return path


@router.get("/{run_id}/metrics", response_model=dict, responses=NOT_FOUND)
def get_metrics(run_id: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> dict:
    return json.loads(result_file(settings, engine, run_id, "metrics.json").read_text())


@router.get("/{run_id}/timeseries", responses={**NOT_FOUND, 200: {"content": {"text/csv": {}}}})
def get_timeseries(
    run_id: str,
    engine: EngineDep,
    settings: SettingsDep,
    _: CallerDep,
    format: Literal["csv", "json"] = "csv",
    agent: str | None = Query(None, max_length=64),
    t_min: float | None = None,
    t_max: float | None = None,
):
    text = result_file(settings, engine, run_id, "timeseries.csv").read_text()
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    rows = [
        r
        for r in reader
        if (agent is None or r[1] == agent)
        and (t_min is None or float(r[0]) >= t_min)
        and (t_max is None or float(r[0]) <= t_max)
    ]
    if format == "json":

        def num(x: str) -> float | None:
            return None if x == "" or not math.isfinite(float(x)) else float(x)

        return {"columns": header, "rows": [[float(r[0]), r[1], *(num(x) for x in r[2:])] for r in rows]}
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([header, *rows])
    return PlainTextResponse(out.getvalue(), media_type="text/csv")


@router.get("/{run_id}/plots", response_model=list[str], responses=NOT_FOUND)
def list_plots(run_id: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> list[str]:
    get_or_404(engine, run_id)
    folder = data_path(settings, run_id, "plots")
    return sorted(p.name for p in folder.glob("*.png")) if folder.is_dir() else []


@router.get("/{run_id}/plots/{name}", responses={**NOT_FOUND, 200: {"content": {"image/png": {}}}})
def get_plot(run_id: str, name: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> FileResponse:
    if name not in list_plots(run_id, engine, settings, _):
        raise HTTPException(status_code=404, detail=f"run {run_id!r} has no plot {name!r}")
    return FileResponse(data_path(settings, run_id, "plots", name), media_type="image/png")
