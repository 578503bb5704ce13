"""The ``sumo`` section of a platoon scenario, and the rules only the SUMO backend needs.

Importing this module imports no SUMO: validating a scenario that names the
backend must stay cheap and possible without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field

from platoon.backends import Problems
from platoon.controllers.native import SumoCarFollowingParams
from platoon.errors import NetworkError, RouteNotDrivableError
from platoon.scenario.specs import Line, Strict

NetworkRef = Annotated[
    str,
    Field(
        pattern=r"^([a-z][a-z0-9_-]*|[^\x00]*\.net\.xml)$",
        max_length=4096,
        description="a network by name (built-in, registered folder, or uploaded to the service) "
        "or a path to a .net.xml",
    ),
]
EdgeId = Annotated[str, Field(min_length=1, max_length=256, pattern=r"^[^\s\x00]+$")]


class FlowOptions(Strict):
    """Background traffic driven by SUMO's own models (never platoon members)."""

    route: Line = Field("main", description="route id in the network's routes file")
    lane: int | Literal["random", "free", "best"] = Field("free", description="departure lane index or SUMO keyword")
    vehs_per_hour: float = Field(gt=0, le=10_000, description="flow rate [veh/h]")
    speed: float | Literal["max", "desired"] = Field("desired", description="departure speed [m/s] or keyword")
    begin: float = Field(0.0, ge=0, description="first departure [s]")
    end: float | None = Field(None, description="last departure [s]; none: the end of the run")
    max_speed: float = Field(33.0, gt=0, description="the background vehicles' desired top speed [m/s]")
    length: float = Field(4.5, gt=0, description="[m]")


class RoadOptions(Strict):
    """How the leaders keep to the road's limits (:mod:`platoon.backends.sumo.road`).

    Each leader's command is capped by ``speed_gain * (v_allowed - v)``, where
    ``v_allowed`` is the lowest, over its platoon's members, of the speed from
    which each can still meet every limit ahead of it (lane speed limits and
    ``sqrt(max_lateral_accel / curvature)``) braking at the leader's
    comfortable deceleration, read ``preview`` seconds ahead of where each is.
    Followers inherit the cap through the formation; past the limit the leader
    returns to its reference speed at up to ``resume_accel``.
    """

    limits: bool = Field(True, description="keep the leaders to the lanes' speed limits and the curvature limit")
    max_lateral_accel: float = Field(2.0, gt=0, le=10, description="lateral acceleration bound of curves [m/s^2]")
    speed_gain: float = Field(1.0, gt=0, le=20, description="gain of the speed cap [1/s]")
    resume_accel: float = Field(
        1.0, gt=0, le=10, description="largest acceleration back to the reference speed after a limit [m/s^2]"
    )
    preview: float | None = Field(
        None, ge=0, le=10, description="look-ahead time [s]; none: the leader's lag plus 1 / speed_gain"
    )


class SumoOptions(Strict):
    """How the ``sumo`` backend hosts the platoon."""

    network: NetworkRef = "highway"
    routes: list[Annotated[Line, Field(min_length=1, max_length=4096)]] = Field(
        default_factory=list, max_length=16, description="further SUMO route files (.rou.xml) read with the network"
    )
    route: Line | Annotated[list[EdgeId], Field(min_length=1, max_length=100_000)] = Field(
        "main", description="route id from the network's route files, or the route as its list of edges"
    )
    lane: int = Field(0, ge=0, description="lane index of the platoon (0 is the rightmost)")
    step_length: float = Field(0.1, gt=0, le=1.0, description="SUMO's step [s]; the world is observed at this rate")
    # SUMO reads --seed as a C int and refuses anything larger at its start.
    seed: int = Field(42, ge=0, le=2**31 - 1, description="SUMO's --seed (background traffic)")
    background: list[FlowOptions] = Field(default_factory=list)
    fcd_output: bool = Field(False, description="write SUMO's floating-car data to fcd.xml in the run folder")
    emissions: bool = Field(False, description="sum SUMO's fuel and CO2 per vehicle into the metrics")
    road: RoadOptions = Field(default_factory=RoadOptions)

    @staticmethod
    def anchored(section: dict[str, Any], folder: Path) -> dict[str, Any]:
        """The raw section with its relative network and route file paths taken from ``folder``."""
        from platoon.backends.sumo.networks import is_path

        def anchor(ref: Any) -> Any:
            if isinstance(ref, str) and is_path(ref) and not Path(ref).is_absolute():
                return str((folder / ref).resolve())
            return ref

        out = dict(section)
        if "network" in out:
            out["network"] = anchor(out["network"])
        if isinstance(out.get("routes"), list):
            out["routes"] = [anchor(r) if isinstance(r, str) else r for r in out["routes"]]
        return out


def check(scenario) -> Problems:
    """The on-board loop's step and the record interval against SUMO's step; the network and its routes."""
    from platoon.backends.sumo.networks import network, road_path

    ss: SumoOptions = scenario.sumo
    integ = scenario.integrator
    problems: Problems = []
    if isinstance(scenario.controller, SumoCarFollowingParams) and scenario.communication.mode == "v2v":
        problems.append(
            (
                "communication.mode",
                f"with controller.law {scenario.controller.law!r} SUMO's own model reads the vehicle ahead "
                "directly and consumes no V2V packets: use communication.mode 'ideal'",
            )
        )

    def divides(step: float) -> bool:
        ratio = ss.step_length / step
        return abs(ratio - round(ratio)) <= 1e-9

    if integ.method not in ("rk4", "etdrk4") or not divides(integ.step):
        problems.append(
            (
                "integrator.step",
                f"the on-board loop runs rk4 or etdrk4 at a step that divides sumo.step_length "
                f"({ss.step_length:g} s), got {integ.method} at {integ.step:g} s",
            )
        )
    elif integ.method == "etdrk4" and not divides(integ.fallback_step):
        problems.append(
            (
                "integrator.fallback_step",
                f"while a member is off the law, closing up or blending, or a limit binds, the on-board loop "
                f"runs rk4 at this step, which must divide sumo.step_length ({ss.step_length:g} s); "
                f"got {integ.fallback_step:g} s",
            )
        )
    rec = integ.record_interval / ss.step_length
    if rec > 1 and abs(rec - round(rec)) > 1e-9:
        problems.append(
            (
                "integrator.record_interval",
                f"on backend 'sumo' samples are taken at SUMO steps, so it must be a multiple of "
                f"sumo.step_length ({ss.step_length:g} s) or below it (every step)",
            )
        )
    try:
        net = network(ss.network, ss.routes)
    except NetworkError as exc:
        field = "sumo.routes" if "route file" in str(exc) else "sumo.network"
        return [*problems, (field, str(exc))]
    try:
        net.road()
    except NetworkError as exc:
        return [*problems, ("sumo.network", str(exc))]
    lanes = sorted({ss.lane if v.lane is None else v.lane for v in scenario.vehicles})
    for lane in lanes:
        try:
            road_path(net, ss.route, lane)
        except RouteNotDrivableError as exc:
            on_lane = [f"vehicles.{k}.lane" for k, v in enumerate(scenario.vehicles) if v.lane == lane]
            field = (on_lane[0] if on_lane else "sumo.lane") if exc.no_lane else "sumo.route"
            problems.append((field, f"not drivable: {exc}"))
            break
        except NetworkError as exc:
            problems.append(("sumo.route", str(exc)))
            break
    for k, flow in enumerate(ss.background):
        if flow.route not in net.routes:
            problems.append((f"sumo.background.{k}.route", f"no route {flow.route!r} in network {net.name!r}"))
    for k, v in enumerate(scenario.vehicles):
        if v.emission_class is not None:
            # Only SUMO knows its emission classes: the one check that imports its wheel.
            from platoon.backends.sumo.world import emission_class_problem

            if why := emission_class_problem(v.emission_class):
                problems.append((f"vehicles.{k}.emission_class", why))
    return problems
