"""The ``sumo`` backend with SUMO's own ACC or CACC model driving the followers (``sumo-acc``, ``sumo-cacc``).

SUMO drives the followers itself, on the car-following model their vTypes
name (:mod:`platoon.controllers.native`), with its safety checks on: their
speed mode is SUMO's default, unlike the bridge's members, so SUMO's own
collision-free speed bounds every command; they keep their lanes. Each
member's vType keeps its own length, acceleration, comfortable deceleration
(SUMO's ``decel``) and largest deceleration (``emergencyDecel``) from the
scenario. The leaders are driven as the bridge drives them
(:class:`NativeDriver`): their input ``w_0`` through the nonlinear model,
Eq. (6.1)-(6.2), the road's speed caps where ``sumo.road.limits`` is on,
and a commanded speed that lands them on their model's position; their
vTypes carry the followers' model too, since SUMO's CACC drives its CACC
law only behind another CACC vehicle.

What is recorded of each member: its position from SUMO's odometer plus its
departure position (as the bridge), and, for a follower, its speed and
acceleration as SUMO reports them (``vehicle.getSpeed``,
``vehicle.getAcceleration``); a leader's speed and acceleration are its
model's. A follower's commanded input ``u`` is its recorded acceleration:
SUMO's models have no engine lag, what they ask of a step is what the
vehicle does. The laws have no states (``state_size`` 0). Metrics come from
:func:`platoon.apps.platoon.results.package`, as for every law, so
collisions, gaps and the safety figures are the same; SUMO's collisions,
emergency brakings and teleports are reported as with the bridge, and a
member that leaves the road or teleports ends the run ``failed``.

The communication graph, its link failures included, is recorded in the
metrics but used by nothing here: SUMO's models read the vehicle ahead
directly.
"""

from __future__ import annotations

import logging
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.results import package
from platoon.apps.platoon.safety import ViolationLog
from platoon.backends.sumo.bridge import member_odometers
from platoon.backends.sumo.limits import SpeedGovernor
from platoon.backends.sumo.networks import network
from platoon.backends.sumo.simulate import SumoReports, drive, launch
from platoon.backends.sumo.world import SumoWorld
from platoon.backends.toolkit import divergence, sample_stride
from platoon.controllers.native import SumoCarFollowing
from platoon.controllers.radar import RADAR_RANGE
from platoon.core.graph import CommGraph
from platoon.core.integrate import RHS, Progress, integrate
from platoon.errors import RunDiverged, SimulatorError
from platoon.results import RunResult
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)


def retyped(routes: str, problem: PlatoonProblem) -> str:
    """The members' route file ``routes`` with every member's vType on the followers' SUMO model.

    Each vType keeps its length and takes the vehicle's own limits: ``accel``
    its largest acceleration, ``decel`` its comfortable deceleration (which
    SUMO's safe speed of the vehicle behind counts on) and ``emergencyDecel``
    its largest deceleration [m/s^2].
    """
    controller: SumoCarFollowing = problem.controller
    model = controller.vtype_attributes()
    own = {f"platoon-{v.id}": v for v in problem.scenario.vehicles}
    root = ET.fromstring(routes)
    for vtype in root.iter("vType"):
        v = own.get(vtype.get("id", ""))
        if v is None:
            continue  # background traffic keeps SUMO's defaults
        for key, value in model.items():
            vtype.set(key, value)
        vtype.set("accel", f"{v.max_accel:.12g}")
        vtype.set("decel", f"{v.comfort_decel:.12g}")
        vtype.set("emergencyDecel", f"{v.max_brake:.12g}")
    return ET.tostring(root, encoding="unicode")


class NativeDriver:
    """The leaders' on-board loops and speed commands, and every member's states as SUMO reports them.

    A lean sibling of :class:`platoon.backends.sumo.bridge.Bridge`: no
    communication, no modes, no law of ours; only the leaders are commanded.

    Parameters
    ----------
    problem
        The assembled platoon, its controller a :class:`SumoCarFollowing`.
    governor
        The road's speed caps on the leaders, when ``sumo.road.limits`` is on.

    Attributes
    ----------
    y : ndarray
        The members' flat state (:class:`PlatoonProblem`'s layout, no controller states): after each
        :meth:`observe`, every position and the followers' speeds and accelerations are SUMO's.
    found : ViolationLog
        What the driver saw: leaders SUMO put elsewhere than their model, members above their lane's limit.
    mismatch_m : float
        The largest distance between SUMO's position of a leader and its model's so far [m].
    overspeed_mps : float
        The most any member has been above its lane's limit so far [m/s] (negative: always below).
    onboard_s : float
        Wall time spent in the leaders' loops [s].
    """

    def __init__(self, problem: PlatoonProblem, governor: SpeedGovernor | None = None) -> None:
        sc = problem.scenario
        self.problem = problem
        self.governor = governor
        self.ids = sc.ids
        self.n = problem.n_vehicles
        ro = problem.roles
        self.leaders, self.followers = ro["leaders"], ro["followers"]
        self.leader_ids = [self.ids[j] for j in self.leaders]
        self.follower_ids = [self.ids[j] for j in self.followers]
        self.index = {vid: j for j, vid in enumerate(self.ids)}
        self.y = problem.initial_state()
        X0, _ = problem.split(self.y)
        self.depart = X0[:, 0].copy()
        self.depart_speed = X0[:, 1].copy()
        self.p_obs = self.depart.copy()
        self.breaks = problem.breakpoints
        self.found = ViolationLog()
        self.mismatch_m = 0.0
        self.overspeed_mps = -np.inf
        self.onboard_s = 0.0

    def retype(self, routes: str) -> str:
        """The members' route file on the followers' SUMO model (:func:`retyped`)."""
        return retyped(routes, self.problem)

    def observe(self, world: SumoWorld, t: float) -> None:
        """Read every member's position, and the followers' speeds and accelerations, off SUMO at ``t`` [s].

        Raises
        ------
        SimulatorError
            When a member left the simulation in the last step, naming it and quoting SUMO.
        """
        n, lead, fol = self.n, self.leaders, self.followers
        self.p_obs = self.depart + member_odometers(world, self.ids, self.index, t)
        off = np.abs(self.p_obs[lead] - self.y[lead])
        self.mismatch_m = max(self.mismatch_m, float(off.max()))
        tol = self.problem.scenario.metrics.mismatch_tol
        self.found.note("mismatch", t, off > tol, off, self.leader_ids, "SUMO put it {worst:.3g} m from its model")
        self.y[:n] = self.p_obs
        self.y[n + fol] = world.speeds(self.follower_ids)
        self.y[2 * n + fol] = world.accelerations(self.follower_ids)
        if self.governor is not None:
            worst = self.governor.check(t, self.y[:n], self.y[n : 2 * n], self.found, self.ids)
            self.overspeed_mps = max(self.overspeed_mps, worst)

    def controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """The leaders' commands [m/s^2]: ``w_0(t)``, capped by the road as the bridge caps it, within limits.

        A follower's entry holds its acceleration: its part of the state is
        replaced by SUMO's at every observation, so its integration between
        two is of no consequence.
        """
        pr = self.problem
        u = a.copy()
        u[self.leaders] = pr.leader_input.value(t)
        u = pr.limits.apply(u, a)
        if self.governor is not None and self.governor.active:
            u = pr.limits.apply(self.governor.cap(u, v), a)
        return u, np.zeros(0)

    def piece(self, a: float, b: float) -> RHS:
        """The members' right-hand side on ``[a, b)`` under :meth:`controls`."""
        return self.problem.piece(a, b, self.controls)

    def advance(self, t0: float, t1: float) -> None:
        """Run the leaders' on-board loops from ``t0`` to ``t1`` [s]: RK4 at ``integrator.step``
        (``integrator.fallback_step`` with etdrk4, whose split needs a law of ours), stopping at input steps.

        Raises
        ------
        RunDiverged, SimulatorError
            When the loop does not finish.
        """
        start = time.perf_counter()
        integ = self.problem.scenario.integrator
        step = integ.step if integ.method == "rk4" else integ.fallback_step
        within = [c for c in self.breaks if t0 < c < t1]
        res = integrate(self.piece, (t0, t1), self.y, [t1], method="rk4", step=step, breakpoints=within)
        if res.status == RunStatus.DIVERGED:
            raise RunDiverged(f"diverged in the leaders' on-board loop: {res.message}")
        if res.status != RunStatus.SUCCEEDED:
            raise SimulatorError(f"leaders' on-board loop: {res.message}")
        self.y = res.y[-1]
        if self.governor is not None:
            self.governor.advance(t0, t1)
        self.onboard_s += time.perf_counter() - start

    def command(self, world: SumoWorld, dt: float) -> None:
        """The leaders' speeds for the next SUMO step of ``dt`` [s], landing each on its model's position."""
        lead = self.leaders
        # Never negative: SUMO reads a negative speed as "hand the vehicle back to its own car following".
        world.set_speeds(self.leader_ids, np.maximum((self.y[lead] - self.p_obs[lead]) / dt, 0.0))

    def inputs(self, t: float) -> np.ndarray:
        """Every member's commanded acceleration at ``t`` [s], for the record: a leader's command, and a
        follower's acceleration as SUMO reports it (its model has no lag between the two)."""
        X, state = self.problem.split(self.y)
        u = X[:, 2].copy()
        lead = self.leaders
        u[lead] = self.controls(t, X[:, 0], X[:, 1], X[:, 2], state, self.problem.timeline.graph_at(t))[0][lead]
        return u

    def diverged(self, t: float) -> str | None:
        """Why the run diverged at ``t`` [s], if a follower's spacing error passed the threshold."""
        X, _ = self.problem.split(self.y)
        return divergence(
            t,
            self.problem.spacing_errors(X),
            self.follower_ids,
            self.problem.scenario.metrics.divergence_threshold,
            quantity="spacing error",
            unit="m",
            field="metrics.divergence_threshold",
        )


def simulate(problem: PlatoonProblem, progress: Progress | None = None) -> RunResult:
    """Run an assembled platoon scenario whose followers SUMO's own model drives, in this process (libsumo).

    The run folder and metrics are those of every platoon run
    (:func:`platoon.apps.platoon.results.package`), plus the SUMO figures of
    the bridge that apply here (SUMO's step, the leaders' position mismatch,
    SUMO's collisions and teleports) and ``car_follow_model``. The ``gap``
    column is SUMO's own bumper gap to the vehicle ahead, the one its model follows.
    """
    sc, ss = problem.scenario, problem.scenario.sumo
    net = network(ss.network, ss.routes)
    n = problem.n_vehicles
    dt = ss.step_length
    n_steps = round(sc.duration / dt)
    every = sample_stride(dt, sc.integrator.record_interval)
    driver = NativeDriver(problem, SpeedGovernor(problem, net) if ss.road.limits else None)
    names = np.array(driver.ids, dtype=object)
    min_gap = problem.controller.params.min_gap
    t_rec: list[float] = []
    y_rec: list[np.ndarray] = []
    u_rec: list[np.ndarray] = []
    gap_rec: list[np.ndarray] = []
    reports = SumoReports(driver.ids, driver.found, ss.emissions)

    def steps(world: SumoWorld) -> tuple[RunStatus, str]:
        for k in range(n_steps + 1):
            t = k * dt
            driver.observe(world, t)
            if k % every == 0 or k == n_steps:
                t_rec.append(t)
                y_rec.append(driver.y.copy())
                u_rec.append(driver.inputs(t))
                # getLeader's distance leaves out the follower's minGap; the column is bumper to bumper.
                gap_rec.append(world.leaders(names, RADAR_RANGE)[0] + min_gap)
                if progress is not None:
                    progress(t)
                if reason := driver.diverged(t):
                    return RunStatus.DIVERGED, reason
            if k == n_steps:
                break
            driver.advance(t, t + dt)
            driver.command(world, dt)
            world.step()
            reports.after_step(world, t + dt, dt)
        return RunStatus.SUCCEEDED, ""

    def open_world(work: Path) -> SumoWorld:
        return launch(driver, net, work, retype=driver.retype, commanded=driver.leader_ids)

    status, message, loop_s, fcd_text = drive(open_world, steps, ss.fcd_output)
    if not t_rec:
        t_rec, y_rec, u_rec, gap_rec = [0.0], [problem.initial_state()], [np.full(n, np.nan)], [np.full(n, np.nan)]
    extra = {
        "car_follow_model": problem.controller.car_follow_model,
        "sumo_step_s": dt,
        "sumo_steps": n_steps,
        "sumo_loop_s": loop_s,
        "onboard_loop_s": driver.onboard_s,
        "onboard_step_s": sc.integrator.step,
        "communication": sc.communication.mode,
        "max_sumo_position_mismatch_m": driver.mismatch_m,
        "max_overspeed_mps": driver.overspeed_mps if np.isfinite(driver.overspeed_mps) else None,
        **reports.figures(),
    }
    t_arr = np.array(t_rec)
    result = package(problem, t_arr, np.array(y_rec), status, message, extra, u=np.array(u_rec), found=driver.found)
    result.trajectory.columns["gap"] = np.array(gap_rec)
    if fcd_text is not None:
        result.attachments["fcd.xml"] = fcd_text
    return result
