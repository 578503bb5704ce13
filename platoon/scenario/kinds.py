"""Scenario kinds: one registry, each entry a kind's schema, assembler, design summary, budget and summary.

The ``kind`` field of a scenario picks its entry (a missing ``kind`` means a
platoon, Chapter 6). Every door reads this registry: loading validates with
the kind's schema, :func:`platoon.run` assembles with its assembler, ``platoon
gains`` prints its design summary, the service checks its budget, and the
command line prints its summary lines. Entries are lazy (``"module:attribute"``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from platoon.registry import Ref, Registry, ref

DEFAULT_KIND = "platoon"


@dataclass(frozen=True)
class Budget:
    """What a run will cost before it starts, from its scenario alone.

    Attributes
    ----------
    agents : int
        Simulated agents.
    steps : float
        Integration steps (duration / step).
    samples : float
        Recorded (time, agent) samples: the rows of ``timeseries.csv``.
    """

    agents: int
    steps: float
    samples: float

    @classmethod
    def of(cls, agents: int, duration: float, step: float, record_interval: float) -> Budget:
        """``agents`` integrated at ``step`` [s] and recorded every ``record_interval`` [s] for ``duration`` [s]."""
        return cls(agents, duration / step, (duration / record_interval + 1) * agents)


@dataclass(frozen=True)
class KindEntry:
    """One registered scenario kind.

    Attributes
    ----------
    name
        The ``kind`` a scenario names.
    schema
        Its pydantic model, a subclass of :class:`platoon.scenario.base.ScenarioBase`.
    assemble
        ``assemble(scenario) -> problem``: the one assembly of a run (gains, signals, timelines).
    design
        ``design(problem) -> dict``: what ``platoon gains`` prints.
    budget
        ``budget(scenario) -> Budget``.
    summary
        ``summary(metrics) -> list[str]``: the lines ``platoon run`` prints under the status.
    description
        One line.
    """

    name: str
    schema: Ref[type]
    assemble: Ref[Callable[[Any], Any]]
    design: Ref[Callable[[Any], dict]]
    budget: Ref[Callable[[Any], Budget]]
    summary: Ref[Callable[[dict], list[str]]]
    description: str = ""


KINDS: Registry[KindEntry] = Registry("scenario kind")


def register_kind(
    name: str,
    *,
    schema: str | type,
    assemble: str | Callable[[Any], Any],
    design: str | Callable[[Any], dict],
    budget: str | Callable[[Any], Budget],
    summary: str | Callable[[dict], list[str]],
    description: str = "",
) -> None:
    """Register a scenario kind; objects or ``"module:attribute"`` text, imported on first use."""
    KINDS.register(
        name, KindEntry(name, ref(schema), ref(assemble), ref(design), ref(budget), ref(summary), description)
    )


def kind_entry(kind: str) -> KindEntry:
    """The entry of ``kind``; a refusal lists the known kinds."""
    return KINDS[kind]


register_kind(
    "platoon",
    schema="platoon.scenario.platoon:PlatoonScenario",
    assemble="platoon.apps.platoon.assembly:assemble",
    design="platoon.apps.platoon.assembly:design_summary",
    budget="platoon.scenario.platoon:budget",
    summary="platoon.apps.platoon.results:summary",
    description="heterogeneous vehicle platoons, Chapter 6",
)
register_kind(
    "tracking",
    schema="platoon.scenario.tracking:TrackingScenario",
    assemble="platoon.apps.tracking.problem:TrackingProblem",
    design="platoon.apps.tracking.problem:design_summary",
    budget="platoon.scenario.tracking:budget",
    summary="platoon.apps.tracking.simulate:summary",
    description="time-varying group formation tracking, Chapter 3",
)
register_kind(
    "containment",
    schema="platoon.scenario.containment:ContainmentScenario",
    assemble="platoon.apps.containment.problem:ContainmentProblem",
    design="platoon.apps.containment.problem:design_summary",
    budget="platoon.scenario.containment:budget",
    summary="platoon.apps.containment.simulate:summary",
    description="two-layer formation-containment, Chapter 4",
)
register_kind(
    "swarm",
    schema="platoon.scenario.swarm:SwarmScenario",
    assemble="platoon.apps.swarm.problem:SwarmProblem",
    design="platoon.apps.swarm.problem:design_summary",
    budget="platoon.scenario.swarm:budget",
    summary="platoon.apps.swarm.simulate:summary",
    description="tri-rotor UAV swarms, Chapter 5",
)
