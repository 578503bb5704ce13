"""Pydantic schema of a tri-rotor swarm scenario (Chapter 5)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, model_validator

from platoon.core.graph import CommGraph
from platoon.scenario.base import ScenarioBase
from platoon.scenario.kinds import Budget, BudgetFields, raw_budget, raw_count, raw_number
from platoon.scenario.specs import MAX_STATE, Id, LinkSpec, Quadruple, Strict, Triple, refuse_duplicates
from platoon.vehicles import trirotor


class UavSpec(Strict):
    """Table 5.2's parameters, overridable."""

    mass: float = Field(trirotor.MASS, gt=0, description="[kg]")
    arm: float = Field(trirotor.ARM, gt=0, description="[m]")
    k_f: float = Field(trirotor.K_F, gt=0, description="[kg m / rad^2]")
    k_d: float = Field(trirotor.K_D, gt=0, description="[kg m^2 / rad^2]")
    inertia: Quadruple = Field(
        (trirotor.I_XX, trirotor.I_YY, trirotor.I_ZZ, trirotor.I_YZ), description="[I_xx, I_yy, I_zz, I_yz] [kg m^2]"
    )
    max_rpm: float | None = Field(trirotor.MAX_RPM, gt=0, description="motor speed limit [rpm]; none: unlimited")
    servo_delay: float = Field(trirotor.SERVO_DELAY, ge=0, description="servo response delay [s]")


# A relative error r sets a true parameter to (1 + r) times the model's: (-50 %, +100 %) keeps every
# parameter positive and bounds what a typo can ask for.
REL_LOW, REL_HIGH = -0.5, 1.0
PARAMETERS = ("mass", "inertia", "arm", "k_f", "k_d", "servo_delay")


def _relative() -> Any:
    return Field(0.0, gt=REL_LOW, lt=REL_HIGH, description="relative error")


class PlantRelativeSpec(Strict):
    """Relative errors of the true UAVs against the model ``uav``: true = (1 + r) model."""

    mass: float = _relative()
    inertia: float | Triple = Field(
        0.0, description="one scale of the inertia matrix, or [xx, yy, zz] per axis (I_yz by sqrt(r_yy r_zz))"
    )
    arm: float = _relative()
    k_f: float = _relative()
    k_d: float = _relative()
    servo_delay: float = _relative()

    def inertia_axes(self) -> tuple[float, float, float]:
        return _axes(self.inertia)


class PlantUavValuesSpec(Strict):
    """One UAV's absolute true parameters, in place of the swarm's ``plant.values`` (none: the swarm's)."""

    mass: float | None = Field(None, gt=0, description="[kg]")
    inertia: Quadruple | None = Field(None, description="[I_xx, I_yy, I_zz, I_yz] [kg m^2]")
    arm: float | None = Field(None, gt=0, description="[m]")
    k_f: float | None = Field(None, gt=0, description="[kg m / rad^2]")
    k_d: float | None = Field(None, gt=0, description="[kg m^2 / rad^2]")


class PlantValuesSpec(PlantUavValuesSpec):
    """Absolute true parameters, in place of the model's (none: the model's, times the relative error)."""

    servo_delay: float | None = Field(None, ge=0, description="[s]")


PER_UAV = ("mass", "inertia", "arm", "k_f", "k_d")  # the servo delay is one per swarm: one command queue


class PlantUavRelativeSpec(Strict):
    """One UAV's relative errors, added to the swarm's ``plant.relative`` (none: nothing added)."""

    mass: float | None = None
    inertia: float | Triple | None = Field(None, description="one scale, or [xx, yy, zz]")
    arm: float | None = None
    k_f: float | None = None
    k_d: float | None = None


class PlantUavSpec(Strict):
    """One UAV apart from the rest of the swarm: its own values, its own relative errors."""

    values: PlantUavValuesSpec = PlantUavValuesSpec()
    relative: PlantUavRelativeSpec = PlantUavRelativeSpec()


def _axes(r: float | tuple[float, float, float] | None) -> tuple[float, float, float]:
    if r is None:
        return (0.0, 0.0, 0.0)
    return (float(r),) * 3 if isinstance(r, float | int) else tuple(r)


class PlantSpreadSpec(Strict):
    """Per-UAV relative errors drawn from a seed, added to ``relative``.

    ``uniform`` draws in +-``std`` sqrt(3) (that standard deviation), ``normal``
    draws N(0, std^2) clipped at 3 std; each UAV and each parameter draws independently.
    """

    std: float = Field(gt=0, description="standard deviation of the relative error")
    distribution: Literal["uniform", "normal"] = "uniform"
    parameters: list[Literal["mass", "inertia", "arm", "k_f", "k_d"]] = Field(
        ["mass", "inertia"], min_length=1, description="the parameters drawn (the servo delay is one per swarm)"
    )
    seed: int = Field(0, ge=0)

    @property
    def bound(self) -> float:
        """The largest relative error a draw can add."""
        return self.std * (3.0**0.5 if self.distribution == "uniform" else 3.0)


class PlantSpec(Strict):
    """The true UAVs the simulation flies; the controller and the observer stay designed on ``uav``.

    Each true parameter is ``values`` (or the model's when not given) times
    ``1 + relative`` (+ a per-UAV draw of ``spread``). ``uavs`` sets one UAV apart:
    its ``values`` replace the swarm's, its ``relative`` errors add to the swarm's.
    The default is the model itself.
    """

    relative: PlantRelativeSpec = PlantRelativeSpec()
    values: PlantValuesSpec = PlantValuesSpec()
    spread: PlantSpreadSpec | None = None
    uavs: dict[Id, PlantUavSpec] = Field({}, description="per UAV id: its own values and relative errors")

    def relative_of(self, uav: str | None, name: str) -> tuple[float, ...]:
        """The relative errors of one parameter of one UAV (none: the swarm's) before the spread's draw.

        Three for the inertia, one otherwise.
        """
        own = self.uavs.get(uav) if uav is not None else None
        extra = None if own is None or name not in PER_UAV else getattr(own.relative, name)
        if name == "inertia":
            return tuple(a + b for a, b in zip(self.relative.inertia_axes(), _axes(extra), strict=True))
        return (getattr(self.relative, name) + (extra or 0.0),)

    def value_of(self, uav: str, name: str) -> Any:
        """One UAV's absolute value of a parameter: its own, else the swarm's, else None (the model's)."""
        own = self.uavs.get(uav)
        given = None if own is None or name not in PER_UAV else getattr(own.values, name)
        return getattr(self.values, name) if given is None else given

    def problems(self, uavs: list[str]) -> list[str]:
        out = [f"plant.uavs.{u}: no such UAV; UAVs: {uavs}" for u in self.uavs if u not in uavs]
        widen = self.spread.bound if self.spread is not None else 0.0
        owners = [u for u in self.uavs if u in uavs]
        for name in PARAMETERS:
            drawn = widen if self.spread is not None and name in self.spread.parameters else 0.0
            # The swarm's errors, then each UAV's that sets this parameter apart.
            checks = [("plant.relative", None)] + [
                (f"plant.uavs.{u}.relative", u)
                for u in owners
                if name in PER_UAV and getattr(self.uavs[u].relative, name) is not None
            ]
            for path, uav in checks:
                for r in self.relative_of(uav, name):
                    if r - drawn <= REL_LOW or r + drawn >= REL_HIGH:
                        what = f"{r:g}" + (f" +- {drawn:g} (spread)" if drawn else "")
                        out.append(f"{path}.{name}: {what} leaves ({REL_LOW:g}, {REL_HIGH:g})")
        inertias = [("plant.values.inertia", self.values.inertia)]
        inertias += [(f"plant.uavs.{u}.values.inertia", spec.values.inertia) for u, spec in self.uavs.items()]
        for path, inertia in inertias:
            if inertia is not None:
                ixx, iyy, izz, iyz = inertia
                if min(ixx, iyy, izz) <= 0 or iyz * iyz >= iyy * izz:
                    out.append(f"{path}: not positive definite")
        return out


class GustSpec(Strict):
    """First-order Gauss-Markov gusts (the Dryden spectrum's first-order form), one field over the swarm.

    Each earth axis: ``dw = -w dt / tau + intensity sqrt(2 / tau) dW``, stationary
    standard deviation ``intensity``, correlation time ``tau`` (Dryden: length scale / airspeed).
    """

    intensity: float = Field(gt=0, description="standard deviation per axis [m/s]")
    tau: float = Field(gt=0, description="correlation time [s]")
    seed: int = Field(0, ge=0)


# [(rad/s^2)^2 / s, (m/s^2)^2 / s]: roll, pitch, yaw, x, y, z. The slowest observer pole is -0.87 (about
# 1.2 s). z is ten times faster: thrust meets a vertical force error directly, so a payload step is met
# sooner (re-settled 28 s after it, not 38 s), while a faster x-y estimate acts through the tilt and
# tips a 10 % lighter or less inert plant over (x-y at 3 did; measured on the built-in).
DOB_Q = [1.0, 1.0, 1.0, 1.0, 1.0, 10.0]
DEFAULT_DRAG = 0.1  # [N s/m] rotor drag of a 0.5 kg multirotor, linear in airspeed


class WindSpec(Strict):
    """Wind in earth axes, acting through a linear drag on the air-relative velocity: ``f = -drag (v - w)``."""

    mean: Triple = Field((0.0, 0.0, 0.0), description="[m/s] in earth axes")
    gust: GustSpec | None = None
    drag: float | None = Field(
        None, ge=0, description=f"[N s/m]; none: {DEFAULT_DRAG} when a wind blows, no drag in still air (the thesis)"
    )

    @property
    def blows(self) -> bool:
        return any(self.mean) or self.gust is not None

    @property
    def coefficient(self) -> float:
        """The drag in force: the thesis's model has none, so still air with no drag given keeps it."""
        if self.drag is not None:
            return self.drag
        return DEFAULT_DRAG if self.blows else 0.0


class PayloadSpec(Strict):
    """A mass picked up by every UAV at its centre of gravity (the inertia stays) at time ``t``."""

    t: float = Field(ge=0, description="[s]")
    mass: float = Field(gt=0, description="[kg] added to each UAV")


class DisturbanceSpec(Strict):
    wind: WindSpec = WindSpec()
    payload: PayloadSpec | None = None

    @property
    def active(self) -> bool:
        return self.wind.coefficient > 0 or self.payload is not None


class DisturbanceObserverSpec(Strict):
    """Our extension (not the thesis): each observer also estimates a constant disturbance, cancelled.

    The disturbance is one of the outputs' accelerations [roll, pitch, yaw in rad/s^2;
    x, y, z in m/s^2]; ``Q`` is the intensity of its random walk in the observer's ARE
    (5.78): larger, a faster estimate, and a harder answer to the start's observer error
    (10 on every axis tips the built-in over within 4 s).
    """

    Q: list[float] = Field(DOB_Q, description="6 diagonal entries")


class SwarmDesignSpec(Strict):
    """Weights of the AREs (5.68) and (5.78), as diagonals, and the coupling gain."""

    Q: list[float] = Field(description="12 diagonal entries")
    R: list[float] = Field(description="6 diagonal entries")
    Q_obs: list[float] = Field(description="process-noise intensity, 12 diagonal entries")
    R_obs: list[float] = Field(description="measurement-noise intensity, 6 diagonal entries")
    c: float | None = Field(None, gt=0, description="coupling gain; none: the bound of (5.70)")
    disturbance_observer: DisturbanceObserverSpec | None = Field(
        None, description="none: the thesis's observer; else ours, estimating and cancelling an input disturbance"
    )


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
    plant: PlantSpec = PlantSpec()
    disturbance: DisturbanceSpec = DisturbanceSpec()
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
    divergence_threshold: float = Field(
        100.0, gt=0, description="a UAV's formation position error above this ends the run as diverged [m]"
    )

    @property
    def plant_servo_delay(self) -> float:
        """The servo delay the simulation applies [s]."""
        base = self.plant.values.servo_delay
        return (self.uav.servo_delay if base is None else base) * (1.0 + self.plant.relative.servo_delay)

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
        dob = self.design.disturbance_observer
        if dob is not None and (len(dob.Q) != 6 or min(dob.Q) <= 0):
            problems.append("design.disturbance_observer.Q: needs 6 positive entries")
        problems += self.plant.problems(self.uavs)
        if len(self.leader_state) != 12:
            problems.append("leader_state: needs 12 entries")
        far = [k for k, x in enumerate(self.leader_state) if abs(x) > MAX_STATE]
        if far:
            problems.append(
                f"leader_state.{far[0]}: {self.leader_state[far[0]]:g} is beyond +-{MAX_STATE:g}, far past "
                "any flight (at 1e15 m a float no longer resolves the formation's centimetres)"
            )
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
        delay = self.plant_servo_delay
        ratio = delay / self.step
        if not problems and (delay > self.duration or abs(ratio - round(ratio)) > 1e-9):
            problems.append(f"plant: the true servo delay {delay:g} s must be a multiple of step within the duration")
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
