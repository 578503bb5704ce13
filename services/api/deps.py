"""Dependencies shared by the routes: settings, engine, the caller's key, text a database can store."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Query, Request
from pydantic import AfterValidator
from sqlalchemy.engine import Engine

from services.core.config import Settings
from services.core.security import key_id, key_matches

# C0 controls, DEL and lone surrogates: PostgreSQL refuses NUL in text, UTF-8 cannot encode a lone
# surrogate, and no id or name the service hands out contains any of them.
_NOT_PLAIN = re.compile("[\x00-\x1f\x7f\ud800-\udfff]")


def plain_text(value: str) -> str:
    """``value`` when it holds no control character or lone surrogate; ValueError (a 422) otherwise.

    Checked before any query, so that such text is the client's error on every database instead of
    a 404 on SQLite and a 500 on PostgreSQL.
    """
    if (bad := _NOT_PLAIN.search(value)) is not None:
        raise ValueError(f"control character or lone surrogate U+{ord(bad.group()):04X} at position {bad.start()}")
    return value


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def caller(
    settings: Annotated[Settings, Depends(get_settings)],
    x_api_key: Annotated[str | None, Header()] = None,
) -> str:
    """The caller's key id; 401 when a key is configured and this one is missing or wrong.

    Without a configured key every caller is one: a header of the caller's choosing must not buy a
    fresh share of the per-key queue limit.
    """
    if not key_matches(x_api_key, settings.api_key):
        raise HTTPException(status_code=401, detail="missing or wrong API key (header X-API-Key)")
    return key_id(x_api_key if settings.api_key else None)


# For ids and names in a path, a query or a request model: ``run_id: PlainText`` answers 422 in
# FastAPI's validation-error shape (type "value_error") when plain_text() refuses the value.
PlainText = Annotated[str, AfterValidator(plain_text)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
CallerDep = Annotated[str, Depends(caller)]


@dataclass
class Page:
    """Which page of a listing: at most ``limit`` rows after the first ``offset``."""

    limit: int = Query(50, ge=1, le=500)
    offset: int = Query(0, ge=0, le=1_000_000_000)


PageDep = Annotated[Page, Depends()]
