"""Request and response models (the OpenAPI document is built from these)."""

from __future__ import annotations

import datetime as dt
import functools
import operator
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    TypeAdapter,
    field_validator,
    model_validator,
)
from pydantic_core import core_schema

from platoon.backends import all_backend_names
from platoon.scenario.kinds import KINDS
from platoon.statuses import RunStatus
from services.api.deps import PlainText


def _in_utc(value: dt.datetime) -> dt.datetime:
    """``value`` in UTC; a naive value is taken as UTC already (every stored time is)."""
    return value.replace(tzinfo=dt.UTC) if value.tzinfo is None else value.astimezone(dt.UTC)


UtcDatetime = Annotated[dt.datetime, AfterValidator(_in_utc)]
"""A time that always serializes as RFC 3339 with its offset (``...Z``), whatever the database hands back."""


class _ScenarioSchema:
    """Annotation that documents a scenario body as the union of the registered kinds' schemas.

    Validation stays a plain JSON object: :func:`platoon.scenario.load.load_scenario`
    validates the scenario once, after the service's cheap checks, and its
    refusals keep their 422 shape. Only the OpenAPI document sees the kinds'
    schemas, generated from the registry when the document is first built, so
    plug-in kinds appear too.
    """

    @classmethod
    def __get_pydantic_core_schema__(cls, source: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.dict_schema(core_schema.str_schema(), core_schema.any_schema())

    @classmethod
    def __get_pydantic_json_schema__(cls, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler) -> dict:
        kinds = tuple(entry.schema.get() for _, entry in KINDS.items())
        # Through the handler, so that the kinds' models land in components/schemas and are referenced.
        documented = handler(TypeAdapter(functools.reduce(operator.or_, kinds)).core_schema)
        documented["description"] = (
            "a scenario of one registered kind (``kind``; missing means platoon), as ``platoon run`` reads it"
        )
        return documented


ScenarioJson = Annotated[dict[str, Any], _ScenarioSchema]
"""A scenario's JSON body: any object at parse time, documented as the kinds' schemas."""


class _SweepSchema:
    """Annotation that documents a batch's body as a sweep file's schema while parsing any JSON object.

    :func:`platoon.batch.sweep.load_sweep` validates the sweep once, so its
    refusals name the axis, the point and the field in the service's 422 shape.
    """

    @classmethod
    def __get_pydantic_core_schema__(cls, source: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.dict_schema(core_schema.str_schema(), core_schema.any_schema())

    @classmethod
    def __get_pydantic_json_schema__(cls, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler) -> dict:
        from platoon.batch.sweep import SweepSpec

        documented = handler(TypeAdapter(SweepSpec).core_schema)
        documented["description"] = (
            "a sweep as a sweep file holds it; ``base`` is a built-in scenario, a stored scenario's id or a mapping"
        )
        return documented


SweepJson = Annotated[dict[str, Any], _SweepSchema]
"""A batch's JSON body: any object at parse time, documented as a sweep file's schema."""


class ScenarioPublic(BaseModel):
    id: str
    name: str
    kind: str
    scenario: dict[str, Any]
    created_at: UtcDatetime


class ScenariosPublic(BaseModel):
    data: list[ScenarioPublic]
    count: int


class BuiltinPublic(BaseModel):
    name: str
    title: str


class NetworkCreate(BaseModel):
    """A SUMO network to upload: its ``.net.xml`` text and, optionally, a route file's."""

    model_config = ConfigDict(extra="forbid")

    name: PlainText = Field(max_length=128, min_length=1, description="a label; scenarios name the network by its id")
    net_xml: str = Field(min_length=1, description="the network, as netconvert or netgenerate wrote it")
    routes_xml: str | None = Field(None, description="a SUMO route file whose route ids scenarios may name")


class NetworkPublic(BaseModel):
    id: str = Field(description="what a scenario writes as sumo.network")
    name: str
    size_bytes: int
    edges: int
    routes: list[str]
    created_at: UtcDatetime


class NetworksPublic(BaseModel):
    data: list[NetworkPublic]
    count: int


class RunCreate(BaseModel):
    """Exactly one of ``builtin``, ``scenario_id`` or ``scenario``; optional backend and ``set`` overrides."""

    model_config = ConfigDict(extra="forbid")

    # Plain text before any lookup: a NUL is the client's 422 on every database, not a 404 or a 500.
    builtin: PlainText | None = Field(None, max_length=128)
    scenario_id: PlainText | None = Field(None, max_length=36)
    scenario: ScenarioJson | None = None
    backend: PlainText | None = Field(None, max_length=64, description="a registered backend; default: the scenario's")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted path -> value, as --set")
    plots: bool = Field(True, description="write the run's PNG plots")

    @field_validator("backend")
    @classmethod
    def _known_backend(cls, v: str | None) -> str | None:
        if v is not None and v not in all_backend_names():
            raise ValueError(f"unknown backend {v!r}; known: {all_backend_names()}")
        return v

    @model_validator(mode="after")
    def _one_source(self) -> RunCreate:
        given = [k for k in ("builtin", "scenario_id", "scenario") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of builtin, scenario_id or scenario (got {given or 'none'})")
        return self


class RunAccepted(BaseModel):
    id: str
    status: RunStatus


class RunPublic(BaseModel):
    id: str
    status: RunStatus
    name: str
    kind: str
    backend: str
    progress: float = Field(ge=0, le=1)
    error: str | None
    attempts: int
    created_at: UtcDatetime
    started_at: UtcDatetime | None
    finished_at: UtcDatetime | None


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int


class TimeseriesPage(BaseModel):
    """One page of a run's time series: rows ``[t, agent, *quantities]`` in the file's order."""

    columns: list[str] = Field(description="t, agent, then one name per quantity")
    rows: list[list[float | str | None]] = Field(description="null where a value does not apply or is not finite")
    offset: int = Field(description="rows skipped before this page (after the filters)")
    next_offset: int | None = Field(description="the offset of the next page; null on the last one")


class Message(BaseModel):
    detail: str


class Health(BaseModel):
    status: Literal["ok"]


class Ready(BaseModel):
    status: Literal["ready", "starting"]
    workers_alive: int
    queued: int


class BatchAccepted(BaseModel):
    id: str
    tasks: int = Field(description="points x seeds")
    simulations: int = Field(description="distinct scenarios among the tasks: one queued run each")


class BatchSummary(BaseModel):
    """A batch as listed: its size and how far its runs are."""

    id: str
    name: str
    title: str
    base: str = Field(description="the base scenario: a built-in's name, a stored scenario's id, or an inline name")
    axes: list[str]
    metrics: list[str] = Field(description="the collected metrics; empty means every scalar one")
    plots: bool
    created_at: UtcDatetime
    tasks: int
    points: int
    simulations: int = Field(description="distinct scenarios: tasks with one key share one run")
    counts: dict[str, int] = Field(
        description="tasks by their run's status, every status listed; ``deleted`` counts tasks whose run was deleted"
    )
    progress: float = Field(ge=0, le=1, description="the mean progress of its runs")
    done: bool = Field(description="every run has ended (a deleted one counts as ended)")


class BatchPublic(BatchSummary):
    run_ids: list[str] = Field(description="its runs, one per simulation, in plan order")


class BatchesPublic(BaseModel):
    data: list[BatchSummary]
    count: int


class BatchResults(BaseModel):
    """The results table, one row per task (``platoon batch``'s ``results.csv`` as JSON)."""

    columns: list[str] = Field(description="task, point, key, one per axis, seed, status, reason, metrics, wall_time_s")
    rows: list[list[Any]] = Field(description="one per task in plan order; null where a value is missing or not finite")
    unknown_metrics: list[str] = Field(
        default_factory=list,
        description="the sweep's metrics no run which ran has (a typo, or another kind's): their columns are empty",
    )
