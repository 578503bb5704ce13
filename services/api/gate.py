"""The door every request passes before any route: the API key, text a database can store, a bounded body.

A pure ASGI middleware, so that nothing reads a body before the caller is
known: the key is checked from the headers alone, and a body is counted while
it streams in (chunked uploads carry no Content-Length) and cut off with 413
as soon as it passes the limit. Only then does the body reach FastAPI, which
parses it.
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any
from urllib.parse import unquote_to_bytes

from services.core.security import key_matches

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

OPEN_PATHS = frozenset({"/healthz", "/readyz", "/"})  # the page's shell loads without the key, then asks for it
KEY_HEADER = b"x-api-key"


def readable(raw: bytes) -> bool:
    """Whether percent-decoded URL text is UTF-8 without NUL or other control characters."""
    try:
        text = unquote_to_bytes(raw).decode("utf-8")
    except UnicodeDecodeError:
        return False
    return not any(ord(ch) < 0x20 or ord(ch) == 0x7F for ch in text)


class Gate:
    """Refuse a request before its body is read when its key is wrong (401), its URL holds text no
    database stores (422), or its body passes ``limit_for(path)`` bytes (413).

    Parameters
    ----------
    app
        The application behind the door.
    api_key
        The configured key; None leaves every path open.
    limit_for
        Largest body [bytes] accepted on a path.
    """

    def __init__(self, app: ASGIApp, *, api_key: str | None, limit_for: Callable[[str], int]) -> None:
        self.app = app
        self.api_key = api_key
        self.limit_for = limit_for

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope["path"]
        headers = dict(scope["headers"])
        if path not in OPEN_PATHS and not key_matches(_text(headers.get(KEY_HEADER)), self.api_key):
            await _answer(send, 401, {"detail": "missing or wrong API key (header X-API-Key)"})
            return
        for part, raw in (("path", scope.get("raw_path") or path.encode()), ("query", scope.get("query_string", b""))):
            if not readable(raw):
                msg = "holds a NUL byte, a control character or bytes that are not UTF-8"
                await _answer(send, 422, {"detail": [{"loc": [part], "msg": msg, "type": "value_error"}]})
                return
        limit = self.limit_for(path)
        length = headers.get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > limit):
            await _answer(send, 413, {"detail": f"request body over {limit} bytes"})
            return
        body = bytearray()
        more = True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > limit:
                await _answer(send, 413, {"detail": f"request body over {limit} bytes"})
                return
        await self.app(scope, _replay(bytes(body), receive), send)


def _text(raw: bytes | None) -> str | None:
    return None if raw is None else raw.decode("latin-1")


def _replay(body: bytes, receive: Receive) -> Receive:
    """The body already read, as one message; later calls wait for the client's disconnect."""
    sent = False

    async def again() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return again


async def _answer(send: Send, status: int, content: dict[str, Any]) -> None:
    body = json.dumps(content).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if status == 401:
        headers.append((b"www-authenticate", b'ApiKey header="X-API-Key"'))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
