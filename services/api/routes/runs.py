"""Runs: submit, list, watch, cancel, fetch results."""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Response
from fastapi.responses import FileResponse, StreamingResponse
from pydantic import StringConstraints

from platoon.statuses import RunStatus
from services import crud
from services.api.deps import CallerDep, EngineDep, PageDep, SettingsDep
from services.api.responses import unprocessable
from services.api.routes.scenarios import LOCATION, answer_allow, validated
from services.models import Message, RunAccepted, RunCreate, RunPublic, RunsPublic, TimeseriesPage
from services.worker import data_path

router = APIRouter(prefix="/v1/runs", tags=["runs"])

NOT_FOUND = {404: {"description": "no such run, or no such result yet"}}
ACTIVE = (RunStatus.QUEUED, RunStatus.RUNNING)
NDJSON = "application/x-ndjson"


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
    responses={
        202: {"description": "queued; ``Location`` is the run", "headers": LOCATION},
        404: {},
        413: {},
        422: {},
        429: {"description": "too many queued runs for this key"},
    },
)
def create_run(
    body: RunCreate, response: Response, engine: EngineDep, settings: SettingsDep, key: CallerDep
) -> RunAccepted:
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
    scenario = validated(source, settings, body.set or None, body.backend)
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
    response.headers["Location"] = str(router.url_path_for("get_run", run_id=row.id))
    return RunAccepted(id=row.id, status=RunStatus.QUEUED)


@router.get("", response_model=RunsPublic)
def list_runs(
    engine: EngineDep,
    _: CallerDep,
    page: PageDep,
    status: Annotated[
        list[RunStatus] | None,
        Query(max_length=len(RunStatus), description="keep runs of these statuses: repeat it for several"),
    ] = None,
) -> RunsPublic:
    rows, count = crud.list_runs(engine=engine, statuses=status, limit=page.limit, offset=page.offset)
    return RunsPublic(data=[public(r) for r in rows], count=count)


@router.get("/{run_id}", response_model=RunPublic, responses=NOT_FOUND)
def get_run(run_id: str, engine: EngineDep, _: CallerDep) -> RunPublic:
    return public(get_or_404(engine, run_id))


@router.delete(
    "/{run_id}",
    status_code=204,
    response_class=Response,
    responses={
        204: {"description": "the run and its files are gone"},
        404: {"model": Message},
        409: {"model": Message, "description": "the run is queued or running: cancel it first"},
    },
)
def delete_run(run_id: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> Response:
    """Delete a run that has ended, its row and its folder; a queued or running run must be cancelled first.

    Refusing instead of cancelling on the caller's behalf keeps DELETE from
    stopping work as a side effect, and the worker of a running run may still
    be writing its folder.
    """
    if not crud.delete_run(engine=engine, run_id=run_id):
        row = get_or_404(engine, run_id)
        raise HTTPException(
            status_code=409, detail=f"run {run_id!r} is {row.status}: cancel it first (POST /v1/runs/{run_id}/cancel)"
        )
    # The row goes first: once it is gone nothing serves or claims the run, and its folder is garbage.
    shutil.rmtree(data_path(settings, run_id), ignore_errors=True)
    return Response(status_code=204)


@router.post(
    "/{run_id}/cancel",
    response_model=RunPublic,
    responses={**NOT_FOUND, 409: {"model": Message, "description": "the run had already ended"}},
)
def cancel_run(run_id: str, engine: EngineDep, _: CallerDep) -> RunPublic:
    """Cancel a queued or running run; 409 for one that has ended (its outcome stands)."""
    before = get_or_404(engine, run_id)
    after = crud.cancel_run(engine=engine, run_id=run_id) if before.status in ACTIVE else before
    if after is None:
        raise HTTPException(status_code=404, detail=f"no run {run_id!r}")
    # A worker may finish the run between the two reads: then it ended by itself, not by this cancel.
    if before.status not in ACTIVE or after.status != RunStatus.CANCELLED:
        raise HTTPException(status_code=409, detail=f"run {run_id!r} already ended: {after.status}")
    return public(after)


def result_file(settings, engine, run_id: str, *parts: str):
    get_or_404(engine, run_id)
    path = data_path(settings, run_id, *parts)
    if not path.is_file():
        raise HTTPException(status_code=404, detail=f"run {run_id!r} has no {'/'.join(parts)} (yet)")
    return path


@router.get("/{run_id}/metrics", response_model=dict, responses=NOT_FOUND)
def get_metrics(run_id: str, engine: EngineDep, settings: SettingsDep, _: CallerDep) -> dict:
    return json.loads(result_file(settings, engine, run_id, "metrics.json").read_text())


CHUNK = 64 * 1024  # [bytes] what one step of a download reads or sends
PAGE_ROWS = 1_000  # rows of one JSON page by default
MAX_PAGE_ROWS = 10_000  # and at most: a page's memory is bounded by this, not by the run


@dataclass(frozen=True)
class RowFilter:
    """Which rows of a ``timeseries.csv`` a download keeps.

    Attributes
    ----------
    agents : frozenset of str or None
        The agents kept; None keeps every one.
    t_from, t_to : float or None
        The kept time window [s], bounds included.
    every : int
        Keep one recorded instant in ``every``, counted from the file's first
        instant (so the kept instants do not depend on ``t_from``), with every
        agent at each kept instant.
    """

    agents: frozenset[str] | None = None
    t_from: float | None = None
    t_to: float | None = None
    every: int = 1

    @property
    def keeps_all(self) -> bool:
        return self.agents is None and self.t_from is None and self.t_to is None and self.every == 1

    def rows(self, reader: Iterator[list[str]]) -> Iterator[list[str]]:
        """The kept rows of a reader past the header; the file is in time order, so reading ends after ``t_to``."""
        instant, last, t = -1, None, 0.0
        for row in reader:
            if row[0] != last:
                # Once per instant, not once per row: a run has many more agents than columns.
                instant, last, t = instant + 1, row[0], float(row[0])
                if self.t_to is not None and t > self.t_to:
                    return
            if instant % self.every or (self.t_from is not None and t < self.t_from):
                continue
            if self.agents is None or row[1] in self.agents:
                yield row


def series_agents(path: Path) -> set[str]:
    """The agents of a ``timeseries.csv``: those at its first instant, where every agent has a row (empty: no
    rows); reads one instant's rows."""
    with path.open(newline="") as f:
        reader = csv.reader(f)
        next(reader)
        first = next(reader, None)
        if first is None:
            return set()
        agents = {first[1]}
        for row in reader:
            if row[0] != first[0]:
                break
            agents.add(row[1])
    return agents


def unknown_agents(path: Path, names: frozenset[str]) -> str | None:
    """Why the ``agent`` names are refused: some are not in the series (a typo would give an empty series, which
    reads as a run that recorded nothing); None where all are, or where the series has no rows to compare with."""
    known = series_agents(path)
    missing = sorted(names - known)
    if not known or not missing:
        return None
    shown = sorted(known)[:20]
    more = f" and {len(known) - len(shown)} more" if len(known) > len(shown) else ""
    return f"no agent {', '.join(map(repr, missing[:10]))} in this run; its agents are {', '.join(shown)}{more}"


def number(cell: str) -> float | None:
    """A quantity's cell as JSON can carry it: empty (does not apply) and non-finite cells become null."""
    if cell == "":
        return None
    x = float(cell)
    return x if math.isfinite(x) else None


def csv_chunks(path: Path, keep: RowFilter) -> Iterator[str]:
    """The filtered file as CSV, header first, in chunks of about :data:`CHUNK` characters."""
    with path.open(newline="") as f:
        reader = csv.reader(f)
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(next(reader))
        for row in keep.rows(reader):
            writer.writerow(row)
            if out.tell() >= CHUNK:
                yield out.getvalue()
                out.seek(0)
                out.truncate()
        yield out.getvalue()


def jsonl_chunks(path: Path, keep: RowFilter) -> Iterator[str]:
    """The filtered rows as JSON lines, one object per row keyed by the file's columns.

    Each line is formatted from the cells' text rather than through
    :func:`json.dumps` of a dict, several times faster per row: the worker
    writes numbers with ``%g``, which is JSON as it stands when finite.
    """
    finite = math.isfinite
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        line = "{" + ",".join(json.dumps(name).replace("%", "%%") + ":%s" for name in header) + "}\n"
        lines: list[str] = []
        size = 0
        for row in keep.rows(reader):
            cells = [c if c and finite(float(c)) else "null" for c in row[2:]]
            lines.append(line % (row[0], json.dumps(row[1]), *cells))
            size += len(lines[-1])
            if size >= CHUNK:
                yield "".join(lines)
                lines, size = [], 0
        yield "".join(lines)


def json_page(path: Path, keep: RowFilter, limit: int, offset: int) -> TimeseriesPage:
    """Rows ``offset`` to ``offset + limit`` of the filtered file (reading up to them, holding only them)."""
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        page = list(itertools.islice(keep.rows(reader), offset, offset + limit + 1))
    rows = [[float(r[0]), r[1], *map(number, r[2:])] for r in page[:limit]]
    return TimeseriesPage(
        columns=header, rows=rows, offset=offset, next_offset=offset + limit if len(page) > limit else None
    )


@router.get(
    "/{run_id}/timeseries",
    response_model=TimeseriesPage,
    responses={
        **NOT_FOUND,
        200: {
            "description": "CSV (``format=csv``), JSON lines (``format=jsonl``) or one page of rows (``format=json``)",
            "content": {"text/csv": {"schema": {"type": "string"}}, NDJSON: {"schema": {"type": "string"}}},
        },
    },
)
def get_timeseries(
    run_id: str,
    engine: EngineDep,
    settings: SettingsDep,
    _: CallerDep,
    format: Annotated[
        Literal["csv", "jsonl", "json"],
        Query(description="csv and jsonl stream the whole (filtered) series; json is one page of it"),
    ] = "csv",
    agent: Annotated[
        list[Annotated[str, StringConstraints(max_length=4096)]] | None,
        Query(max_length=1000, description="agents to keep: repeat it or give a comma-separated list"),
    ] = None,
    t_from: Annotated[float | None, Query(allow_inf_nan=False, description="first time kept [s]")] = None,
    t_to: Annotated[float | None, Query(allow_inf_nan=False, description="last time kept [s]")] = None,
    every: Annotated[
        int,
        Query(ge=1, le=1_000_000, description="keep one recorded instant in N (from the first), all agents at each"),
    ] = 1,
    limit: Annotated[int, Query(ge=1, le=MAX_PAGE_ROWS, description="format=json: rows per page")] = PAGE_ROWS,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000, description="format=json: rows to skip")] = 0,
):
    """The run's time series, long format (``t, agent`` then one column per quantity), filtered.

    Memory does not grow with the run: CSV and JSON lines stream (the
    unfiltered CSV is the file itself, sent in blocks), a JSON page holds at
    most ``limit`` rows. The generators are synchronous, so Starlette runs
    them in its thread pool and the event loop keeps answering.
    """
    if t_from is not None and t_to is not None and t_from > t_to:
        # An empty window is a mistake in the request, not an empty series.
        raise unprocessable(f"t_to = {t_to:g} s is before t_from = {t_from:g} s", "query", "t_to")
    path = result_file(settings, engine, run_id, "timeseries.csv")
    names = None if agent is None else frozenset(a for item in agent for a in item.split(",") if a)
    if names and (why := unknown_agents(path, names)):
        raise unprocessable(why, "query", "agent")
    keep = RowFilter(agents=names, t_from=t_from, t_to=t_to, every=every)
    if format == "json":
        return json_page(path, keep, limit, offset)
    if format == "jsonl":
        return StreamingResponse(jsonl_chunks(path, keep), media_type=NDJSON)
    if keep.keeps_all:
        return FileResponse(path, media_type="text/csv")  # the file itself, in blocks of 64 KiB
    return StreamingResponse(csv_chunks(path, keep), media_type="text/csv")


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


answer_allow(router)
