"""Liveness and readiness; never behind the API key."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services import crud
from services.api.deps import EngineDep
from services.api.routes.scenarios import answer_allow
from services.models import Health, Ready

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz() -> Health:  # on the event loop itself: no thread-pool hop under load
    return Health(status="ok")


@router.get("/readyz", response_model=Ready)
def readyz(request: Request, engine: EngineDep) -> Ready:
    alive = request.app.state.pool.alive if request.app.state.pool else 0
    return Ready(status="ready" if alive else "starting", workers_alive=alive, queued=crud.count_queued(engine=engine))


answer_allow(router)
