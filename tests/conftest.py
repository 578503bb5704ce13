"""Shared fixtures: built-in scenarios and runs, computed once per session."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path

import pytest

from platoon import load_scenario, run
from platoon.results import RunResult
from platoon.scenario.load import read_source

BUILTIN_PLATOONS = ("hu2020-platoon-pf", "hu2020-platoon-tpf", "hu2020-platoon-linkfail")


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
