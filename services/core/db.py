"""Tables and the engine: scenarios, runs and batches of runs; the run queue is the runs table itself."""

from __future__ import annotations

import datetime as dt
import os
import threading
from typing import ClassVar

from sqlalchemy import BigInteger, DateTime, Float, Integer, String, Text, create_engine, event
from sqlalchemy.engine import Dialect, Engine, make_url
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column
from sqlalchemy.types import TypeDecorator

# Each process holds one engine per URL; these bound its connections. The API answers requests
# from a thread pool (a few connections at once); a worker is single-threaded and uses one.
POOL_SIZE = 5
MAX_OVERFLOW = 2
POOL_TIMEOUT_S = 30.0  # [s] a request waits this long for a connection before failing

_engines: dict[tuple[int, str], Engine] = {}
_engines_lock = threading.Lock()


def now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class UTCDateTime(TypeDecorator[dt.datetime]):
    """An instant: stored in UTC, read back as an aware UTC datetime on every database.

    PostgreSQL keeps it in a ``timestamp with time zone`` whatever the server's time zone; SQLite
    has no zones and hands back the naive UTC text, which is given its zone here. A naive value
    is refused when written: which zone it meant cannot be known.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: dt.datetime | None, dialect: Dialect) -> dt.datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError(f"naive datetime {value.isoformat()} for a UTC column")
        return value.astimezone(dt.UTC)

    def process_result_value(self, value: dt.datetime | None, dialect: Dialect) -> dt.datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=dt.UTC) if value.tzinfo is None else value.astimezone(dt.UTC)


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict[type, type]] = {dt.datetime: UTCDateTime}


class ScenarioRow(Base):
    __tablename__ = "scenarios"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    kind: Mapped[str] = mapped_column(String(32))
    body: Mapped[str] = mapped_column(Text)
    created_at: Mapped[dt.datetime] = mapped_column(default=now)


class NetworkRow(Base):
    __tablename__ = "networks"
    id: Mapped[str] = mapped_column(String(64), primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    size_bytes: Mapped[int] = mapped_column(Integer)
    edges: Mapped[int] = mapped_column(Integer)
    routes: Mapped[str] = mapped_column(Text, default="[]")
    created_at: Mapped[dt.datetime] = mapped_column(default=now)


class RunRow(Base):
    __tablename__ = "runs"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    name: Mapped[str] = mapped_column(String(128))
    kind: Mapped[str] = mapped_column(String(32))
    backend: Mapped[str] = mapped_column(String(16))
    scenario: Mapped[str] = mapped_column(Text)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    plots: Mapped[bool] = mapped_column(default=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker_pid: Mapped[int | None] = mapped_column(Integer, nullable=True)
    key_id: Mapped[str] = mapped_column(String(64), default="")
    created_at: Mapped[dt.datetime] = mapped_column(default=now, index=True)
    started_at: Mapped[dt.datetime | None] = mapped_column(nullable=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(nullable=True)


class BatchRow(Base):
    """A sweep submitted to the service: what its plan described; its tasks are :class:`BatchTaskRow`."""

    __tablename__ = "batches"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    key_id: Mapped[str] = mapped_column(String(64), default="")
    plots: Mapped[bool] = mapped_column(default=False)
    description: Mapped[str] = mapped_column(Text)  # JSON: Plan.describe(), its axes and metrics among it
    created_at: Mapped[dt.datetime] = mapped_column(default=now, index=True)


class BatchTaskRow(Base):
    """One task of a batch and the run that computes it; tasks with one key share a run.

    A table of its own rather than a column of ``runs``: an existing database gets it from
    ``create_all`` without altering the run queue.
    """

    __tablename__ = "batch_tasks"
    batch_id: Mapped[str] = mapped_column(String(36), primary_key=True)
    task: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    point: Mapped[int] = mapped_column(Integer)
    seed: Mapped[int] = mapped_column(BigInteger)  # a sweep lists any seeds; the API refuses those past 64 bits
    values: Mapped[str] = mapped_column(Text)  # JSON: axis path -> value
    key: Mapped[str] = mapped_column(String(64))
    run_id: Mapped[str] = mapped_column(String(36), index=True)


class WorkerRow(Base):
    """A live worker process and the service that started it, each known by pid and start time
    [s since the epoch], so that a later start can tell its own processes from reused pids."""

    __tablename__ = "workers"
    pid: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    started: Mapped[float] = mapped_column(Float)
    parent_pid: Mapped[int] = mapped_column(Integer)
    parent_started: Mapped[float] = mapped_column(Float)


def make_engine(url: str) -> Engine:
    """This process's engine for ``url``, made (and its tables created) on the first call.

    Keyed by process id as well: a forked child must not use its parent's pooled connections, and
    a worker reuses its one engine for every run instead of opening a pool per run.
    """
    key = (os.getpid(), url)
    with _engines_lock:
        if key not in _engines:
            _engines[key] = _new_engine(url)
        return _engines[key]


def _new_engine(url: str) -> Engine:
    """An engine with a bounded pool; SQLite gets WAL and a busy timeout so that workers and the API share it."""
    parsed = make_url(url)
    sqlite = parsed.get_backend_name() == "sqlite"
    engine = create_engine(
        url,
        connect_args={"timeout": 30, "check_same_thread": False} if sqlite else {},
        pool_size=POOL_SIZE,
        max_overflow=MAX_OVERFLOW,
        pool_timeout=POOL_TIMEOUT_S,
        # A server restart or an idle timeout leaves dead connections in the pool: test before use.
        pool_pre_ping=not sqlite,
    )
    if sqlite:

        @event.listens_for(engine, "connect")
        def _pragmas(conn, _record) -> None:
            cur = conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

    Base.metadata.create_all(engine)
    return engine
