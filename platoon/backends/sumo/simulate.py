"""The ``sumo`` backend: SUMO hosts the vehicles, the bridge drives each member.

SUMO's own car following, lane changing and safety checks are off for
members; the bridge (:mod:`platoon.backends.sumo.bridge`) observes, runs the
on-board loops and commands each member, and this loop reports collisions,
teleports and emissions as SUMO sees them (:class:`SumoReports`). With
``controller.law`` ``sumo-acc`` or ``sumo-cacc`` SUMO's own model drives the
followers instead (:mod:`platoon.backends.sumo.native`).
"""

from __future__ import annotations

import logging
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.results import package
from platoon.apps.platoon.safety import ViolationLog
from platoon.backends.sumo.bridge import BLEND_OR_CAP, MODES, Bridge
from platoon.backends.sumo.limits import SpeedGovernor
from platoon.backends.sumo.networks import Network, member_routes, network
from platoon.backends.sumo.world import SumoWorld, scratch_dir
from platoon.backends.toolkit import sample_stride
from platoon.controllers.native import SumoCarFollowing
from platoon.core.integrate import Progress
from platoon.errors import RunDiverged, RunStopped, SimulatorError
from platoon.results import RunResult
from platoon.statuses import RunStatus

if TYPE_CHECKING:
    from platoon.backends.sumo.native import NativeDriver

log = logging.getLogger(__name__)


def launch(
    bridge: Bridge | NativeDriver,
    net: Network,
    work: Path,
    *,
    retype: Callable[[str], str] | None = None,
    commanded: Sequence[str] | None = None,
) -> SumoWorld:
    """Start SUMO with the members where the scenario puts them, and hand them to the bridge.

    Parameters
    ----------
    bridge
        What drives the members: its ``problem``, ``ids`` and the members' ``depart`` positions [m] and
        ``depart_speed`` speeds [m/s].
    retype
        Rewrites the members' route file before SUMO reads it (their vTypes' car-following model).
    commanded
        The members whose speeds ``bridge`` commands, SUMO's safety checks off for them; the others keep
        SUMO's own car following. None: every member. No member changes lanes.

    Raises
    ------
    SimulatorError
        With SUMO's own words, when it cannot start or insert every member.
    """
    sc = bridge.problem.scenario
    ss = sc.sumo
    routes = work / "members.rou.xml"
    try:
        text = member_routes(sc, net, bridge.depart, bridge.depart_speed)
        routes.write_text(text if retype is None else retype(text), encoding="utf-8")
    except (ET.ParseError, KeyError) as exc:
        # The network does not parse, or a route names an edge it lacks: let SUMO say what is wrong.
        files = {"net_file": net.net_file, "route_files": list(net.routes_files)}
        SumoWorld.start(**files, step_length=ss.step_length, seed=ss.seed, work_dir=work).close()
        raise SimulatorError(f"SUMO could not start: {net.name} network or routes unusable: {exc}") from None
    world = SumoWorld.start(
        net_file=net.net_file,
        route_files=[*net.routes_files, routes],
        step_length=ss.step_length,
        seed=ss.seed,
        work_dir=work,
        fcd_file=work / "fcd.xml" if ss.fcd_output else None,
    )
    try:
        world.step()  # inserts the members
        inserted = world.present()
        missing = [v for v in bridge.ids if v not in inserted]
        if missing:
            raise SimulatorError(f"vehicle(s) {missing} could not be inserted: {world.sumo_said()}")
        world.configure_members(bridge.ids if commanded is None else commanded)
        world.hold_lanes(bridge.ids)
    except BaseException:
        world.close()
        raise
    return world


class SumoReports:
    """What SUMO says of the members after each step: collisions, emergency braking, teleports, emissions.

    Parameters
    ----------
    ids
        The members.
    found
        The run's violations, where SUMO's collisions and emergency brakings are noted.
    emissions
        Whether to sum each member's CO2 and fuel (``sumo.emissions``).
    """

    def __init__(self, ids: list[str], found: ViolationLog, emissions: bool) -> None:
        self.ids = ids
        self.members = set(ids)
        self.found = found
        self.collisions: set[str] = set()
        self.teleports: set[str] = set()
        self.emissions = emissions
        self.co2, self.fuel = np.zeros(len(ids)), np.zeros(len(ids))

    def after_step(self, world: SumoWorld, t: float, dt: float) -> None:
        """Read SUMO's reports of the step of ``dt`` [s] that ended at ``t`` [s]."""
        # Three list reads a step; the members are looked for only in a list that has anyone in it.
        if collided := world.colliding():
            self._note(t, collided, "collision", "SUMO reported a collision")
            self.collisions.update(v for v in collided if v in self.members)
        if braked := world.emergency_braking():
            self._note(t, braked, "emergency_braking", "SUMO reported an emergency braking")
        if teleported := world.teleporting():
            self.teleports.update(v for v in teleported if v in self.members)
        if self.emissions:
            rate_co2, rate_fuel = world.emission_rates(self.ids)
            self.co2 += rate_co2 * dt
            self.fuel += rate_fuel * dt

    def _note(self, t: float, vehicles: list[str], condition: str, detail: str) -> None:
        """Note the members among the ``vehicles`` SUMO reports at ``t`` [s]."""
        hit = np.isin(self.ids, vehicles)
        self.found.note(condition, t, hit, np.zeros(len(self.ids)), self.ids, detail)

    def figures(self) -> dict:
        """``sumo_collisions`` and ``teleported_members`` (member ids), and ``emissions`` [g] where summed."""
        out: dict = {"sumo_collisions": sorted(self.collisions), "teleported_members": sorted(self.teleports)}
        if self.emissions:
            out["emissions"] = [
                {"id": v, "co2_g": c / 1000.0, "fuel_g": f / 1000.0}
                for v, c, f in zip(self.ids, self.co2, self.fuel, strict=True)
            ]
        return out


class Record:
    """The samples of a SUMO run: states, inputs, radar gaps and modes at the record steps."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.y: list[np.ndarray] = []
        self.u: list[np.ndarray] = []
        self.gap: list[np.ndarray] = []
        self.mode: list[np.ndarray] = []

    def sample(self, t: float, bridge: Bridge) -> None:
        self.t.append(t)
        self.y.append(bridge.y.copy())
        self.u.append(bridge.inputs(t))
        self.gap.append(bridge.gap)
        self.mode.append(bridge.fallback.astype(float))


def drive(
    open_world: Callable[[Path], SumoWorld], steps: Callable[[SumoWorld], tuple[RunStatus, str]], fcd_output: bool
) -> tuple[RunStatus, str, float, str | None]:
    """Start SUMO in a scratch folder, run ``steps`` on it and close it whatever happens.

    Parameters
    ----------
    open_world
        Starts SUMO with its files in the given folder (:func:`launch`).
    steps
        The run's step loop; returns how it ended and why.
    fcd_output
        Whether to read SUMO's ``fcd.xml`` back before the folder goes.

    Returns
    -------
    status, message
        ``steps``' own, or ``diverged`` / ``failed`` with the reason when it raised
        :class:`RunDiverged` / :class:`SimulatorError` (logged), ``cancelled`` when
        its progress callback raised :class:`RunStopped`.
    loop_s : float
        Wall time of ``steps`` [s]; NaN when it did not end.
    fcd_text : str or None
    """
    status, message, loop_s = RunStatus.SUCCEEDED, "", float("nan")
    with scratch_dir() as tmp:
        work = Path(tmp)
        world: SumoWorld | None = None
        try:
            world = open_world(work)
            start = time.perf_counter()
            status, message = steps(world)
            loop_s = time.perf_counter() - start
        except RunDiverged as exc:
            status, message = RunStatus.DIVERGED, str(exc)
            log.warning("%s", message)
        except RunStopped as exc:
            status, message = RunStatus.CANCELLED, str(exc)
        except SimulatorError as exc:
            status, message = RunStatus.FAILED, str(exc)
            log.warning("%s", message)
        finally:
            if world is not None:
                world.close()
        fcd = work / "fcd.xml"
        fcd_text = fcd.read_text(encoding="utf-8") if fcd_output and fcd.is_file() else None
    return status, message, loop_s, fcd_text


class BridgedRun:
    """The bridged step loop of one run, one SUMO step at a time: :func:`simulate` runs it whole, an episode
    (:mod:`platoon.backends.sumo.episode`) a control period at a time.

    Parameters
    ----------
    problem
        The assembled scenario (the bridge drives its followers: not SUMO's own car following).
    progress
        Called with the simulated time of each record step.

    Raises
    ------
    StepSizeError
        For an on-board step outside RK4's stability region.
    """

    def __init__(self, problem: PlatoonProblem, progress: Progress | None = None) -> None:
        sc, ss = problem.scenario, problem.scenario.sumo
        integ = sc.integrator
        # With etdrk4 the on-board loop runs rk4 at fallback_step wherever the exponential step does not apply.
        self.safe_step = problem.check_rk4_step(integ.step if integ.method == "rk4" else integ.fallback_step)
        self.net = network(ss.network, ss.routes)
        self.dt = ss.step_length
        self.n_steps = round(sc.duration / self.dt)
        self.every = sample_stride(self.dt, integ.record_interval)
        self.bridge = Bridge(problem, SpeedGovernor(problem, self.net) if ss.road.limits else None, self.net)
        self.record = Record()
        self.reports = SumoReports(sc.ids, self.bridge.found, ss.emissions)
        self.progress = progress
        self.k = 0

    def observe(self, world: SumoWorld) -> str | None:
        """Observe SUMO at step ``k``, recording a record step; why the run diverged there, if it did."""
        k, bridge = self.k, self.bridge
        t = k * self.dt
        recorded = k % self.every == 0 or k == self.n_steps
        bridge.observe(world, t, everyone=recorded)
        if not recorded:
            return None
        self.record.sample(t, bridge)
        if self.progress is not None:
            self.progress(t)
        return bridge.diverged(t)

    def step(self, world: SumoWorld) -> None:
        """Run the on-board loops over step ``k``, command the members and step SUMO to ``k + 1``."""
        t, dt = self.k * self.dt, self.dt
        self.bridge.advance(t, t + dt)
        self.bridge.command(world, dt)
        world.step()
        self.reports.after_step(world, t + dt, dt)
        self.k += 1

    def steps(self, world: SumoWorld) -> tuple[RunStatus, str]:
        """The rest of the run, to its last step; how it ended and why."""
        while True:
            if reason := self.observe(world):
                return RunStatus.DIVERGED, reason
            if self.k == self.n_steps:
                return RunStatus.SUCCEEDED, ""
            self.step(world)

    def result(self, status: RunStatus, message: str, loop_s: float, fcd_text: str | None) -> RunResult:
        """What the run recorded, with the bridge's and SUMO's figures; the arguments as :func:`drive` returns them."""
        bridge, record, problem = self.bridge, self.record, self.bridge.problem
        sc = problem.scenario
        n = problem.n_vehicles
        if not record.t:
            record.t, record.y, record.u = [0.0], [problem.initial_state()], [np.full(n, np.nan)]
            record.gap, record.mode = [np.full(n, np.nan)], [np.zeros(n)]
        t_arr = np.array(record.t)
        t_end = float(t_arr[-1])
        extra = {
            "rk4_max_stable_step_s": self.safe_step,
            "sumo_step_s": self.dt,
            "sumo_steps": self.n_steps,
            "bridge_loop_s": loop_s,
            "onboard_loop_s": bridge.onboard_s,
            "onboard_step_s": sc.integrator.step,
            "communication": sc.communication.mode,
            "max_sumo_position_mismatch_m": bridge.mismatch_m,
            "max_radar_gap_mismatch_m": bridge.radar_mismatch_m,
            "max_overspeed_mps": bridge.overspeed_mps if np.isfinite(bridge.overspeed_mps) else None,
            **self.reports.figures(),
            "fallback_events": bridge.events,
            **{f"{mode}_s": spent for mode, spent in _time_in(bridge.events, problem.follower_ids, t_end).items()},
        }
        if bridge.exponential is not None:
            fallback = bridge.exponential[1]
            extra["etdrk4_rk4_steps"] = fallback.steps + bridge.rk4_instead
            by_reason = {**fallback.by_kind, **({BLEND_OR_CAP: bridge.rk4_instead} if bridge.rk4_instead else {})}
            extra["etdrk4_rk4_by_reason"] = by_reason
            extra["etdrk4_rk4_episodes"] = len(fallback.episodes)
        if bridge.channel is not None:
            extra.update(bridge.channel.stats())
        y, u = np.array(record.y), np.array(record.u)
        result = package(problem, t_arr, y, status, message, extra, u=u, found=bridge.found)
        result.trajectory.columns["gap"] = np.array(record.gap)
        result.trajectory.columns["fallback"] = np.array(record.mode)
        if fcd_text is not None:
            result.attachments["fcd.xml"] = fcd_text
        return result


def simulate(problem: PlatoonProblem, progress: Progress | None = None) -> RunResult:
    """Run an assembled platoon scenario with SUMO hosting the vehicles, in this process (libsumo).

    Raises
    ------
    StepSizeError
        Before SUMO starts, for an on-board step outside RK4's stability region.
    """
    if isinstance(problem.controller, SumoCarFollowing):
        from platoon.backends.sumo.native import simulate as on_sumo_models

        return on_sumo_models(problem, progress)
    run = BridgedRun(problem, progress)
    fcd = problem.scenario.sumo.fcd_output
    status, message, loop_s, fcd_text = drive(lambda work: launch(run.bridge, run.net, work), run.steps, fcd)
    return run.result(status, message, loop_s, fcd_text)


def _time_in(events: list[dict], followers: list[str], t_end: float) -> dict[str, dict[str, float]]:
    """Seconds each follower spent in the fallback and closing modes."""
    spent = {mode: dict.fromkeys(followers, 0.0) for mode in MODES[1:]}
    since: dict[str, tuple[str, float]] = {}
    for ev in events:
        vid = ev["vehicle"]
        if vid in since:
            mode, start = since.pop(vid)
            spent[mode][vid] += ev["t_s"] - start
        if ev["mode"] in spent:
            since[vid] = (ev["mode"], ev["t_s"])
    for vid, (mode, start) in since.items():
        spent[mode][vid] += t_end - start
    return spent
