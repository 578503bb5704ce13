"""Pydantic schema of a time-varying group formation tracking scenario (Chapter 3).

Followers split into subgroups, each tracking a convex combination of its
own leaders (targets) with its own time-varying formation, Eq. (3.3); the
subgroup structure, the graph and the formations may change at given times
(``phases``). Leaders have their own bounded inputs.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, model_validator

from platoon.core.graph import CommGraph
from platoon.scenario.base import ScenarioBase
from platoon.scenario.kinds import Budget, BudgetFields, raw_budget, raw_count, raw_number
from platoon.scenario.specs import (
    AdaptiveIntegratorSpec,
    AgentsInitialSpec,
    DynamicsSpec,
    GivenInitial,
    GroupShapeSpec,
    Id,
    LinkSpec,
    Matrix,
    RingSpec,
    StateValue,
    Strict,
    UnicycleSpec,
    UniformInitial,
    VectorInputSpec,
    design_problems,
    refuse_duplicates,
)


class TrackingDesignSpec(Strict):
    """Theorem 3.3.1's parameters."""

    Q: Matrix = Field(description="(n, n) ARE weight, positive definite")
    R: Matrix = Field(description="(m, m) ARE weight, positive definite")
    mu: float = Field(gt=0, description="robustness gain, must exceed sigma, Eq. (3.13)")
    sigma: float = Field(0.0, ge=0, description="bound on the leaders' inputs, Assumption 3.2.1")
    boundary_layer: float = Field(0.01, ge=0, description="width of f(.)'s boundary layer; 0: exact")
    c0: float = Field(1.0, gt=0, description="c_i(0) > 0")


class SubgroupSpec(Strict):
    """Followers that track a convex combination of ``leaders`` in a ring formation."""

    followers: list[Id] = Field(min_length=1)
    leaders: list[Id] = Field(min_length=1)
    formation: GroupShapeSpec


class PhaseSpec(Strict):
    """From ``start`` on: this graph and these subgroups."""

    start: float = Field(ge=0, description="[s]")
    links: list[LinkSpec]
    subgroups: list[SubgroupSpec] = Field(min_length=1)


class LeaderSpec(Strict):
    id: Id
    input: VectorInputSpec | None = Field(None, description="u_k(t); none: zero")


class TrackingScenario(ScenarioBase):
    """Time-varying group formation tracking, Eq. (3.4)."""

    kind: Literal["tracking"]
    dynamics: DynamicsSpec
    agents: Literal["linear", "unicycle"] = "linear"
    unicycle: UnicycleSpec = UnicycleSpec()
    design: TrackingDesignSpec
    followers: list[Id] = Field(min_length=1)
    leaders: list[LeaderSpec] = Field(min_length=1)
    phases: list[PhaseSpec] = Field(min_length=1)
    initial: AgentsInitialSpec = UniformInitial()
    leader_initial: dict[Id, list[StateValue]] = Field(default_factory=dict, description="leaders' x(0); default 0")
    integrator: AdaptiveIntegratorSpec = AdaptiveIntegratorSpec()
    settle_tol: float = Field(0.05, gt=0, description="formation tracking error norm counted as settled")

    @property
    def leader_ids(self) -> list[str]:
        return [ld.id for ld in self.leaders]

    @property
    def ids(self) -> list[str]:
        """Followers, then leaders (the order of Eq. (3.5))."""
        return [*self.followers, *self.leader_ids]

    def graph(self, phase: PhaseSpec) -> CommGraph:
        return CommGraph(tuple(self.ids), {(lk.sender, lk.receiver): lk.weight for lk in phase.links})

    @model_validator(mode="after")
    def _consistent(self) -> TrackingScenario:
        n, m = self.dynamics.n, self.dynamics.m
        problems = []
        ids = self.ids
        refuse_duplicates("followers", ids)
        problems += design_problems(self.dynamics, self.design.Q, self.design.R, self.agents)
        if self.design.mu <= self.design.sigma:
            problems.append(f"design.mu: condition (3.13) needs mu > sigma = {self.design.sigma:g}")
        for k, ld in enumerate(self.leaders):
            if ld.input is not None:
                if any(len(v) != m for v in ld.input.values):
                    problems.append(f"leaders.{k}.input.values: each value needs {m} components")
                if len(ld.input.values) != len(ld.input.times) + 1:
                    problems.append(f"leaders.{k}.input: needs one more value than times")
        leader_set = set(self.leader_ids)
        for lid, x0 in self.leader_initial.items():
            if lid not in leader_set or len(x0) != n:
                problems.append(f"leader_initial.{lid}: not a leader with {n} components")
        if isinstance(self.initial, GivenInitial):
            for fid in self.followers:
                if len(self.initial.states.get(fid, [])) != n:
                    problems.append(f"initial.states.{fid}: needs {n} components")
        starts = [p.start for p in self.phases]
        if starts[0] != 0 or any(b <= a for a, b in itertools.pairwise(starts)):
            problems.append("phases: starts must begin at 0 and increase")
        known, leaders = set(ids), set(self.leader_ids)
        for j, ph in enumerate(self.phases):
            named = [f for g in ph.subgroups for f in g.followers]
            if sorted(named) != sorted(self.followers):
                problems.append(f"phases.{j}.subgroups: every follower belongs to exactly one subgroup")
            for g in ph.subgroups:
                f = g.formation
                size = {len(f.amplitudes)} if isinstance(f, RingSpec) else {len(f.origin), len(f.step)}
                if size != {n}:
                    problems.append(f"phases.{j}.subgroups: the formation needs {n} components")
                if not set(g.leaders) <= leaders:
                    problems.append(f"phases.{j}.subgroups: unknown leaders {sorted(set(g.leaders) - leaders)}")
            for k, lk in enumerate(ph.links):
                if not {lk.sender, lk.receiver} <= known:
                    problems.append(f"phases.{j}.links.{k}: unknown agent")
                elif lk.sender == lk.receiver:
                    problems.append(f"phases.{j}.links.{k}: {lk.sender!r} hears itself (no self-loops)")
                elif lk.receiver in leaders:
                    problems.append(f"phases.{j}.links.{k}.to: leader {lk.receiver!r} must not have neighbours")
        if problems:
            raise ValueError("\n".join(problems))
        for j, ph in enumerate(self.phases):
            problems += [f"phases.{j}: {p}" for p in assumption_violations(self, ph)]
        if problems:
            raise ValueError("\n".join(problems))
        return self


def assumption_violations(sc: TrackingScenario, phase: PhaseSpec) -> list[str]:
    """Assumptions 3.3.1-3.3.3 for one phase, each failure naming the agent or subgroup.

    O(followers + leaders + links) per phase: each follower's in-links are gathered once.
    """
    out = []
    weights = {(lk.sender, lk.receiver): lk.weight for lk in phase.links}
    into: dict[str, list[tuple[str, float]]] = {}
    for (s, r), w in weights.items():
        into.setdefault(r, []).append((s, w))
    all_leaders = set(sc.leader_ids)
    group_of = {f: k for k, g in enumerate(phase.subgroups) for f in g.followers}
    for k, g in enumerate(phase.subgroups):
        own = set(g.leaders)
        members = set(g.followers)
        informed = []
        for f in g.followers:
            heard = {s for s, _ in into.get(f, ()) if s in all_leaders}
            if heard - own:
                out.append(f"Assumption 3.3.1 fails: {f!r} hears leaders {sorted(heard - own)} of another subgroup")
            if heard and heard != own:
                out.append(f"Assumption 3.3.1 fails: {f!r} hears some but not all of its leaders {sorted(own)}")
            if heard == own:
                informed.append(f)
        if not informed:
            out.append(f"Assumption 3.3.1 fails: subgroup {k} has no well-informed follower")
            continue
        inside = {(s, f): w for f in g.followers for s, w in into.get(f, ()) if s in members}
        reach = CommGraph(tuple(g.followers), inside).reachable_from(informed)
        for f in g.followers:
            if f not in reach:
                out.append(f"Assumption 3.3.1 fails: uninformed {f!r} has no path from a well-informed follower")
    # Assumption 3.3.2: subgroups form no cycle.
    edges = {(group_of[s], group_of[r]) for (s, r) in weights if s in group_of and r in group_of}
    edges = {(a, b) for a, b in edges if a != b}
    level = CommGraph(tuple(str(k) for k in range(len(phase.subgroups))), {(str(a), str(b)): 1.0 for a, b in edges})
    if not level.is_acyclic_among(list(level.nodes)):
        out.append("Assumption 3.3.2 fails: the subgroups form a cycle")
    # Assumption 3.3.3: inter-subgroup weights into each follower sum to zero.
    for f in sc.followers:
        total = sum(w for s, w in into.get(f, ()) if s in group_of and group_of[s] != group_of[f])
        if abs(total) > 1e-12:
            out.append(f"Assumption 3.3.3 fails: weights into {f!r} from other subgroups sum to {total:g}, not 0")
    return out


BUDGET_FIELDS = BudgetFields(
    agents="followers",
    step="integrator.step",
    record_interval="integrator.record_interval",
    step_default=AdaptiveIntegratorSpec.model_fields["step"].default,
    record_default=AdaptiveIntegratorSpec.model_fields["record_interval"].default,
)


def budget(scenario: TrackingScenario) -> Budget:
    """Agents, integration steps and recorded samples of a tracking run."""
    integ = scenario.integrator
    return Budget.of(len(scenario.ids), scenario.duration, integ.step, integ.record_interval, fields=BUDGET_FIELDS)


def estimate(data: Mapping[str, Any]) -> Budget | None:
    """:func:`budget` read from a raw mapping before validation: linear, never raising."""
    return raw_budget(
        data,
        raw_count(data, "followers") + raw_count(data, "leaders"),
        raw_number(data, "integrator.step", BUDGET_FIELDS.step_default),
        raw_number(data, "integrator.record_interval", BUDGET_FIELDS.record_default),
        BUDGET_FIELDS,
    )
