"""Scenario kinds: one registry, each entry a kind's schema, assembler, design summary, budget and summary.

The ``kind`` field of a scenario picks its entry (a missing ``kind`` means a
platoon, Chapter 6). Every door reads this registry: loading validates with
the kind's schema, :func:`platoon.run` assembles with its assembler, ``platoon
gains`` prints its design summary, loading with limits checks its budget
(estimated from the raw mapping first, :mod:`platoon.scenario.limits`), and the
command line prints its summary lines. Entries are lazy (``"module:attribute"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from platoon.registry import Ref, Registry, ref

DEFAULT_KIND = "platoon"


@dataclass(frozen=True)
class BudgetFields:
    """Where a kind's budget comes from in its scenario: the paths a refusal names.

    Attributes
    ----------
    agents : str
        The list whose length counts the agents (``vehicles``).
    step : str
        The integration step [s] (``integrator.step``).
    record_interval : str
        The time between recorded samples [s] (``integrator.record_interval``).
    step_default, record_default : float
        Their schema defaults [s]: a refusal blames the interval when it is
        below its default, else the ``duration``.
    events : str
        What makes the communication graph change (``topology.random_failures``); empty if nothing.
    """

    agents: str
    step: str
    record_interval: str
    step_default: float
    record_default: float
    events: str = ""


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
    events : float
        Changes of the communication graph: explicit events, the expected
        number of random link failures and restores, topology switches.
    duration, step, record_interval : float
        The figures ``steps`` and ``samples`` come from [s].
    fields : BudgetFields or None
        Where those figures are in the scenario, for refusals that name them.
    """

    agents: int
    steps: float
    samples: float
    events: float = 0.0
    duration: float = 0.0
    step: float = 0.0
    record_interval: float = 0.0
    fields: BudgetFields | None = None

    @classmethod
    def of(
        cls,
        agents: int,
        duration: float,
        step: float,
        record_interval: float,
        *,
        events: float = 0.0,
        fields: BudgetFields | None = None,
    ) -> Budget:
        """``agents`` integrated at ``step`` [s] and recorded every ``record_interval`` [s] for ``duration`` [s]."""
        return cls(
            agents,
            duration / step,
            (duration / record_interval + 1) * agents,
            events,
            duration,
            step,
            record_interval,
            fields,
        )


def raw_number(data: Any, path: str, default: float | None = None) -> float | None:
    """The positive finite number at a dotted ``path`` of a raw mapping, ``default`` where it is absent.

    Never raises: a value of the wrong type, non-positive or non-finite gives
    None, and full validation names it. Numbers written as text (``"1e12"``,
    which YAML reads as a string and pydantic accepts) count as numbers.
    """
    node = data
    for key in path.split("."):
        if not isinstance(node, Mapping):
            return None
        if key not in node:
            return default
        node = node[key]
    if isinstance(node, bool):
        return None
    if isinstance(node, str):
        try:
            node = float(node)
        except ValueError:
            return None
    if not isinstance(node, int | float) or not 0 < node < math.inf:
        return None
    try:
        return float(node)
    except OverflowError:  # an integer of hundreds of digits: validation refuses it as not finite
        return None


def raw_count(data: Any, path: str) -> int:
    """The length of the list at a dotted ``path`` of a raw mapping; 0 where it is absent or not a list."""
    node = data
    for key in path.split("."):
        if not isinstance(node, Mapping) or key not in node:
            return 0
        node = node[key]
    return len(node) if isinstance(node, list) else 0


def raw_budget(
    data: Mapping[str, Any],
    agents: int,
    step: float | None,
    record_interval: float | None,
    fields: BudgetFields,
    events: float = 0.0,
) -> Budget | None:
    """:meth:`Budget.of` from a raw mapping's figures, or None without a usable ``duration`` (validation's)."""
    duration = raw_number(data, "duration")
    if duration is None:
        return None
    # A step or interval that is unusable is validation's to name; the default keeps the other figures honest.
    return Budget.of(
        agents,
        duration,
        step or fields.step_default,
        record_interval or fields.record_default,
        events=events,
        fields=fields,
    )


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
        ``budget(scenario) -> Budget``: the exact budget of a validated scenario.
    estimate
        ``estimate(data) -> Budget | None``: the same budget read from a raw
        mapping before validation, in time linear in its size, never
        raising; at least the exact budget (the admission check of
        :func:`platoon.scenario.limits.admit`). None: the kind is only
        checked after validation.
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
    estimate: Ref[Callable[[Mapping[str, Any]], Budget | None]] | None = None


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
    estimate: str | Callable[[Mapping[str, Any]], Budget | None] | None = None,
) -> None:
    """Register a scenario kind; objects or ``"module:attribute"`` text, imported on first use."""
    KINDS.register(
        name,
        KindEntry(
            name,
            ref(schema),
            ref(assemble),
            ref(design),
            ref(budget),
            ref(summary),
            description,
            None if estimate is None else ref(estimate),
        ),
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
    estimate="platoon.scenario.platoon:estimate",
    summary="platoon.apps.platoon.results:summary",
    description="heterogeneous vehicle platoons, Chapter 6",
)
register_kind(
    "tracking",
    schema="platoon.scenario.tracking:TrackingScenario",
    assemble="platoon.apps.tracking.problem:TrackingProblem",
    design="platoon.apps.tracking.problem:design_summary",
    budget="platoon.scenario.tracking:budget",
    estimate="platoon.scenario.tracking:estimate",
    summary="platoon.apps.tracking.simulate:summary",
    description="time-varying group formation tracking, Chapter 3",
)
register_kind(
    "containment",
    schema="platoon.scenario.containment:ContainmentScenario",
    assemble="platoon.apps.containment.problem:ContainmentProblem",
    design="platoon.apps.containment.problem:design_summary",
    budget="platoon.scenario.containment:budget",
    estimate="platoon.scenario.containment:estimate",
    summary="platoon.apps.containment.simulate:summary",
    description="two-layer formation-containment, Chapter 4",
)
register_kind(
    "swarm",
    schema="platoon.scenario.swarm:SwarmScenario",
    assemble="platoon.apps.swarm.problem:SwarmProblem",
    design="platoon.apps.swarm.problem:design_summary",
    budget="platoon.scenario.swarm:budget",
    estimate="platoon.scenario.swarm:estimate",
    summary="platoon.apps.swarm.simulate:summary",
    description="tri-rotor UAV swarms, Chapter 5",
)
