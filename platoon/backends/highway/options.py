"""The ``highway`` section of a platoon scenario, and the rules only the highway backend needs.

Importing this module imports neither highway-env nor pygame: validating a
scenario that names the backend stays cheap.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from platoon.backends import Problems
from platoon.controllers.native import SumoCarFollowingParams
from platoon.scenario.specs import IntPair, Line, Strict

LANE_WIDTH = 4.0  # [m] highway-env's StraightLane.DEFAULT_WIDTH, restated so that validation imports no highway-env


class TrafficOptions(Strict):
    """Background vehicles, highway-env's IDM car following with MOBIL lane changes, in the lanes no member drives.

    Give ``count`` or ``density``; they are spread along the road at t = 0 with
    seeded jitter, and may change into the platoon's lane where MOBIL finds room.
    """

    count: int | None = Field(None, ge=0, le=2_000, description="how many background vehicles")
    density: float | None = Field(None, gt=0, le=150, description="background vehicles per km and lane [veh/km/lane]")
    seed: int = Field(0, ge=0, description="seeds the placement, the speeds and highway-env's own draws")
    speed: float = Field(25.0, gt=0, le=40, description="their mean desired speed [m/s] (drawn within +-10 %)")

    @model_validator(mode="after")
    def _one_of(self) -> TrafficOptions:
        if (self.count is None) == (self.density is None):
            raise ValueError("give exactly one of count and density")
        return self


class CutInOptions(Strict):
    """A background vehicle that appears beside a gap of the platoon and changes lanes into it.

    At ``t`` a highway-env IDM vehicle is put in the lane next to the
    platoon's, beside the middle of the gap in front of ``ahead_of``, and
    steers into the platoon's lane with highway-env's steering controller; in
    the lane it follows the member ahead with IDM. The members' radar sees it
    once its centre is within a metre of the lane (highway-env's own margin).
    """

    t: float = Field(ge=0, description="when it appears and starts changing lanes [s]")
    ahead_of: Line = Field(description="the follower behind the gap it cuts into")
    side: Literal["left", "right"] = Field("left", description="the lane it comes from, seen in the driving direction")
    speed: float | None = Field(None, gt=0, le=40, description="its speed [m/s]; none: that follower's speed at t")


class AnimationOptions(Strict):
    """The run's animation from highway-env's renderer, drawn offscreen (no display needed)."""

    enabled: bool = Field(False, description="write animation.gif (and animation.mp4 where ffmpeg is found)")
    every: int = Field(2, ge=1, le=1000, description="a frame every k-th highway-env step")
    fps: float | None = Field(None, gt=0, le=60, description="frames per second; none: real time")
    size: IntPair = Field((600, 150), description="[px] width and height")
    scaling: float = Field(5.5, gt=0, le=50, description="[px/m]")
    mp4: bool = Field(True, description="also write animation.mp4 where an ffmpeg executable is found")

    @model_validator(mode="after")
    def _size(self) -> AnimationOptions:
        if not all(16 <= s <= 4096 for s in self.size):
            raise ValueError("size: width and height must lie in [16, 4096] px")
        return self


class HighwayOptions(Strict):
    """How the ``highway`` backend hosts the platoon on a highway-env road.

    The road is straight, or straight for its first half and an arc of
    ``curve_radius`` for its second. The members' longitudinal motion is the
    platoon's model (Eq. (6.1)-(6.2) under the scenario's law), integrated
    between highway-env's steps; highway-env's steering controller keeps them
    in their lanes.
    """

    lanes: int = Field(3, ge=1, le=12, description="number of lanes")
    lane: int = Field(0, ge=0, description="lane index of the platoon (0 is the rightmost)")
    length: float | None = Field(None, gt=0, le=1_000_000, description="road length [m]; none: long enough for the run")
    curve_radius: float | None = Field(
        None, gt=0, le=1_000_000, description="radius of the road's second half [m]; none: a straight road"
    )
    simulation_frequency: float = Field(10.0, ge=1, le=100, description="highway-env's step rate [Hz]")
    traffic: TrafficOptions | None = Field(None, description="background traffic; none: the members alone")
    cut_ins: list[CutInOptions] = Field(default_factory=list, max_length=100)
    animation: AnimationOptions = Field(default_factory=AnimationOptions)

    @property
    def step(self) -> float:
        """highway-env's step [s]."""
        return 1.0 / self.simulation_frequency


def member_lanes(scenario) -> list[int]:
    """Every member's lane index (0 the rightmost): its own ``lane``, else ``highway.lane``."""
    return [scenario.highway.lane if v.lane is None else v.lane for v in scenario.vehicles]


def check(scenario) -> Problems:
    """What the highway backend cannot do, each with its field.

    It delivers exact neighbour states (no ``communication.mode: v2v``), does
    not run SUMO's own car-following models, integrates the members with RK4
    at a step that divides highway-env's, and records at record times of its
    own choosing only where they fall on that grid or below it.
    """
    hw: HighwayOptions = scenario.highway
    integ = scenario.integrator
    problems: Problems = []
    if scenario.communication.mode == "v2v":
        problems.append(
            ("communication.mode", "backend 'highway' delivers exact neighbour states; 'v2v' runs on backend 'sumo'")
        )
    if isinstance(scenario.controller, SumoCarFollowingParams):
        problems.append(("controller.law", f"{scenario.controller.law!r} runs only on backend 'sumo'"))
    ratio = hw.step / integ.step
    if integ.method != "rk4" or abs(ratio - round(ratio)) > 1e-9:
        problems.append(
            (
                "integrator.step",
                f"between highway-env's steps the members integrate with rk4 at a step that divides "
                f"1 / highway.simulation_frequency ({hw.step:g} s); got {integ.method} at {integ.step:g} s",
            )
        )
    for k, (v, lane) in enumerate(zip(scenario.vehicles, member_lanes(scenario), strict=True)):
        if lane >= hw.lanes:
            field = "highway.lane" if v.lane is None else f"vehicles.{k}.lane"
            problems.append((field, f"lane {lane} on a road of highway.lanes = {hw.lanes} (0 .. {hw.lanes - 1})"))
            break
    if hw.curve_radius is not None and hw.curve_radius <= hw.lanes * LANE_WIDTH:
        problems.append(
            ("highway.curve_radius", f"{hw.curve_radius:g} m is within the road's width ({hw.lanes * LANE_WIDTH:g} m)")
        )
    if hw.traffic is not None and len(set(member_lanes(scenario))) >= hw.lanes:
        problems.append(("highway.traffic", f"every lane of highway.lanes = {hw.lanes} has members: none for traffic"))
    followers = {vid for members in scenario.platoons.values() for vid in members[1:]}
    for k, cut in enumerate(hw.cut_ins):
        where = f"highway.cut_ins.{k}"
        if cut.ahead_of not in followers:
            problems.append((f"{where}.ahead_of", f"{cut.ahead_of!r} is no follower; followers: {sorted(followers)}"))
            continue
        lane = member_lanes(scenario)[scenario.ids.index(cut.ahead_of)]
        beside = lane + (1 if cut.side == "left" else -1)
        if not 0 <= beside < hw.lanes:
            problems.append((f"{where}.side", f"no lane to the {cut.side} of lane {lane} on {hw.lanes} lane(s)"))
        if cut.t >= scenario.duration:
            problems.append((f"{where}.t", f"{cut.t:g} s is not before the end of the run ({scenario.duration:g} s)"))
    return problems
