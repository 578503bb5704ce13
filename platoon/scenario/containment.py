"""Pydantic schema of a two-layer formation-containment scenario (Chapter 4).

Agents are linear, ``x' = A x + B u`` (Eq. 4.1); a virtual leader runs
``x' = (A + B K_1) x + B u_{N+1}`` (Eq. 4.2); leaders form ``h_i(t)`` around it
and followers converge into the leaders' convex hull. Formation references
are named shapes with exact derivatives, never expressions.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from platoon.core.graph import CommGraph
from platoon.scenario.base import ScenarioBase
from platoon.scenario.kinds import Budget, BudgetFields, raw_budget, raw_count, raw_number
from platoon.scenario.specs import (
    AdaptiveIntegratorSpec,
    AgentsInitialSpec,
    DynamicsSpec,
    GivenInitial,
    HarmonicShape,
    Id,
    LineSpec,
    LinkSpec,
    Matrix,
    RingSpec,
    Shape,
    StateValue,
    Strict,
    UnicycleSpec,
    UniformInitial,
    VectorInputSpec,
    design_problems,
    refuse_duplicates,
)


class DesignSpec(Strict):
    """Theorem 4.3.1's parameters."""

    Q: Matrix = Field(description="(n, n) ARE weight, positive definite")
    R: Matrix = Field(description="(m, m) ARE weight, positive definite")
    mu: float = Field(gt=0, description="leaders' robustness gain, Eq. (4.6)")
    eta: float = Field(gt=0, description="followers' robustness gain, Eq. (4.7)")
    sigma: float = Field(0.0, ge=0, description="bound on the virtual leader's input, Assumption 4.2.1")
    boundary_layer: float = Field(
        0.01, ge=0, description="width of f(.)'s boundary layer in B^T P xi units; 0: the exact sign function"
    )
    c0: float = Field(0.0, ge=0, description="initial coupling weights c_i(0), c-hat_i(0)")


class PerLeaderSpec(Strict):
    """One shape per leader id (leaders not named keep h_i = 0)."""

    kind: Literal["per_leader"]
    shapes: dict[Id, Shape]


class NoFormationSpec(Strict):
    """h_i = 0 for every leader: consensus on, or containment around, the virtual leader."""

    kind: Literal["none"]


FormationSpec = Annotated[RingSpec | LineSpec | PerLeaderSpec | NoFormationSpec, Field(discriminator="kind")]


class ContainmentMetricsSpec(Strict):
    hull_tol: float = Field(1e-3, gt=0, description="a follower this close to the hull counts as inside")
    hull_coords: list[int] | None = Field(
        None, min_length=1, description="state indices the hull is taken in; none: all"
    )
    settle_tol: float = Field(0.05, gt=0, description="error norm below which the run counts as settled")


class ContainmentScenario(ScenarioBase):
    """Two-layer formation-containment, Eq. (4.6)-(4.8)."""

    kind: Literal["containment"]
    dynamics: DynamicsSpec
    agents: Literal["linear", "unicycle"] = Field("linear", description="the agents' physical model")
    unicycle: UnicycleSpec = UnicycleSpec()
    design: DesignSpec
    virtual_leader: Id = "vl"
    virtual_leader_state: list[StateValue] = Field(description="x_{N+1}(0)")
    virtual_leader_input: VectorInputSpec | None = Field(None, description="u_{N+1}(t); none: zero")
    leaders: list[Id] = Field(min_length=1)
    followers: list[Id] = Field(default_factory=list)
    links: list[LinkSpec]
    formation: FormationSpec = NoFormationSpec(kind="none")
    initial: AgentsInitialSpec = UniformInitial()
    integrator: AdaptiveIntegratorSpec = AdaptiveIntegratorSpec()
    metrics: ContainmentMetricsSpec = ContainmentMetricsSpec()

    @property
    def ids(self) -> list[str]:
        """Followers, then leaders, then the virtual leader (the order of Eq. (4.3))."""
        return [*self.followers, *self.leaders, self.virtual_leader]

    def graph(self) -> CommGraph:
        return CommGraph(tuple(self.ids), {(lk.sender, lk.receiver): lk.weight for lk in self.links})

    @model_validator(mode="after")
    def _consistent(self) -> ContainmentScenario:
        n, m = self.dynamics.n, self.dynamics.m
        problems = []
        ids = self.ids
        refuse_duplicates("leaders", ids)
        problems += design_problems(self.dynamics, self.design.Q, self.design.R, self.agents)
        if len(self.virtual_leader_state) != n:
            problems.append(f"virtual_leader_state: needs {n} components")
        known = set(ids)
        leaders, followers = set(self.leaders), set(self.followers)
        for k, lk in enumerate(self.links):
            for end, name in (("from", lk.sender), ("to", lk.receiver)):
                if name not in known:
                    problems.append(f"links.{k}.{end}: unknown agent {name!r}")
            # Assumption 4.2.2: leaders hear leaders or the virtual leader; followers hear
            # leaders or followers; the virtual leader hears nobody.
            if lk.receiver == self.virtual_leader:
                problems.append(f"links.{k}.to: the virtual leader hears nobody (Assumption 4.2.2)")
            elif lk.receiver in leaders and lk.sender in followers:
                problems.append(
                    f"links.{k}: leader {lk.receiver!r} may not hear follower {lk.sender!r} (Assumption 4.2.2)"
                )
            elif lk.receiver in followers and lk.sender == self.virtual_leader:
                problems.append(
                    f"links.{k}: follower {lk.receiver!r} may not hear the virtual leader (Assumption 4.2.2)"
                )
        coords = self.metrics.hull_coords or []
        bad = [k for k, c in enumerate(coords) if not 0 <= c < n]
        if bad:
            problems.append(f"metrics.hull_coords.{bad[0]}: {coords[bad[0]]} is not a state index (0 to {n - 1})")
        if len(set(coords)) != len(coords):
            problems.append("metrics.hull_coords: an index appears twice")
        f = self.formation
        if isinstance(f, RingSpec) and len(f.amplitudes) != n:
            problems.append(f"formation.amplitudes: needs {n} components")
        if isinstance(f, LineSpec) and not len(f.origin) == len(f.step) == n:
            problems.append(f"formation: origin and step need {n} components")
        vi = self.virtual_leader_input
        if vi is not None and (len(vi.values) != len(vi.times) + 1 or any(len(v) != m for v in vi.values)):
            problems.append(f"virtual_leader_input: needs one more value than times, {m} components each")
        if isinstance(f, PerLeaderSpec):
            for lid, shape in f.shapes.items():
                if lid not in leaders:
                    problems.append(f"formation.shapes.{lid}: not a leader")
                size = len(shape.amplitudes) if isinstance(shape, HarmonicShape) else len(shape.value)
                if size != n:
                    problems.append(f"formation.shapes.{lid}: needs {n} components")
        if isinstance(self.initial, GivenInitial):
            for aid in [*self.followers, *self.leaders]:
                state = self.initial.states.get(aid)
                if state is None or len(state) != n:
                    problems.append(f"initial.states.{aid}: needs {n} components")
        if not self.design.eta >= self.design.mu >= self.design.sigma:
            problems.append(
                f"design: condition (4.17) needs eta >= mu >= sigma, got eta = {self.design.eta:g}, "
                f"mu = {self.design.mu:g}, sigma = {self.design.sigma:g}"
            )
        if problems:
            raise ValueError("\n".join(problems))
        graph = self.graph()
        among_leaders = graph.subgraph([*self.leaders, self.virtual_leader])
        lost = among_leaders.unreachable_from([self.virtual_leader])
        # Leaders that hear nobody are the containment special case of Remark 4.2.1, not a broken 4.3.1.
        if lost and any(r in leaders for _, r in among_leaders.weights):
            raise ValueError(
                f"links: Assumption 4.3.1 fails: leaders {lost} have no path from the virtual leader through leaders"
            )
        lost = [a for a in graph.unreachable_from(self.leaders) if a in followers]
        if lost:
            raise ValueError(f"links: Assumption 4.3.2 fails: followers {lost} have no path from any leader")
        return self


BUDGET_FIELDS = BudgetFields(
    agents="leaders",
    step="integrator.step",
    record_interval="integrator.record_interval",
    step_default=AdaptiveIntegratorSpec.model_fields["step"].default,
    record_default=AdaptiveIntegratorSpec.model_fields["record_interval"].default,
)


def budget(scenario: ContainmentScenario) -> Budget:
    """Agents, integration steps and recorded samples of a formation-containment run."""
    integ = scenario.integrator
    return Budget.of(len(scenario.ids), scenario.duration, integ.step, integ.record_interval, fields=BUDGET_FIELDS)


def estimate(data: Mapping[str, Any]) -> Budget | None:
    """:func:`budget` read from a raw mapping before validation: linear, never raising."""
    return raw_budget(
        data,
        raw_count(data, "followers") + raw_count(data, "leaders") + 1,
        raw_number(data, "integrator.step", BUDGET_FIELDS.step_default),
        raw_number(data, "integrator.record_interval", BUDGET_FIELDS.record_default),
        BUDGET_FIELDS,
    )
