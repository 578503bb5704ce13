"""Throw-away databases for the service tests: a SQLite file, or a fresh database on a PostgreSQL server.

The PostgreSQL server is named by ``PLATOON_TEST_DATABASE_URL`` (``postgresql+psycopg://user@host:port/db``,
a database the tests may use to create and drop others); ``.ci/run`` starts one and sets it.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager

from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.pool import NullPool

TEST_URL_ENV = "PLATOON_TEST_DATABASE_URL"
REQUIRE_ENV = "PLATOON_REQUIRE_POSTGRES"
# Sessions of every test database start in a zone other than UTC, so that an instant stored or read
# as local time is off by an hour or two instead of passing unseen.
SESSION_TIME_ZONE = "Europe/Berlin"


def _admin(url: str):
    """A connection-per-use engine outside any transaction: CREATE and DROP DATABASE refuse to run in one."""
    return create_engine(url, isolation_level="AUTOCOMMIT", poolclass=NullPool)


@contextmanager
def postgres_database(admin_url: str) -> Iterator[str]:
    """A new, empty database on ``admin_url``'s server for the block; yields its URL, drops it after."""
    name = f"platoon_test_{uuid.uuid4().hex[:16]}"
    admin = _admin(admin_url)
    with admin.connect() as conn:
        conn.exec_driver_sql(f'CREATE DATABASE "{name}"')
        conn.exec_driver_sql(f"ALTER DATABASE \"{name}\" SET timezone = '{SESSION_TIME_ZONE}'")
    try:
        yield make_url(admin_url).set(database=name).render_as_string(hide_password=False)
    finally:
        # FORCE: a service that was just stopped may leave a connection closing on the server's side.
        with admin.connect() as conn:
            conn.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        admin.dispose()


def client_connections(url: str) -> list[tuple[int, int, str]]:
    """(backend pid, client port, state) of every client connected to ``url``'s database, this query's own left out."""
    engine = _admin(url)
    try:
        with engine.connect() as conn:
            rows = conn.execute(
                text(
                    "SELECT pid, client_port, coalesce(state, '') FROM pg_stat_activity"
                    " WHERE datname = current_database() AND pid <> pg_backend_pid()"
                    " AND backend_type = 'client backend'"
                )
            ).all()
    finally:
        engine.dispose()
    return [tuple(r) for r in rows]
