"""Dependencies shared by the routes: settings, engine, the caller's key."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Query, Request
from sqlalchemy.engine import Engine

from services.core.config import Settings
from services.core.security import key_id, key_matches


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def caller(
    settings: Annotated[Settings, Depends(get_settings)],
    x_api_key: Annotated[str | None, Header()] = None,
) -> str:
    """The caller's key id; 401 when a key is configured and this one is missing or wrong."""
    if not key_matches(x_api_key, settings.api_key):
        raise HTTPException(status_code=401, detail="missing or wrong API key (header X-API-Key)")
    return key_id(x_api_key)


SettingsDep = Annotated[Settings, Depends(get_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
CallerDep = Annotated[str, Depends(caller)]


@dataclass
class Page:
    """Which page of a listing: at most ``limit`` rows after the first ``offset``."""

    limit: int = Query(50, ge=1, le=500)
    offset: int = Query(0, ge=0, le=1_000_000_000)


PageDep = Annotated[Page, Depends()]
