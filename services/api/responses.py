"""The service's JSON responses and error handlers."""

from __future__ import annotations

import json
from typing import Any

import fastapi
from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from sqlalchemy.exc import SQLAlchemyError
from starlette.exceptions import HTTPException


class SafeJSONResponse(JSONResponse):
    """JSON with every non-ASCII character escaped.

    A refusal echoes what was refused, and a lone surrogate (``"\\ud800"`` is
    valid JSON text) cannot be encoded as UTF-8; escaped, it can.
    """

    def render(self, content: Any) -> bytes:
        return json.dumps(content, ensure_ascii=True, allow_nan=False, separators=(",", ":")).encode("ascii")


async def invalid_request(request: Request, exc: RequestValidationError) -> Response:
    """FastAPI's 422, rendered safely."""
    return SafeJSONResponse(status_code=422, content={"detail": jsonable_encoder(exc.errors())})


async def http_error(request: Request, exc: HTTPException) -> Response:
    """FastAPI's answer to an HTTPException, rendered safely."""
    headers = getattr(exc, "headers", None)
    if exc.status_code < 200 or exc.status_code in (204, 205, 304):
        return Response(status_code=exc.status_code, headers=headers)
    return SafeJSONResponse(status_code=exc.status_code, content={"detail": exc.detail}, headers=headers)


async def database_busy(request: Request, exc: SQLAlchemyError) -> Response:
    """The database did not answer in time (every pooled connection busy, or the server away): 503, so
    that a client retries instead of reading a server error."""
    return SafeJSONResponse(
        status_code=503,
        content={"detail": f"the database is unavailable ({type(exc).__name__}); retry shortly"},
        headers={"Retry-After": "5"},
    )


def unprocessable(msg: str, *loc: str) -> fastapi.HTTPException:
    """A 422 naming the place ``loc`` of what it refuses (``"body", "net_xml"``; ``"query", "agent"``), in the
    shape FastAPI gives its own validation errors."""
    return fastapi.HTTPException(status_code=422, detail=[{"loc": list(loc), "msg": msg, "type": "value_error"}])
