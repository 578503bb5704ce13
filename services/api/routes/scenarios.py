"""Stored scenarios and the built-ins."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Request, Response

from platoon.errors import BudgetError, ScenarioError
from platoon.scenario.base import ScenarioBase
from platoon.scenario.builtins import BUILTINS, builtin_titles
from platoon.scenario.limits import Limits
from platoon.scenario.load import load_scenario
from services import crud
from services.api.deps import CallerDep, EngineDep, PageDep, SettingsDep
from services.core.config import Settings
from services.models import BuiltinPublic, ScenarioJson, ScenarioPublic, ScenariosPublic

router = APIRouter(prefix="/v1", tags=["scenarios"])

LOCATION = {"Location": {"description": "the path of what was created", "schema": {"type": "string"}}}
METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def answer_allow(router: APIRouter) -> None:
    """Give each path of ``router`` one route for the methods it lacks: OPTIONS gets 204 and ``Allow``, the rest 405.

    Starlette answers a method a path lacks from the first route that matches
    the path alone, so its ``Allow`` named that route's methods only (GET of
    ``/v1/runs``, not POST). Call it after the router's last route.
    """
    allowed: dict[str, set[str]] = {}
    for route in router.routes:
        allowed.setdefault(route.path, set()).update(route.methods)
    for path, methods in allowed.items():
        allow = ", ".join(sorted(methods | {"OPTIONS"}))
        router.add_api_route(
            path.removeprefix(router.prefix),
            _answer(allow),
            methods=[m for m in METHODS if m not in methods],
            include_in_schema=False,
        )


def _answer(allow: str):
    def answer(request: Request) -> Response:
        if request.method == "OPTIONS":
            return Response(status_code=204, headers={"Allow": allow})
        raise HTTPException(
            status_code=405, detail=f"{request.method} not allowed; allowed: {allow}", headers={"Allow": allow}
        )

    return answer


def validated(source, settings: Settings, overrides=None, backend=None) -> ScenarioBase:
    """:func:`load_scenario` within the service's limits, validating once.

    The budget is read from the raw mapping before anything is built (linear
    in its size), so an oversized scenario costs the API next to nothing:
    413 names the field to change; any other refusal is a 422.
    """
    try:
        return load_scenario(source, overrides, backend=backend, limits=service_limits(settings))
    except BudgetError as exc:
        raise refuse(exc, status=413) from None
    except ScenarioError as exc:
        raise refuse(exc) from None


def service_limits(settings: Settings) -> Limits:
    """The service's budget for one run (``PLATOON_MAX_*``)."""
    return Limits(
        agents=settings.max_agents,
        steps=settings.max_steps,
        samples=settings.max_samples,
        events=settings.max_events,
        values=settings.max_values,
        lift="an operator raises PLATOON_MAX_AGENTS, _STEPS, _SAMPLES, _EVENTS or _VALUES",
    )


def refuse(exc: ScenarioError, status: int = 422) -> HTTPException:
    """``status`` in the shape of FastAPI's own validation errors, so that one schema describes both."""
    detail = [
        {"loc": ["body", *path.split(".")] if path else ["body"], "msg": reason, "type": "value_error"}
        for path, reason in exc.problems
    ]
    return HTTPException(status_code=status, detail=detail)


def public(row) -> ScenarioPublic:
    return ScenarioPublic(
        id=row.id, name=row.name, kind=row.kind, scenario=json.loads(row.body), created_at=row.created_at
    )


@router.post(
    "/scenarios",
    response_model=ScenarioPublic,
    status_code=201,
    responses={
        201: {"description": "stored; ``Location`` is the scenario", "headers": LOCATION},
        422: {"description": "invalid scenario: field paths and reasons"},
    },
)
def create_scenario(
    response: Response, engine: EngineDep, settings: SettingsDep, _: CallerDep, body: Annotated[ScenarioJson, Body()]
) -> ScenarioPublic:
    scenario = validated(body, settings)
    row = crud.create_scenario(engine=engine, name=scenario.name, kind=scenario.kind, body=scenario.resolved())
    response.headers["Location"] = str(router.url_path_for("get_scenario", scenario_id=row.id))
    return public(row)


@router.get("/scenarios", response_model=ScenariosPublic)
def list_scenarios(
    engine: EngineDep,
    _: CallerDep,
    page: PageDep,
) -> ScenariosPublic:
    rows, count = crud.list_scenarios(engine=engine, limit=page.limit, offset=page.offset)
    return ScenariosPublic(data=[public(r) for r in rows], count=count)


@router.get("/scenarios/{scenario_id}", response_model=ScenarioPublic, responses={404: {}})
def get_scenario(scenario_id: str, engine: EngineDep, _: CallerDep) -> ScenarioPublic:
    row = crud.get_scenario(engine=engine, scenario_id=scenario_id)
    if row is None:
        raise HTTPException(status_code=404, detail=f"no scenario {scenario_id!r}")
    return public(row)


@router.get("/builtins", response_model=list[BuiltinPublic])
def list_builtins(_: CallerDep) -> list[BuiltinPublic]:
    return [BuiltinPublic(name=n, title=t) for n, t in builtin_titles().items()]


@router.get("/builtins/{name}", response_model=dict[str, Any], responses={404: {}})
def get_builtin(name: str, _: CallerDep) -> dict[str, Any]:
    if name not in BUILTINS:
        raise HTTPException(status_code=404, detail=f"no built-in scenario {name!r}")
    return load_scenario(name).resolved()


answer_allow(router)
