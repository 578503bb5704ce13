"""What a run may cost, checked before it is validated and again after.

A scenario of a few hundred bytes can ask for 10^14 integration steps, 10^11
recorded samples or millions of random link failures; a list of 26,000
vehicles is expensive to validate at all. :func:`admit` reads each kind's
budget (:attr:`platoon.scenario.kinds.KindEntry.estimate`) straight from the
raw mapping, in time linear in its size and before any model is built;
:func:`check_budget` checks the validated scenario's exact budget
(:attr:`~platoon.scenario.kinds.KindEntry.budget`) against the same
:class:`Limits`. :func:`platoon.scenario.load.load_scenario` applies both when
given limits. Each refusal is a :class:`platoon.errors.BudgetError` whose
problems name the field to change, its value, the limit and how to lift it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from platoon.errors import BudgetError
from platoon.scenario.kinds import DEFAULT_KIND, KINDS, Budget

BYTES_PER_SAMPLE = 1024
"""Memory a run holds per recorded (time, agent) sample [bytes], an upper figure: the states, the
derived errors and safety figures, and the rows of ``timeseries.csv`` while they are written
(a platoon run on the ode backend measured about 320)."""

MACHINE_MEMORY_SHARE = 0.5
"""The share of physical memory the command line lets one run's recorded samples take."""

CLI_MAX_STEPS = 1e8
"""Integration steps the command line allows: about a day of CPU at the 10^3 steps per second
that a platoon of six vehicles measured on one loaded core."""

MAX_DEPTH = 64
"""Nesting of mappings and lists a scenario may have; the deepest built-in section is 5 levels."""

CLI_MAX_EVENTS = 1e6
"""Changes of the communication graph the command line allows; each one keeps a graph of the links."""


def physical_memory() -> int:
    """This machine's physical memory [bytes]; 8 GiB where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return 8 * 2**30


@dataclass(frozen=True)
class Limits:
    """The most one run may cost; None: no limit on that figure.

    Attributes
    ----------
    agents : float or None
        Simulated agents (vehicles, robots, UAVs, virtual leaders included).
    steps : float or None
        Integration steps, ``duration / step``.
    samples : float or None
        Recorded (time, agent) samples, ``(duration / record_interval + 1) * agents``.
    events : float or None
        Changes of the communication graph: explicit events, the expected
        random link failures and restores, topology switches.
    values : float or None
        JSON values in the scenario and its overrides (every mapping, list,
        string and number counts one): validating, and reporting what is
        wrong with, a list of 10^5 items costs seconds whatever it holds.
    depth : int or None
        Nesting of mappings and lists; the copy and the validation recurse.
    lift : str
        How the caller lifts the limits, ending each refusal (e.g. ``"run
        with --no-limits"``); empty: nothing is said.
    """

    agents: float | None = None
    steps: float | None = None
    samples: float | None = None
    events: float | None = None
    values: float | None = None
    depth: int | None = MAX_DEPTH
    lift: str = ""

    @classmethod
    def for_this_machine(cls, lift: str = "") -> Limits:
        """The command line's defaults: recorded samples within :data:`MACHINE_MEMORY_SHARE` of this
        machine's memory at :data:`BYTES_PER_SAMPLE` each, :data:`CLI_MAX_STEPS` steps and
        :data:`CLI_MAX_EVENTS` graph events; agents are left to the schemas."""
        samples = MACHINE_MEMORY_SHARE * physical_memory() / BYTES_PER_SAMPLE
        return cls(steps=CLI_MAX_STEPS, samples=samples, events=CLI_MAX_EVENTS, lift=lift)


def check_shape(data: Any, overrides: Mapping[str, Any] | None, limits: Limits) -> None:
    """Refuse a raw scenario (and its overrides) with more JSON values or deeper nesting than ``limits``
    allow, in one pass that never recurses.

    Raises
    ------
    BudgetError
        Naming the longest list (where a large scenario's size lies) or the deepest path.
    """
    if limits.values is None and limits.depth is None:
        return
    values = 0
    longest, longest_path = -1, ""
    stack: list[tuple[Any, str, int]] = [(data, "", 1)]
    stack += [(v, str(k), 2) for k, v in (overrides or {}).items()]
    while stack:
        node, path, depth = stack.pop()
        values += 1
        if limits.depth is not None and depth > limits.depth:
            raise BudgetError([(path, f"nested more than {limits.depth} levels deep{_lift(limits)}")])
        if isinstance(node, Mapping):
            stack.extend((v, f"{path}.{k}" if path else str(k), depth + 1) for k, v in node.items())
        elif isinstance(node, list):
            if len(node) > longest:
                longest, longest_path = len(node), path
            stack.extend((v, f"{path}.{i}" if path else str(i), depth + 1) for i, v in enumerate(node))
        if limits.values is not None and values > limits.values:
            where = f"; its longest list is {longest_path} with {longest} items" if longest >= 0 else ""
            raise BudgetError(
                [(longest_path, f"the scenario holds more than {limits.values:.6g} values{where}{_lift(limits)}")]
            )


def _lift(limits: Limits) -> str:
    return f"; {limits.lift}" if limits.lift else ""


def admit(data: Mapping[str, Any], limits: Limits) -> None:
    """Refuse a raw scenario mapping whose budget exceeds ``limits``, before it is validated.

    Linear in the size of ``data`` and never fooled into building a model:
    counts are read from the data, absent fields take the schema's
    defaults, and values of the wrong type are left to full validation (a
    mapping this lets through may still be invalid).

    Parameters
    ----------
    data
        The merged raw mapping: a file or built-in with its overrides applied.
    limits
        The caller's limits.

    Raises
    ------
    BudgetError
        Naming each field whose figure exceeds its limit.
    """
    kind = data.get("kind", DEFAULT_KIND)
    if not isinstance(kind, str) or kind not in KINDS:
        return  # validation names the unknown kind
    estimate = KINDS[kind].estimate
    budget = estimate.get()(data) if estimate is not None else None
    if budget is not None:
        _refuse(budget, limits)


def check_budget(scenario: Any, limits: Limits) -> Budget:
    """The exact budget of a validated scenario (its kind's ``budget``), refused if it exceeds ``limits``.

    Raises
    ------
    BudgetError
        Naming each field whose figure exceeds its limit.
    """
    budget = KINDS[scenario.kind].budget.get()(scenario)
    _refuse(budget, limits)
    return budget


def _refuse(budget: Budget, limits: Limits) -> None:
    problems = budget_problems(budget, limits)
    if problems:
        raise BudgetError(problems)


def budget_problems(budget: Budget, limits: Limits) -> list[tuple[str, str]]:
    """``(field path, reason)`` for each figure of ``budget`` above its limit; empty when it fits."""
    f = budget.fields
    out: list[tuple[str, str]] = []
    lift = _lift(limits)
    if limits.agents is not None and budget.agents > limits.agents:
        where = f.agents if f else ""
        out.append((where, f"{budget.agents} agents exceed the limit of {limits.agents:.6g}{lift}"))
    if limits.steps is not None and budget.steps > limits.steps:
        step = f.step if f else "step"
        # Blame the step when it is finer than its default, else the duration.
        where = step if f and budget.step < f.step_default else "duration"
        out.append(
            (
                where,
                f"{budget.steps:.3g} integration steps ({budget.duration:g} s at {step} = {budget.step:g} s), "
                f"above the limit of {limits.steps:.3g}: shorten duration or lengthen {step}{lift}",
            )
        )
    if limits.samples is not None and budget.samples > limits.samples:
        rec = f.record_interval if f else "record_interval"
        where = rec if f and budget.record_interval < f.record_default else "duration"
        out.append(
            (
                where,
                f"{budget.samples:.3g} recorded samples ({budget.duration:g} s every {rec} = "
                f"{budget.record_interval:g} s, {budget.agents} agents), above the limit of "
                f"{limits.samples:.3g}: shorten duration or raise {rec}{lift}",
            )
        )
    if limits.events is not None and budget.events > limits.events:
        where = f.events if f and f.events else "duration"
        out.append(
            (
                where,
                f"{budget.events:.3g} expected changes of the communication graph in {budget.duration:g} s, "
                f"above the limit of {limits.events:.3g}{lift}",
            )
        )
    return out
