"""Pydantic schema of a tri-rotor swarm scenario (Chapter 5)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, model_validator

from platoon.core.graph import CommGraph
from platoon.scenario.base import ScenarioBase
from platoon.scenario.kinds import Budget, BudgetFields, raw_budget, raw_count, raw_number
from platoon.scenario.specs import Id, LinkSpec, Strict, refuse_duplicates
from platoon.vehicles import trirotor


class UavSpec(Strict):
    """Table 5.2's parameters, overridable."""

    mass: float = Field(trirotor.MASS, gt=0, description="[kg]")
    arm: float = Field(trirotor.ARM, gt=0, description="[m]")
    k_f: float = Field(trirotor.K_F, gt=0, description="[kg m / rad^2]")
    k_d: float = Field(trirotor.K_D, gt=0, description="[kg m^2 / rad^2]")
    max_rpm: float | None = Field(trirotor.MAX_RPM, gt=0, description="motor speed limit [rpm]; none: unlimited")
    servo_delay: float = Field(trirotor.SERVO_DELAY, ge=0, description="servo response delay [s]")


class SwarmDesignSpec(Strict):
    """Weights of the AREs (5.68) and (5.78), as diagonals, and the coupling gain."""

    Q: list[float] = Field(description="12 diagonal entries")
    R: list[float] = Field(description="6 diagonal entries")
    Q_obs: list[float] = Field(description="process-noise intensity, 12 diagonal entries")
    R_obs: list[float] = Field(description="measurement-noise intensity, 6 diagonal entries")
    c: float | None = Field(None, gt=0, description="coupling gain; none: the bound of (5.70)")


class HexagonSpec(Strict):
    """A regular polygon rotating in the x-y plane at ``height`` above the target, each UAV facing the centre."""

    kind: Literal["hexagon"] = "hexagon"
    radius: float = Field(gt=0, description="[m]")
    omega: float = Field(description="[rad/s]")
    height: float = Field(description="[m] above the target")


class NoiseSpec(Strict):
    measurement_std: float = Field(0.0, ge=0, description="white noise on y = [eta, lambda] [rad, m]")
    process_std: float = Field(0.0, ge=0, description="white noise on the observer's model [per sqrt(s)]")
    seed: int = Field(0, ge=0)


class SwarmScenario(ScenarioBase):
    """Tri-rotors under robust feedback linearisation and the observer-based formation protocol."""

    kind: Literal["swarm"]
    uav: UavSpec = UavSpec()
    design: SwarmDesignSpec
    leader: Id = "0"
    leader_state: list[float] = Field(description="x_0 in the coordinates of Eq. (5.46)")
    uavs: list[Id] = Field(min_length=1)
    topologies: list[list[LinkSpec]] = Field(min_length=1, description="switched in turn")
    switch_period: float = Field(5.0, gt=0, description="[s]")
    formation: HexagonSpec
    start_box: float = Field(2.0, ge=0, description="UAVs start at rest, uniform in +-start_box m around the target")
    seed: int = Field(0, ge=0)
    observer_offset: float = Field(0.5, description="initial error of every observer's position estimate [m]")
    noise: NoiseSpec = NoiseSpec()
    step: float = Field(0.002, gt=0, description="fixed step of the sampled controller and the integrator [s]")
    record_interval: float = Field(0.05, gt=0, description="[s]")
    settle_position_m: float = Field(0.1, gt=0)
    settle_attitude_rad: float = Field(0.05, gt=0)

    @property
    def ids(self) -> list[str]:
        return [*self.uavs, self.leader]

    def graph(self, links: list[LinkSpec]) -> CommGraph:
        """The graph of one topology."""
        return CommGraph(tuple(self.ids), {(lk.sender, lk.receiver): lk.weight for lk in links})

    def graphs(self) -> list[CommGraph]:
        return [self.graph(t) for t in self.topologies]

    @model_validator(mode="after")
    def _consistent(self) -> SwarmScenario:
        problems = []
        refuse_duplicates("uavs", self.ids)
        for name, size in (("Q", 12), ("R", 6), ("Q_obs", 12), ("R_obs", 6)):
            vals = getattr(self.design, name)
            if len(vals) != size or min(vals) <= 0:
                problems.append(f"design.{name}: needs {size} positive entries")
        if len(self.leader_state) != 12:
            problems.append("leader_state: needs 12 entries")
        known = set(self.ids)
        for k, topo in enumerate(self.topologies):
            for j, lk in enumerate(topo):
                if not {lk.sender, lk.receiver} <= known:
                    problems.append(f"topologies.{k}.{j}: unknown agent")
                elif lk.receiver == self.leader:
                    problems.append(f"topologies.{k}.{j}.to: the leader hears nobody")
        for name in ("step", "record_interval"):
            if getattr(self, name) > self.duration:
                problems.append(f"{name}: {getattr(self, name):g} s exceeds the duration")
        if self.uav.servo_delay > self.duration:
            # The run holds one command per step of delay: a delay beyond the run would only cost memory.
            problems.append(f"uav.servo_delay: {self.uav.servo_delay:g} s exceeds the duration")
        ratio = self.uav.servo_delay / self.step
        if abs(ratio - round(ratio)) > 1e-9:
            problems.append("uav.servo_delay: must be a multiple of step")
        if problems:
            raise ValueError("\n".join(problems))
        for k, topo in enumerate(self.topologies):
            # One graph at a time, stopping at the first that fails: a list of many empty
            # topologies must not cost a graph of every agent each.
            lost = self.graph(topo).unreachable_from([self.leader])
            if lost:
                raise ValueError(f"topologies.{k}: Assumption 5.3.1 fails, no path from the leader to {lost}")
        return self


BUDGET_FIELDS = BudgetFields(
    agents="uavs",
    step="step",
    record_interval="record_interval",
    step_default=SwarmScenario.model_fields["step"].default,
    record_default=SwarmScenario.model_fields["record_interval"].default,
    events="switch_period",
)


def budget(scenario: SwarmScenario) -> Budget:
    """UAVs, controller steps, recorded samples and topology switches of a swarm run."""
    return Budget.of(
        len(scenario.ids),
        scenario.duration,
        scenario.step,
        scenario.record_interval,
        events=scenario.duration / scenario.switch_period,
        fields=BUDGET_FIELDS,
    )


def estimate(data: Mapping[str, Any]) -> Budget | None:
    """:func:`budget` read from a raw mapping before validation: linear, never raising."""
    duration = raw_number(data, "duration")
    period = raw_number(data, "switch_period", SwarmScenario.model_fields["switch_period"].default)
    return raw_budget(
        data,
        raw_count(data, "uavs") + 1,
        raw_number(data, "step", BUDGET_FIELDS.step_default),
        raw_number(data, "record_interval", BUDGET_FIELDS.record_default),
        BUDGET_FIELDS,
        duration / period if duration is not None and period is not None else 0.0,
    )
