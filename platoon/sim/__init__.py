"""Simulation backends, chosen by name from :data:`BACKENDS`."""

from __future__ import annotations

from collections.abc import Callable

from platoon.results import RunResult
from platoon.scenario.schema import Scenario

Backend = Callable[..., RunResult]
BACKENDS: dict[str, Backend] = {}


def register_backend(name: str, backend: Backend) -> None:
    """Add a backend ``simulate(scenario, progress) -> RunResult``; a name can be registered once."""
    if name in BACKENDS:
        raise ValueError(f"backend {name!r} is already registered")
    BACKENDS[name] = backend


def backend_for(scenario: Scenario) -> Backend:
    """The backend a scenario asks for."""
    try:
        return BACKENDS[scenario.backend]
    except KeyError:
        raise ValueError(f"unknown backend {scenario.backend!r}; known: {sorted(BACKENDS)}") from None


def _register_builtin_backends() -> None:
    from platoon.sim import ode, sumo

    register_backend("ode", ode.simulate)
    register_backend("sumo", sumo.simulate)


_register_builtin_backends()
