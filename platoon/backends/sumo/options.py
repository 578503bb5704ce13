"""The ``sumo`` section of a platoon scenario, and the rules only the SUMO backend needs.

Importing this module imports no SUMO: validating a scenario that names the
backend must stay cheap and possible without it.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from platoon.backends import Problems
from platoon.errors import NetworkError
from platoon.scenario.specs import Strict

NetworkName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_-]*$", max_length=64)]


class FlowOptions(Strict):
    """Background traffic driven by SUMO's own models (never platoon members)."""

    route: str = Field("main", description="route id in the network's routes file")
    lane: int | Literal["random", "free", "best"] = Field("free", description="departure lane index or SUMO keyword")
    vehs_per_hour: float = Field(gt=0, le=10_000, description="flow rate [veh/h]")
    speed: float | Literal["max", "desired"] = Field("desired", description="departure speed [m/s] or keyword")
    begin: float = Field(0.0, ge=0, description="first departure [s]")
    end: float | None = Field(None, description="last departure [s]; none: the end of the run")
    max_speed: float = Field(33.0, gt=0, description="the background vehicles' desired top speed [m/s]")
    length: float = Field(4.5, gt=0, description="[m]")


class SumoOptions(Strict):
    """How the ``sumo`` backend hosts the platoon."""

    network: NetworkName = Field("highway", description="a network of sumo_nets/ by name")
    route: str = Field("main", description="route id the platoon drives, from the network's routes file")
    lane: int = Field(0, ge=0, description="lane index of the platoon (0 is the rightmost)")
    step_length: float = Field(0.1, gt=0, le=1.0, description="SUMO's step [s]; the world is observed at this rate")
    seed: int = Field(42, ge=0, description="SUMO's --seed (background traffic)")
    background: list[FlowOptions] = Field(default_factory=list)
    fcd_output: bool = Field(False, description="write SUMO's floating-car data to fcd.xml in the run folder")
    emissions: bool = Field(False, description="sum SUMO's fuel and CO2 per vehicle into the metrics")


def check(scenario) -> Problems:
    """The on-board loop's step and the record interval against SUMO's step; the network and its routes."""
    from platoon.backends.sumo.networks import network

    ss: SumoOptions = scenario.sumo
    integ = scenario.integrator
    problems: Problems = []
    ratio = ss.step_length / integ.step
    if integ.method != "rk4" or abs(ratio - round(ratio)) > 1e-9:
        problems.append(
            (
                "integrator.step",
                f"the on-board loop runs rk4 at a step that divides sumo.step_length ({ss.step_length:g} s), "
                f"got {integ.method} at {integ.step:g} s",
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
        net = network(ss.network)
    except NetworkError as exc:
        return [*problems, ("sumo.network", str(exc))]
    if ss.route not in net.routes:
        problems.append(("sumo.route", f"no route {ss.route!r} in network {net.name!r}; known: {sorted(net.routes)}"))
    for k, flow in enumerate(ss.background):
        if flow.route not in net.routes:
            problems.append((f"sumo.background.{k}.route", f"no route {flow.route!r} in network {net.name!r}"))
    return problems
