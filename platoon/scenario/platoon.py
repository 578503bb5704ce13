"""Pydantic schema of a platoon scenario (Chapter 6).

Units are SI and named in each field's description. A scenario is data:
shapes, topologies and control laws are chosen by name from registries,
nothing in it is executed. ``model_dump()`` of a validated scenario is its
*resolved* form, every default filled in. Validation checks the structure
(ids, links, events, spacing, signals); the communication timeline, its
random failures, the fleet and the gains are assembled once per run by
:func:`platoon.apps.platoon.assembly.assemble`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, SerializeAsAny, ValidationError, WrapValidator, field_validator, model_validator

from platoon.controllers import CONTROLLERS, DEFAULT_LAW
from platoon.controllers.contract import ControllerParams
from platoon.controllers.spacing import SPACING_POLICIES
from platoon.core.graph import CommGraph, GraphError, GraphEvent, check_events
from platoon.core.integrate import METHODS
from platoon.scenario.base import ScenarioBase, field_error
from platoon.scenario.kinds import Budget, BudgetFields, raw_budget, raw_count, raw_number
from platoon.scenario.specs import Id, LinkSpec, PiecewiseConstantSpec, SignalSpec, Strict, one_of, refuse_duplicates
from platoon.scenario.topologies import TOPOLOGIES
from platoon.vehicles.classes import VEHICLE_CLASSES
from platoon.vehicles.longitudinal import AIR_DENSITY, DRAG_COEFFICIENT, FRONTAL_AREA, MECHANICAL_DRAG


class VehicleSpec(Strict):
    """One vehicle of Eq. (6.1); the first vehicle of each platoon is its leader.

    Length and limits left out take the defaults of the vehicle's class
    (:data:`platoon.vehicles.classes.VEHICLE_CLASSES`, SUMO's defaults).
    """

    id: Id
    platoon: Id = Field("p0", description="the platoon this vehicle belongs to; its first vehicle leads it")
    lane: int | None = Field(None, ge=0, description="lane index; none: sumo.lane or highway.lane")
    vclass: str = Field("passenger", description="SUMO's vehicle class (passenger, truck, bus, ...)")
    emission_class: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9]+/[A-Za-z0-9_.+<>=-]+$",
        description="SUMO's emission class, e.g. HBEFA4/PC_petrol_Euro-4; none: SUMO's default for the class",
    )
    # Below a kilogram the drag Eq. (6.2) cancels is many times the vehicle's weight, and the jerk taken back
    # from the force rounds to nonsense (7.6e286 m/s^3 at 1e-300 kg); 1e7 kg is a long freight train.
    mass: float = Field(ge=1.0, le=1e7, description="m_i [kg]")
    tau: float = Field(gt=0, description="engine time constant tau_i [s]")
    length: float | None = Field(None, gt=0, description="bumper-to-bumper length [m]; none: the class's")
    air_density: float = Field(AIR_DENSITY, gt=0, description="sigma [kg/m^3]")
    frontal_area: float = Field(FRONTAL_AREA, gt=0, description="phi_i [m^2]")
    drag_coefficient: float = Field(DRAG_COEFFICIENT, ge=0, description="c_di [-]")
    mechanical_drag: float = Field(MECHANICAL_DRAG, ge=0, description="d_mi [N]")
    force_min: float | None = Field(None, description="lower limit of the engine input b_i [N]; none if unset")
    force_max: float | None = Field(None, description="upper limit of the engine input b_i [N]; none if unset")
    max_accel: float | None = Field(None, gt=0, description="largest acceleration [m/s^2]; none: the class's")
    comfort_decel: float | None = Field(None, gt=0, description="comfortable deceleration [m/s^2]; none: the class's")
    max_brake: float | None = Field(None, gt=0, description="largest deceleration [m/s^2]; none: the class's")
    max_jerk: float | None = Field(None, gt=0, description="largest |da/dt| [m/s^3]; none: the class's")
    standstill_gap: float | None = Field(
        None, ge=0, description="s0_i, standstill bumper gap [m] (spacing policy 'vehicle'); none: spacing.standstill"
    )
    time_headway: float | None = Field(
        None, ge=0, description="h_i [s] (spacing policy 'vehicle'); none: spacing.headway"
    )

    @field_validator("vclass")
    @classmethod
    def _known_class(cls, v: str) -> str:
        return one_of(v, sorted(VEHICLE_CLASSES), "vehicle class")

    @model_validator(mode="after")
    def _class_defaults(self) -> VehicleSpec:
        if self.force_min is not None and self.force_max is not None and self.force_min >= self.force_max:
            raise ValueError(f"force_min ({self.force_min} N) must be below force_max ({self.force_max} N)")
        defaults = VEHICLE_CLASSES[self.vclass]
        for name in ("length", "max_accel", "comfort_decel", "max_brake", "max_jerk"):
            if getattr(self, name) is None:
                setattr(self, name, getattr(defaults, name))
        return self


# Far beyond any road, and where a float still resolves 0.2 um: at 1e17 m the gaps themselves round away, and
# a platoon placed at its desired gaps reads as collided.
MAX_POSITION_M = 1e9
MAX_SPEED_MPS = 1e3  # [m/s] Mach 3: no road vehicle; a speed above it is a typo (or km/h)
MAX_ACCELERATION_MPS2 = 1e3  # [m/s^2] a hundred g
MAX_GAP_M = 1e5  # [m] a spacing of 100 km: a platoon no more, and its positions would leave MAX_POSITION_M


class StateSpec(Strict):
    """Longitudinal state of one vehicle."""

    position: float = Field(ge=-MAX_POSITION_M, le=MAX_POSITION_M, description="p [m] along the road")
    speed: float = Field(ge=0, le=MAX_SPEED_MPS, description="v [m/s]")
    acceleration: float = Field(0.0, ge=-MAX_ACCELERATION_MPS2, le=MAX_ACCELERATION_MPS2, description="a [m/s^2]")


class InitialSpec(Strict):
    """Initial states. ``followers: desired`` puts each follower at its desired place at its leader's speed."""

    leader: StateSpec = StateSpec(position=200.0, speed=8.0)
    leaders: dict[Id, StateSpec] = Field(
        default_factory=dict, description="other platoons' leaders by platoon name; default: as 'leader'"
    )
    followers: Literal["desired"] | list[StateSpec] = "desired"
    xi: float = Field(0.0, description="initial coupling weight xi_i(0) [-] of Eq. (6.6)")


class SpacingSpec(Strict):
    """Spacing policy: ``constant`` (the thesis, d_r front to front), ``headway`` (d_r + h v), or
    ``vehicle`` (each follower's own bumper gap s0_i + h_i v_i behind whatever vehicle is ahead)."""

    policy: str = Field("constant", description="constant | headway | vehicle")
    d_r: float | None = Field(
        None, gt=0, le=MAX_GAP_M, description="front-to-front distance at standstill [m] (constant, headway)"
    )
    headway: float = Field(0.0, ge=0, description="time headway h [s] (headway; vehicle: each h_i left out)")
    standstill: float = Field(
        2.0, gt=0, le=MAX_GAP_M, description="bumper gap at standstill [m] (vehicle: each s0_i left out)"
    )
    min_gap: float = Field(0.5, ge=0, description="smallest allowed bumper-to-bumper gap [m]")

    @field_validator("policy")
    @classmethod
    def _known_policy(cls, v: str) -> str:
        return one_of(v, sorted(SPACING_POLICIES), "spacing policy")

    @model_validator(mode="after")
    def _fields_of_the_policy(self) -> SpacingSpec:
        if self.policy in ("constant", "headway") and self.d_r is None:
            raise ValueError(f"policy {self.policy!r} needs d_r")
        if self.policy == "headway" and self.headway <= 0:
            raise ValueError("policy 'headway' needs headway > 0 s")
        if self.policy == "constant" and self.headway != 0:
            raise ValueError("headway is only used with policies 'headway' and 'vehicle'")
        if self.policy == "vehicle" and self.d_r is not None:
            raise ValueError("d_r is not used by policy 'vehicle': each follower keeps its own bumper gap")
        return self


class LinkEventSpec(Strict):
    """Links failing or coming back at time t."""

    t: float = Field(ge=0, description="event time [s]")
    kind: Literal["fail", "restore"]
    links: list[LinkSpec] = Field(min_length=1)


MAX_RANDOM_COUNT = 10_000  # [links] far above any platoon the service admits; keeps a draw's size bounded


class RandomFailuresSpec(Strict):
    """Links failing at random; the draws come from ``seed`` alone.

    Two modes, exactly one of ``rate`` or ``count``:

    - ``rate``: each candidate link fails as a Poisson process of ``rate``
      [1/s] and comes back after an exponentially distributed outage of mean
      ``mean_outage`` [s] (required), over and over until the end of the run.
    - ``count``: exactly ``count`` distinct candidate links, drawn without
      replacement, each fail once at a time drawn uniformly in ``window``
      [s]; with ``mean_outage`` [s] each comes back after an exponential
      outage of that mean (if before the end of the run), without it they
      stay down.

    The candidate links are ``links``, else every link at t = 0 that no
    explicit event names (:meth:`PlatoonScenario.random_failure_candidates`).
    """

    rate: float | None = Field(None, gt=0, description="failures per link per second [1/s]; none: count mode")
    count: int | None = Field(
        None,
        ge=0,
        le=MAX_RANDOM_COUNT,
        description="links that fail exactly once, drawn without replacement from the candidates; none: rate mode",
    )
    mean_outage: float | None = Field(
        None,
        gt=0,
        description="mean time a failed link stays down [s]; required with rate; none with count: they stay down",
    )
    window: list[Annotated[float, Field(ge=0)]] | None = Field(
        None,
        min_length=2,
        max_length=2,
        description="[t_from, t_to], the span the count mode's failure times are drawn from uniformly [s]; "
        "none: [0, duration]",
    )
    seed: int = Field(0, ge=0)
    links: list[LinkSpec] | None = Field(
        None, description="the links that may fail; none: every link at t = 0 that no explicit event names"
    )

    @field_validator("window")
    @classmethod
    def _ordered_window(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and v[0] > v[1]:
            raise ValueError(f"t_from ({v[0]:g} s) must not be after t_to ({v[1]:g} s)")
        return v

    @model_validator(mode="after")
    def _one_mode(self) -> RandomFailuresSpec:
        if (self.rate is None) == (self.count is None):
            raise ValueError("give exactly one of 'rate' (Poisson failures) or 'count' (exactly count links fail)")
        if self.rate is not None and self.mean_outage is None:
            raise ValueError("'rate' needs 'mean_outage': a Poisson failure must come back to fail again")
        if self.rate is not None and self.window is not None:
            raise ValueError("'window' is only used with 'count'")
        return self


class TopologySpec(Strict):
    """Communication graph: a named preset or explicit links, plus a timeline of events."""

    preset: str | None = Field(None, description="pf | tpf | bd | plf")
    links: list[LinkSpec] = Field(default_factory=list)
    events: list[LinkEventSpec] = Field(default_factory=list)
    random_failures: RandomFailuresSpec | None = None

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, v: str | None) -> str | None:
        return None if v is None else one_of(v, sorted(TOPOLOGIES), "topology preset")

    @model_validator(mode="after")
    def _one_source(self) -> TopologySpec:
        if (self.preset is None) == (not self.links):
            raise ValueError("give exactly one of 'preset' or 'links'")
        return self


def _controller_params(value: Any, handler: Any) -> ControllerParams:
    """The ``controller`` section, validated by the parameter model of its ``law``."""
    if isinstance(value, ControllerParams):
        return value
    if not isinstance(value, Mapping):
        return handler(value)  # pydantic's own message for a section that is not a mapping
    law = value.get("law", DEFAULT_LAW)
    if not isinstance(law, str) or law not in CONTROLLERS:
        reason = f"unknown control law {law!r}; known: {CONTROLLERS.names()}"
        raise ValidationError.from_exception_data("controller", [field_error("law", reason, law)])
    return CONTROLLERS[law].params.get().model_validate(value)


def _default_controller() -> ControllerParams:
    return CONTROLLERS[DEFAULT_LAW].params.get()()


class IntegratorSpec(Strict):
    """How the vehicles' models are integrated (the ode backend's run, the SUMO bridge's on-board loops)."""

    method: str = Field(
        "rk4",
        description="rk4, etdrk4 (exponential: exact on the linear closed loop, Theorem 6.3.1's law only) or, on the "
        "ode backend, a scipy solve_ivp method (RK45, LSODA, ...)",
    )
    step: float = Field(0.002, gt=0, description="fixed step for rk4 and etdrk4 [s]")
    fallback_step: float = Field(
        0.002,
        gt=0,
        description="etdrk4: the RK4 step that takes again a step in which a command or force limit binds [s]",
    )
    record_interval: float = Field(0.01, gt=0, description="time between recorded samples [s]")
    rtol: float = Field(1e-8, gt=0, description="relative tolerance of adaptive methods")
    atol: float = Field(1e-10, gt=0, description="absolute tolerance of adaptive methods")
    kernel: Literal["compiled", "numpy"] = Field(
        "compiled",
        description="evaluate the vehicles' right-hand side and RK4 with the compiled kernel where the control "
        "law provides one (agrees with numpy to rounding), or always with numpy",
    )

    @field_validator("method")
    @classmethod
    def _known_method(cls, v: str) -> str:
        return one_of(v, list(METHODS), "method")


SAFETY_CONDITIONS: dict[str, str] = {
    "collision": "a follower's bumper-to-bumper gap reached zero, or SUMO reported a collision",
    "mismatch": "SUMO put a member elsewhere than its model, or the radar's gap disagrees with the model's",
    "emergency_braking": "SUMO reported an emergency braking of a member",
    "time_gap": "a follower's time gap fell below metrics.min_time_gap",
    "ttc": "a follower's time to collision fell below metrics.min_ttc",
    "accel": "an acceleration beyond the vehicle's limits",
    "jerk": "a jerk beyond the vehicle's limit",
    "overspeed": "a member above the road's speed limit by more than metrics.overspeed_margin",
    "reversing": "a member's speed below zero: a road vehicle in a platoon stops, it does not back up",
}
"""Every condition a run is checked for (:mod:`platoon.apps.platoon.safety`), and what it means."""

ALWAYS_FAIL = ("collision", "mismatch", "reversing")
"""Conditions that end a run ``unsafe`` whatever else ``metrics.fail_on`` names: a run that collided or left
its model (SUMO's, or the longitudinal model's, which does not stop at zero speed as a vehicle does) never
succeeds."""


class MetricsSpec(Strict):
    """Thresholds of the run's metrics, and which safety conditions end a run ``unsafe``."""

    settle_tol: float = Field(0.001, gt=0, description="settling band of the spacing errors [m]")
    divergence_threshold: float = Field(
        100.0, gt=0, description="a cooperative follower's spacing error above this ends the run as diverged [m]"
    )
    fail_on: list[str] = Field(
        default_factory=lambda: list(ALWAYS_FAIL),
        description=f"conditions that end the run unsafe: {', '.join(SAFETY_CONDITIONS)}; "
        f"{', '.join(ALWAYS_FAIL)} always do",
    )
    min_time_gap: float = Field(0.5, gt=0, description="time gap below which a follower counts as too close [s]")
    min_ttc: float = Field(1.5, gt=0, description="time to collision below which a follower counts as critical [s]")
    mismatch_tol: float = Field(
        0.001, gt=0, description="largest SUMO-to-model distance of a member, and radar-to-model gap difference [m]"
    )
    overspeed_margin: float = Field(0.5, ge=0, description="speed above the road's limit that counts as over it [m/s]")

    @field_validator("fail_on")
    @classmethod
    def _known_conditions(cls, v: list[str]) -> list[str]:
        unknown = [c for c in v if c not in SAFETY_CONDITIONS]
        if unknown:
            raise ValueError(f"unknown conditions {unknown}; known: {list(SAFETY_CONDITIONS)}")
        return [c for c in SAFETY_CONDITIONS if c in {*v, *ALWAYS_FAIL}]


class LossSpec(Strict):
    """Packet loss per link: none, Bernoulli, or a Gilbert-Elliott two-state chain."""

    model: Literal["none", "bernoulli", "gilbert_elliott"] = "none"
    p: float = Field(0.0, ge=0, le=1, description="bernoulli: probability that a packet is lost")
    p_good_to_bad: float = Field(0.05, ge=0, le=1, description="gilbert_elliott: per packet [-]")
    p_bad_to_good: float = Field(0.5, ge=0, le=1, description="gilbert_elliott: per packet [-]")
    loss_good: float = Field(0.0, ge=0, le=1, description="gilbert_elliott: loss probability in the good state")
    loss_bad: float = Field(1.0, ge=0, le=1, description="gilbert_elliott: loss probability in the bad state")


class CommunicationSpec(Strict):
    """What a follower knows of its neighbours.

    ``ideal``: their exact current states at the on-board rate (the thesis).
    ``v2v``: beacons every ``beacon_period`` arriving ``delay`` later, lost per
    ``loss``; the receiver holds the last packet and, with ``extrapolate``,
    moves it forward by its age with the sender's speed and acceleration.
    """

    mode: Literal["ideal", "v2v"] = "ideal"
    beacon_period: float = Field(0.1, gt=0, description="[s]")
    delay: float = Field(0.0, ge=0, description="transmission delay [s]")
    loss: LossSpec = LossSpec()
    extrapolate: bool = True
    seed: int = Field(7, ge=0, description="seed of the packet-loss draws")


class FallbackSpec(Strict):
    """Local constant-time-headway ACC for a follower that cannot run the cooperative law, and how it
    hands over (:mod:`platoon.controllers.acc`, :mod:`platoon.backends.sumo.bridge`).

    ``u = k_gap (s - s*) + k_speed (v_ahead - v - ds*/dt)`` on its own radar gap s
    and speed v, clipped to ``[-max_brake, max_accel]``. On falling back the
    desired gap s* opens from the gap it had at ``open_rate`` towards
    ``standstill + h_i v``, with h_i the larger of ``headway`` and the smallest
    headway that keeps a string of such vehicles stable for its engine lag.
    When a path to its leader comes back it closes towards its formation gap
    at ``close_rate``, slowing down exponentially over its last
    ``close_rate * close_time`` metres, and rejoins the cooperative law once its spacing error
    is within ``join_error``, its speed within ``join_speed`` of the vehicle
    ahead and the control law would ask no more than ``join_accel`` of change
    of its acceleration. Followers that open or close at once share the
    rates, so that the last of them changes speed by ``open_rate``
    (``close_rate``) at most. Each switch blends the command from the
    vehicle's current acceleration over ``blend_time``.
    """

    headway: float = Field(1.2, gt=0, description="smallest time headway h [s]; raised per vehicle if unstable")
    standstill: float = Field(2.0, gt=0, description="gap at standstill [m]")
    k_gap: float = Field(0.2, gt=0, description="[1/s^2]")
    k_speed: float = Field(0.8, gt=0, description="[1/s]")
    max_accel: float = Field(2.0, gt=0, description="[m/s^2]")
    max_brake: float = Field(6.0, gt=0, description="[m/s^2]")
    open_rate: float = Field(2.0, gt=0, description="rate at which the desired gap opens on falling back [m/s]")
    close_rate: float = Field(1.0, gt=0, description="rate at which it closes towards the formation gap [m/s]")
    close_time: float = Field(
        5.0, gt=0, description="time constant of the last part of the closing, within close_rate * close_time [s]"
    )
    blend_time: float = Field(1.0, ge=0, description="time over which each switch blends the command [s]")
    join_error: float = Field(0.5, gt=0, description="largest |spacing error| at which a follower rejoins [m]")
    join_speed: float = Field(0.5, gt=0, description="largest |v - v_ahead| at which a follower rejoins [m/s]")
    join_accel: float = Field(
        0.5, gt=0, description="largest change of command the control law may ask at the rejoin [m/s^2]"
    )


MAX_COMPARED = 20  # [-] laws one comparison may run: each is a whole run


class PlatoonScenario(ScenarioBase):
    """One run of one or more heterogeneous platoons (Chapter 6)."""

    kind: Literal["platoon"] = "platoon"
    vehicles: list[VehicleSpec] = Field(min_length=2, max_length=100_000)
    initial: InitialSpec = InitialSpec()
    leader_input: SignalSpec = Field(
        default_factory=lambda: PiecewiseConstantSpec(times=[], values=[0.0]),
        description="w_0(t), the leader's commanded acceleration [m/s^2], Eq. (6.20)",
    )
    spacing: SpacingSpec
    topology: TopologySpec
    controller: Annotated[SerializeAsAny[ControllerParams], WrapValidator(_controller_params)] = Field(
        default_factory=_default_controller,
        description=f"the control law (``law``, a registered controller; default {DEFAULT_LAW}) and its parameters",
    )
    compare: list[Annotated[SerializeAsAny[ControllerParams], WrapValidator(_controller_params)]] = Field(
        default_factory=list,
        max_length=MAX_COMPARED,
        description="control laws to run side by side instead of ``controller``: one sub-run each over the same "
        "vehicles, disturbance, graph events and seeds (:mod:`platoon.apps.platoon.compare`)",
    )
    integrator: IntegratorSpec = IntegratorSpec()
    metrics: MetricsSpec = MetricsSpec()
    communication: CommunicationSpec = CommunicationSpec()
    fallback: FallbackSpec = FallbackSpec()

    def variants(self) -> list[tuple[str, PlatoonScenario]]:
        """``(field, scenario)`` of each compared law: this scenario with that ``controller`` and no ``compare``."""
        return [
            (f"compare.{k}", self.model_copy(update={"controller": law, "compare": []}))
            for k, law in enumerate(self.compare)
        ]

    @property
    def ids(self) -> list[str]:
        return [v.id for v in self.vehicles]

    @property
    def leader(self) -> str:
        """The first platoon's leader."""
        return self.vehicles[0].id

    @property
    def platoons(self) -> dict[str, list[str]]:
        """Vehicle ids of each platoon in order, leader first; platoons in order of appearance."""
        out: dict[str, list[str]] = {}
        for v in self.vehicles:
            out.setdefault(v.platoon, []).append(v.id)
        return out

    @property
    def leaders(self) -> list[str]:
        """Every platoon's leader."""
        return [members[0] for members in self.platoons.values()]

    def links(self) -> list[LinkSpec]:
        """The links at t = 0, presets expanded within each platoon."""
        if self.topology.preset is not None:
            build = TOPOLOGIES[self.topology.preset]
            return [LinkSpec(sender=s, receiver=r) for members in self.platoons.values() for s, r in build(members)]
        return list(self.topology.links)

    def initial_graph(self) -> CommGraph:
        """The communication graph at t = 0."""
        return CommGraph(tuple(self.ids), {(lk.sender, lk.receiver): lk.weight for lk in self.links()})

    def random_failure_candidates(self, graph: CommGraph | None = None) -> list[tuple[str, str]]:
        """The links ``topology.random_failures`` may fail, as ``(sender, receiver)``.

        Parameters
        ----------
        graph
            The graph at t = 0, where the caller has it already; none: :meth:`initial_graph`.

        Returns
        -------
        list of tuple of str
            ``random_failures.links`` in their order where given, else every link at
            t = 0 that no explicit event names, sorted (so the seeded draws do not
            depend on the order a preset builds its links in).
        """
        failing = self.topology.random_failures
        if failing is not None and failing.links is not None:
            return [(lk.sender, lk.receiver) for lk in failing.links]
        named = {(lk.sender, lk.receiver) for ev in self.topology.events for lk in ev.links}
        graph = self.initial_graph() if graph is None else graph
        return sorted(e for e in graph.weights if e not in named)

    def explicit_events(self) -> list[GraphEvent]:
        """The events the file lists (random failures are drawn when the run is assembled)."""
        return [
            GraphEvent(ev.t, ev.kind, tuple((lk.sender, lk.receiver) for lk in ev.links)) for ev in self.topology.events
        ]

    @model_validator(mode="after")
    def _consistent(self) -> PlatoonScenario:
        problems: list[str] = []
        ids = self.ids
        refuse_duplicates("vehicles", ids)
        known = set(ids)
        platoon_of = {v.id: v.platoon for v in self.vehicles}
        leaders = set(self.leaders)
        for name, members in self.platoons.items():
            if len(members) < 2:
                problems.append(f"vehicles: platoon {name!r} has no follower")
        for k, lk in enumerate(self.topology.links):
            for end, name in (("from", lk.sender), ("to", lk.receiver)):
                if name not in known:
                    problems.append(f"topology.links.{k}.{end}: unknown vehicle {name!r}")
            if lk.receiver in leaders:
                problems.append(f"topology.links.{k}.to: the leader {lk.receiver!r} receives nothing")
            elif {lk.sender, lk.receiver} <= known and platoon_of[lk.sender] != platoon_of[lk.receiver]:
                problems.append(f"topology.links.{k}: {lk.sender!r} and {lk.receiver!r} are in different platoons")
        for name in self.initial.leaders:
            if name not in self.platoons:
                problems.append(f"initial.leaders.{name}: no platoon {name!r}")
        for k, ev in enumerate(self.topology.events):
            if ev.t > self.duration:
                problems.append(f"topology.events.{k}.t: {ev.t:g} s is after the end of the run ({self.duration:g} s)")
            for j, lk in enumerate(ev.links):
                for end, name in (("from", lk.sender), ("to", lk.receiver)):
                    if name not in known:
                        problems.append(f"topology.events.{k}.links.{j}.{end}: unknown vehicle {name!r}")
        if problems:
            raise ValueError("\n".join(problems))
        graph = self.initial_graph()
        try:
            check_events(graph.weights, self.explicit_events())
        except GraphError as exc:
            raise ValueError(f"topology.events: {exc}") from None
        failing = self.topology.random_failures
        if failing is not None and failing.links is not None:
            named = {(lk.sender, lk.receiver) for ev in self.topology.events for lk in ev.links}
            seen: set[tuple[str, str]] = set()
            for k, lk in enumerate(failing.links):
                link = (lk.sender, lk.receiver)
                if link not in graph.weights:
                    problems.append(f"topology.random_failures.links.{k}: {lk.sender} -> {lk.receiver} is not a link")
                elif link in named:
                    problems.append(
                        f"topology.random_failures.links.{k}: {lk.sender} -> {lk.receiver} has explicit events; "
                        "a link fails either at random or on schedule"
                    )
                elif link in seen and failing.count is not None:
                    # Drawn without replacement, a link listed twice could be drawn twice and fail while down.
                    problems.append(
                        f"topology.random_failures.links.{k}: {lk.sender} -> {lk.receiver} is listed twice; "
                        "count draws distinct links"
                    )
                seen.add(link)
            if problems:
                raise ValueError("\n".join(problems))
        if failing is not None and failing.count is not None:
            candidates = len(self.random_failure_candidates(graph))
            if failing.count > candidates:
                problems.append(
                    f"topology.random_failures.count: {failing.count} links to fail, but only {candidates} "
                    "candidate links (random_failures.links, else the links at t = 0 no explicit event names)"
                )
            if failing.window is not None and failing.window[1] > self.duration:
                problems.append(
                    f"topology.random_failures.window: ends at {failing.window[1]:g} s, after the end of the run "
                    f"({self.duration:g} s)"
                )
            if problems:
                raise ValueError("\n".join(problems))
        lost = graph.unreachable_from(self.leaders)
        if lost and len(leaders) == 1:
            raise ValueError(
                f"topology: no spanning tree rooted at the leader {self.leader!r} at t = 0; "
                f"no path from the leader to {lost}"
            )
        if lost:
            raise ValueError(f"topology: no path from their platoon's leader to {lost} at t = 0")
        n_followers = len(ids) - len(leaders)
        if isinstance(self.initial.followers, list) and len(self.initial.followers) != n_followers:
            raise ValueError(
                f"initial.followers: {len(self.initial.followers)} states given for {n_followers} followers"
            )
        sp = self.spacing
        if sp.d_r is not None:
            followed = {vid for members in self.platoons.values() for vid in members[:-1]}
            longest = max(v.length for v in self.vehicles if v.id in followed)
            gap = sp.d_r - longest
            if gap < sp.min_gap:
                raise ValueError(
                    f"spacing.d_r: {sp.d_r:g} m leaves a bumper-to-bumper gap of {gap:g} m behind a "
                    f"{longest:g} m vehicle, below spacing.min_gap = {sp.min_gap:g} m"
                )
        else:
            for k, v in enumerate(self.vehicles):
                s0 = sp.standstill if v.standstill_gap is None else v.standstill_gap
                if v.id not in leaders and s0 < sp.min_gap:
                    raise ValueError(
                        f"vehicles.{k}.standstill_gap: {s0:g} m is below spacing.min_gap = {sp.min_gap:g} m"
                    )
        if self.integrator.method in ("rk4", "etdrk4") and self.integrator.step > self.duration:
            raise ValueError(f"integrator.step: {self.integrator.step:g} s exceeds the duration")
        comm = self.communication
        if comm.mode == "v2v" and comm.beacon_period < self.integrator.step:
            # Every beacon stops the on-board integration: beacons finer than its step would
            # multiply the steps the budget counts.
            raise ValueError(
                f"communication.beacon_period: {comm.beacon_period:g} s is below integrator.step "
                f"({self.integrator.step:g} s)"
            )
        if comm.mode == "v2v" and comm.delay >= self.duration:
            raise ValueError(
                f"communication.delay: {comm.delay:g} s is not shorter than the run ({self.duration:g} s): "
                "no packet would arrive"
            )
        if self.integrator.record_interval > self.duration:
            raise ValueError(f"integrator.record_interval: {self.integrator.record_interval:g} s exceeds the duration")
        return self


BUDGET_FIELDS = BudgetFields(
    agents="vehicles",
    step="integrator.step",
    record_interval="integrator.record_interval",
    step_default=IntegratorSpec.model_fields["step"].default,
    record_default=IntegratorSpec.model_fields["record_interval"].default,
    events="topology.random_failures",
)


FALLBACK_BUDGET_FIELDS = dataclasses.replace(
    BUDGET_FIELDS, step="integrator.fallback_step", step_default=IntegratorSpec.model_fields["fallback_step"].default
)


def budget_step(method: object, step: float, fallback_step: float) -> tuple[float, BudgetFields]:
    """The step that bounds a run's work [s] and the fields a refusal names: ETDRK4 may take every step again
    with RK4 at ``fallback_step`` (a limit that binds throughout), so the finer of the two counts."""
    if method == "etdrk4" and fallback_step < step:
        return fallback_step, FALLBACK_BUDGET_FIELDS
    return step, BUDGET_FIELDS


def expected_failure_events(rate: float, mean_outage: float, duration: float, links: int) -> float:
    """Expected failures and restores of ``topology.random_failures`` over a run.

    Each link alternates between up (exponential, mean ``1 / rate`` [s]) and
    down (mean ``mean_outage`` [s]): two events per cycle, ``duration`` [s]
    over the mean cycle per link.
    """
    return 2.0 * links * duration / (1.0 / rate + mean_outage)


def budget(scenario: PlatoonScenario) -> Budget:
    """Vehicles, integration steps, recorded samples and graph events of a platoon run."""
    integ = scenario.integrator
    events = float(len(scenario.topology.events))
    failing = scenario.topology.random_failures
    if failing is not None and failing.count is not None:
        events += failing.count * (1 if failing.mean_outage is None else 2)
    elif failing is not None:
        links = len(scenario.random_failure_candidates())
        events += expected_failure_events(failing.rate, failing.mean_outage, scenario.duration, links)
    step, fields = budget_step(integ.method, integ.step, integ.fallback_step)
    return Budget.of(
        len(scenario.vehicles), scenario.duration, step, integ.record_interval, events=events, fields=fields
    )


def estimate(data: Mapping[str, Any]) -> Budget | None:
    """:func:`budget` read from a raw mapping before validation: linear, never raising, never below it.

    The links that may fail at random are those ``random_failures.links``
    lists, else every explicit link, else twice the vehicles (more than any
    built-in preset makes); ``random_failures.count`` counts a failure and a
    restore per link.
    """
    agents = raw_count(data, "vehicles")
    events = float(raw_count(data, "topology.events"))
    rate = raw_number(data, "topology.random_failures.rate")
    duration = raw_number(data, "duration")
    if rate is not None and duration is not None:
        links = raw_count(data, "topology.random_failures.links") or raw_count(data, "topology.links") or 2 * agents
        # An unusable mean outage counts as none: the most events the rate allows.
        outage = raw_number(data, "topology.random_failures.mean_outage", 0.0) or 0.0
        events += expected_failure_events(rate, outage, duration, links)
    # At most a failure and a restore per counted link; validation bounds the count itself.
    events += 2.0 * (raw_number(data, "topology.random_failures.count") or 0.0)
    integ = data.get("integrator")
    step, fields = budget_step(
        integ.get("method") if isinstance(integ, Mapping) else None,
        raw_number(data, "integrator.step", BUDGET_FIELDS.step_default) or BUDGET_FIELDS.step_default,
        raw_number(data, "integrator.fallback_step", FALLBACK_BUDGET_FIELDS.step_default)
        or FALLBACK_BUDGET_FIELDS.step_default,
    )
    return raw_budget(
        data,
        agents,
        step,
        raw_number(data, "integrator.record_interval", BUDGET_FIELDS.record_default),
        fields,
        events,
    )
