"""Request and response models (the OpenAPI document is built from these)."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from platoon.backends import all_backend_names
from platoon.statuses import RunStatus


class ScenarioPublic(BaseModel):
    id: str
    name: str
    kind: str
    scenario: dict[str, Any]
    created_at: dt.datetime


class ScenariosPublic(BaseModel):
    data: list[ScenarioPublic]
    count: int


class BuiltinPublic(BaseModel):
    name: str
    title: str


class NetworkCreate(BaseModel):
    """A SUMO network to upload: its ``.net.xml`` text and, optionally, a route file's."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(max_length=128, min_length=1, description="a label; scenarios name the network by its id")
    net_xml: str = Field(min_length=1, description="the network, as netconvert or netgenerate wrote it")
    routes_xml: str | None = Field(None, description="a SUMO route file whose route ids scenarios may name")


class NetworkPublic(BaseModel):
    id: str = Field(description="what a scenario writes as sumo.network")
    name: str
    size_bytes: int
    edges: int
    routes: list[str]
    created_at: dt.datetime


class NetworksPublic(BaseModel):
    data: list[NetworkPublic]
    count: int


class RunCreate(BaseModel):
    """Exactly one of ``builtin``, ``scenario_id`` or ``scenario``; optional backend and ``set`` overrides."""

    model_config = ConfigDict(extra="forbid")

    builtin: str | None = Field(None, max_length=128)
    scenario_id: str | None = Field(None, max_length=36)
    scenario: dict[str, Any] | None = None
    backend: str | None = Field(None, max_length=64, description="a registered backend; default: the scenario's")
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
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int


class Message(BaseModel):
    detail: str


class Health(BaseModel):
    status: Literal["ok"]


class Ready(BaseModel):
    status: Literal["ready", "starting"]
    workers_alive: int
    queued: int
