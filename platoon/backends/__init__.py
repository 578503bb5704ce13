"""Simulation backends: every backend of every scenario kind, registered here and nowhere else.

An entry names its code lazily (``"module:attribute"``), so that looking a
backend up, listing them or validating a scenario against them imports no
simulator. :mod:`platoon.backends.contract` says what a backend receives,
records and returns; :mod:`platoon.backends.toolkit` is what they share.

A backend's options are the scenario section named after it (``sumo:`` for
``sumo``), validated by its ``options`` model; its ``check`` adds the rules
that only it needs, at validation time, so that a run it cannot do is
refused at the door with the field named.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from platoon.registry import Ref, Registry, ref

Problems = list[tuple[str, str]]
"""``(field path, reason)`` pairs, as :class:`platoon.errors.ScenarioError` takes them."""


@dataclass(frozen=True)
class BackendEntry:
    """One registered backend.

    Attributes
    ----------
    kind, name
        The scenario kind it simulates and its name there (``scenario.backend``).
    simulate
        ``simulate(problem, progress) -> RunResult``
        (:class:`platoon.backends.contract.Simulate`).
    options
        The pydantic model of its scenario section (named ``name``), or None.
    check
        ``check(scenario) -> [(path, reason), ...]``: its own rules, run when a
        scenario naming it is validated; None when it has none.
    description
        One line: what it models.
    episode
        ``open_episode(problem, seed) -> Episode``: the run advanced from
        outside one control period at a time
        (:mod:`platoon.backends.episode`); None where the backend cannot be.
    """

    kind: str
    name: str
    simulate: Ref[Callable[..., Any]]
    options: Ref[type] | None = None
    check: Ref[Callable[[Any], Problems]] | None = None
    description: str = ""
    episode: Ref[Callable[..., Any]] | None = None


BACKENDS: Registry[BackendEntry] = Registry("backend")


def _key(kind: str, name: str) -> str:
    return f"{kind}/{name}"


def register_backend(
    kind: str,
    name: str,
    simulate: str | Callable[..., Any],
    *,
    options: str | type | None = None,
    check: str | Callable[[Any], Problems] | None = None,
    description: str = "",
    episode: str | Callable[..., Any] | None = None,
) -> None:
    """Register a backend of one scenario kind; a (kind, name) pair can be registered once.

    Parameters
    ----------
    kind
        The scenario kind (``platoon``, ``tracking``, ...).
    name
        The backend's name, what a scenario's ``backend`` field holds.
    simulate, options, check, episode
        Objects or ``"module:attribute"`` text imported on first use
        (see :class:`BackendEntry`).
    description
        One line: what it models.
    """
    entry = BackendEntry(kind, name, ref(simulate), ref(options), ref(check), description, ref(episode))
    BACKENDS.register(_key(kind, name), entry)


def unregister_backend(kind: str, name: str) -> None:
    """Remove a backend (tests use it to clean up)."""
    BACKENDS.unregister(_key(kind, name))


def has_backend(kind: str, name: str) -> bool:
    """Whether ``kind`` has a backend called ``name``."""
    return _key(kind, name) in BACKENDS


def backends_for(kind: str) -> list[str]:
    """Names of the backends of ``kind``, sorted."""
    return sorted(entry.name for _, entry in BACKENDS.items() if entry.kind == kind)


def all_backend_names() -> list[str]:
    """Every backend name of any kind, sorted and without repeats."""
    return sorted({entry.name for _, entry in BACKENDS.items()})


def backend_entry(kind: str, name: str) -> BackendEntry:
    """The entry of backend ``name`` for ``kind``; a refusal lists the known ones."""
    from platoon.errors import RegistryError

    if not has_backend(kind, name):
        raise RegistryError(f"unknown backend {name!r} for {kind} scenarios; known: {backends_for(kind)}")
    return BACKENDS[_key(kind, name)]


def option_sections(kind: str) -> dict[str, BackendEntry]:
    """``{section name: entry}`` of the backends of ``kind`` that take options."""
    return {e.name: e for _, e in BACKENDS.items() if e.kind == kind and e.options is not None}


register_backend(
    "platoon",
    "ode",
    "platoon.backends.ode:simulate",
    check="platoon.backends.ode:check",
    description="the platoon's nonlinear model on its own: exact neighbour states, no road",
    episode="platoon.backends.ode_episode:open_episode",
)
register_backend(
    "platoon",
    "sumo",
    "platoon.backends.sumo.simulate:simulate",
    options="platoon.backends.sumo.options:SumoOptions",
    check="platoon.backends.sumo.options:check",
    description="SUMO hosts the vehicles on a road network, in-process through libsumo",
    episode="platoon.backends.sumo.episode:open_episode",
)
register_backend(
    "platoon",
    "highway",
    "platoon.backends.highway.simulate:simulate",
    options="platoon.backends.highway.options:HighwayOptions",
    check="platoon.backends.highway.options:check",
    description="highway-env hosts the members on a multi-lane road among its IDM/MOBIL traffic",
    episode="platoon.backends.highway.simulate:open_episode",
)
register_backend("tracking", "ode", "platoon.apps.tracking.simulate:simulate", description="Chapter 3's agents")
register_backend("containment", "ode", "platoon.apps.containment.simulate:simulate", description="Chapter 4's agents")
register_backend("swarm", "ode", "platoon.apps.swarm.simulate:simulate", description="Chapter 5's tri-rotors")
