"""Start ``platoon serve`` as a separate process on a free loopback port (benchmarks and tests use it)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import httpx

STOP_MARGIN_S = 20.0  # [s] beyond the grace period, for the server's own shutdown


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served(str):
    """The service's URL, and the server process behind it (tests signal it)."""

    process: subprocess.Popen


@contextmanager
def serving(
    data: Path,
    workers: int,
    api_key: str | None = None,
    timeout: float = 60.0,
    env: Mapping[str, str] | None = None,
) -> Iterator[Served]:
    """Run the service as a user starts it and yield its URL once every worker is up; stop it after
    (SIGTERM, then SIGKILL once the grace period it was given and a margin have passed).

    ``env`` adds environment variables (a ``PYTHONPATH`` that brings plugins, say).
    """
    port = free_port()
    given = dict(env or {})
    env = {k: v for k, v in os.environ.items() if k not in ("PLATOON_API_KEY", "PLATOON_DATABASE_URL")}
    env.update(given, PLATOON_DATA_DIR=str(data), PLATOON_WORKERS=str(workers))
    if api_key:
        env["PLATOON_API_KEY"] = api_key
    proc = subprocess.Popen(
        [sys.executable, "-m", "platoon", "serve", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    url = Served(f"http://127.0.0.1:{port}")
    url.process = proc
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                if httpx.get(f"{url}/readyz", timeout=1).json()["status"] == "ready":
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or proc.poll() is not None:
                err = proc.stderr.read().decode(errors="replace") if proc.poll() is not None and proc.stderr else ""
                raise RuntimeError(f"the service did not start: {err}")
            time.sleep(0.2)
        yield url
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=float(env.get("PLATOON_SHUTDOWN_GRACE_S", 30.0)) + STOP_MARGIN_S)
        except subprocess.TimeoutExpired:
            proc.kill()
