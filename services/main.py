"""The FastAPI application: routes, limits, the worker pool's lifetime."""

from __future__ import annotations

import asyncio
import os
import threading
from contextlib import asynccontextmanager
from importlib import resources

import sqlalchemy.exc
from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from platoon.backends.sumo.networks import FILES_ENV, NETWORKS_ENV
from services.api.gate import Gate
from services.api.responses import SafeJSONResponse, database_busy, http_error, invalid_request
from services.api.routes import batches, health, networks, runs, scenarios
from services.core.config import Settings
from services.core.db import make_engine
from services.worker import WorkerPool

SUPERVISE_EVERY_S = 0.5


def create_app(settings: Settings | None = None, *, workers: bool = True) -> FastAPI:
    """The service; ``workers=False`` serves the API without running anything (for the schema)."""
    settings = settings or Settings()
    # Uploaded networks are a registered networks folder for the API's checks and the workers' runs
    # (spawned workers inherit the environment); client scenarios never name server files.
    os.environ[NETWORKS_ENV] = str(settings.networks_dir.resolve())
    os.environ[FILES_ENV] = "refuse"

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        app.state.settings = settings
        app.state.engine = make_engine(settings.url)
        app.state.pool = None
        stop = threading.Event()
        supervisor = None
        if workers:
            pool = WorkerPool(settings)
            pool.start()
            app.state.pool = pool

            def supervise() -> None:
                while not stop.wait(SUPERVISE_EVERY_S):
                    pool.supervise()

            supervisor = threading.Thread(target=supervise, daemon=True, name="platoon-supervisor")
            supervisor.start()
        yield
        # The server has stopped accepting requests; running runs get the grace period, the rest is queued.
        stop.set()
        if supervisor is not None:
            supervisor.join()
        if app.state.pool is not None:
            await asyncio.to_thread(app.state.pool.stop)

    app = FastAPI(
        title="platoon",
        version="0.1.0",
        lifespan=lifespan,
        default_response_class=SafeJSONResponse,
        exception_handlers={
            RequestValidationError: invalid_request,
            StarletteHTTPException: http_error,
            # A pool timeout or a lost server; an integrity error would be a bug and stays a 500.
            sqlalchemy.exc.TimeoutError: database_busy,
            sqlalchemy.exc.OperationalError: database_busy,
        },
        description="Scenarios in, runs out: platoons, formations and swarms on one core.",
    )

    def limit_for(path: str) -> int:
        # An uploaded network is larger than any scenario: its own limit, with room for the JSON around it.
        return 2 * settings.max_network_bytes if path == "/v1/networks" else settings.max_request_bytes

    app.add_middleware(Gate, api_key=settings.api_key, limit_for=limit_for)

    app.include_router(health.router)
    app.include_router(scenarios.router)
    app.include_router(runs.router)
    app.include_router(networks.router)
    app.include_router(batches.router)

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def index() -> str:
        return resources.files("services").joinpath("static/index.html").read_text(encoding="utf-8")

    return app


HTTP_DRAIN_S = 5.0  # [s] how long a stop waits for open requests (a slow download) before closing them


def serve(settings: Settings, host: str, port: int) -> None:
    """Serve until SIGTERM or Ctrl-C; the workers stop claiming runs the moment the signal arrives."""
    import uvicorn

    app = create_app(settings)

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame) -> None:
            pool = getattr(app.state, "pool", None)
            if pool is not None:
                pool.drain()
            super().handle_exit(sig, frame)

    config = uvicorn.Config(app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=HTTP_DRAIN_S)
    Server(config).run()
