"""Shared fixtures: built-in scenarios and runs, computed once per session; databases for the service."""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from platoon import load_scenario, run
from platoon.results import RunResult
from platoon.scenario.load import read_source
from tests.databases import REQUIRE_ENV, TEST_URL_ENV, postgres_database

BUILTIN_PLATOONS = ("hu2020-platoon-pf", "hu2020-platoon-tpf", "hu2020-platoon-linkfail")
DATABASES = ("sqlite", "postgres")


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: half as many test processes again as there are cores.

    A third of the suite's time is the service's and the batch's tests waiting on
    their servers, workers and grace periods; a process more per two cores runs
    other tests meanwhile (on 2 cores: 12 min against about 15 with one per core).
    """
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return cores + cores // 2


@pytest.fixture(scope="session")
def builtin_run() -> Callable[..., RunResult]:
    """``builtin_run(name, backend=None)``: a built-in run once per session and backend, then shared."""
    cache: dict[tuple[str, str | None], RunResult] = {}

    def get(name: str, backend: str | None = None) -> RunResult:
        if (name, backend) not in cache:
            cache[(name, backend)] = run(load_scenario(name, backend=backend))
        return cache[(name, backend)]

    return get


@pytest.fixture(scope="session")
def builtin_runs(builtin_run) -> dict[str, RunResult]:
    """Each Chapter 6 built-in run once on the ode backend."""
    return {name: builtin_run(name) for name in BUILTIN_PLATOONS}


@pytest.fixture
def pf_data() -> dict:
    """A fresh, editable copy of the raw PF built-in."""
    return copy.deepcopy(read_source("hu2020-platoon-pf"))


@pytest.fixture
def repo_root() -> Path:
    return Path(__file__).resolve().parents[1]


@contextmanager
def _fresh_database(kind: str, folder: Path) -> Iterator[str]:
    """The URL of an empty database of ``kind``; PostgreSQL is skipped unless CI requires it."""
    if kind == "sqlite":
        yield f"sqlite:///{folder / 'platoon.sqlite'}"
        return
    admin_url = os.environ.get(TEST_URL_ENV)
    if not admin_url:
        if os.environ.get(REQUIRE_ENV):
            pytest.fail(f"{REQUIRE_ENV} is set but {TEST_URL_ENV} is not")
        pytest.skip(f"no PostgreSQL server: set {TEST_URL_ENV} (.ci/run starts one)")
    with postgres_database(admin_url) as url:
        yield url


@pytest.fixture(params=DATABASES)
def database_url(request, tmp_path_factory) -> Iterator[str]:
    """A fresh database for one test, once on SQLite and once on PostgreSQL.

    A service uses it through ``serving(..., env={"PLATOON_DATABASE_URL": database_url})``.
    """
    with _fresh_database(request.param, tmp_path_factory.mktemp("db")) as url:
        yield url


@pytest.fixture(scope="module", params=DATABASES)
def module_database_url(request, tmp_path_factory) -> Iterator[str]:
    """:func:`database_url` shared by a module's tests, for a server that the module starts once."""
    with _fresh_database(request.param, tmp_path_factory.mktemp("db")) as url:
        yield url
