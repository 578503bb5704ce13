"""Simulation backends, chosen by name from :data:`BACKENDS`."""

from __future__ import annotations

from collections.abc import Callable

from platoon.results import RunResult

Backend = Callable[..., RunResult]
BACKENDS: dict[tuple[str, str], Backend] = {}


def register_backend(kind: str, name: str, backend: Backend) -> None:
    """Add a backend ``simulate(scenario, progress) -> RunResult`` for one scenario kind; once per pair."""
    if (kind, name) in BACKENDS:
        raise ValueError(f"backend {name!r} for {kind!r} scenarios is already registered")
    BACKENDS[(kind, name)] = backend


def backend_for(scenario) -> Backend:
    """The backend a scenario asks for."""
    try:
        return BACKENDS[(scenario.kind, scenario.backend)]
    except KeyError:
        known = sorted(name for kind, name in BACKENDS if kind == scenario.kind)
        raise ValueError(f"unknown backend {scenario.backend!r} for {scenario.kind!r}; known: {known}") from None


def _register_builtin_backends() -> None:
    from platoon.sim import containment, ode, sumo, swarm, tracking

    register_backend("platoon", "ode", ode.simulate)
    register_backend("platoon", "sumo", sumo.simulate)
    register_backend("containment", "ode", containment.simulate)
    register_backend("tracking", "ode", tracking.simulate)
    register_backend("swarm", "ode", swarm.simulate)


_register_builtin_backends()
