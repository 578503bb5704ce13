"""The ``sumo`` backend: SUMO hosts the vehicles, the bridge drives each member.

Per SUMO step of ``sumo.step_length`` the bridge

1. observes the world: each member's route position (SUMO's odometer), the
   bumper-to-bumper gap to whatever vehicle is ahead in its lane, SUMO's
   collisions and teleports;
2. runs every member's on-board loop up to the next step, at the on-board
   rate ``integrator.step`` with RK4: the nonlinear model Eq. (6.1) under
   Eq. (6.2) and the protocol Eq. (6.6), fed with what the communication model
   delivers (exact states, or V2V packets), or the local ACC fallback for a
   follower with no path to the leader;
3. commands SUMO's speed so that SUMO's Euler position update lands each member
   exactly where its model is, and checks next step that it did.

SUMO's own car following, lane changing and safety checks are off for
members; the bridge detects and reports collisions and gaps itself.
"""

from __future__ import annotations

import itertools
import logging
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np

from platoon.control.acc import HeadwayACC
from platoon.control.platoon import adaptive_input, project
from platoon.core.graph import CommGraph
from platoon.core.integrate import check_rk4_step, integrate
from platoon.results import RunResult
from platoon.scenario.schema import PlatoonScenario
from platoon.sim.networks import Network, network
from platoon.sim.ode import package
from platoon.sim.problem import PlatoonProblem
from platoon.sim.sumo_world import SimulatorError, SumoWorld, scratch_dir
from platoon.sim.v2v import TIME_EPS, LossModel, V2VChannel

log = logging.getLogger(__name__)

RADAR_RANGE = 250.0  # [m] how far ahead a member's radar sees
POSITION_TOLERANCE = 1e-6  # [m] SUMO must put a member this close to its model


def lane_lengths(net_file: Path) -> dict[str, float]:
    """Length of each normal edge's first lane [m]."""
    out = {}
    for edge in ET.parse(net_file).getroot().iter("edge"):
        if edge.get("function") != "internal":
            lane = edge.find("lane")
            out[edge.get("id")] = float(lane.get("length"))
    return out


def departure(net: Network, route_id: str, position: float) -> tuple[list[str], float, int]:
    """Edges from the one containing ``position`` [m] on, the position on that edge, and the repeat count."""
    edges = net.routes[route_id]
    lengths = lane_lengths(net.net_file)
    lap = sum(lengths[e] for e in edges)
    repeats = net.repeats[route_id]
    if not 0 <= position < lap * repeats:
        raise SimulatorError(
            f"a member cannot be inserted: route position {position:g} m is off route {route_id!r} "
            f"(0 to {lap * repeats:g} m)"
        )
    offset = position % lap
    laps_done = int(position // lap)
    start = 0.0
    for k, e in enumerate(edges):
        if offset < start + lengths[e]:
            rotated = edges[k:] + (edges[:k] if repeats > 1 else [])
            return rotated, offset - start, max(repeats - laps_done - 1, 0)
        start += lengths[e]
    raise AssertionError("unreachable: offset lies inside the lap")


def member_routes(scenario: PlatoonScenario, net: Network, positions: np.ndarray, speeds: np.ndarray) -> str:
    """The route file of the platoon members and the background flows."""
    root = ET.Element("routes")
    for v in scenario.vehicles:
        vt = ET.SubElement(
            root,
            "vType",
            id=f"platoon-{v.id}",
            length=f"{v.length}",
            minGap="0",
            maxSpeed="100",
            accel="10",
            decel="10",
            emergencyDecel="20",
            sigma="0",
            speedFactor="1",
            mass=f"{v.mass}",
            color="0,0.6,1",
        )
        for key in ("tau", "air_density", "frontal_area", "drag_coefficient", "mechanical_drag"):
            ET.SubElement(vt, "param", key=key, value=f"{getattr(v, key)}")
    for k, flow in enumerate(scenario.sumo.background):
        ET.SubElement(
            root,
            "vType",
            id=f"background-{k}",
            length=f"{flow.length}",
            maxSpeed=f"{flow.max_speed}",
            color="0.6,0.6,0.6",
        )
    for v, p, s in zip(scenario.vehicles, positions, speeds, strict=True):
        edges, pos, repeat = departure(net, scenario.sumo.route, float(p))
        attrs = {"id": f"platoon-{v.id}", "edges": " ".join(edges)}
        if repeat:
            attrs["repeat"] = str(repeat)
        ET.SubElement(root, "route", **attrs)
        ET.SubElement(
            root,
            "vehicle",
            id=v.id,
            type=f"platoon-{v.id}",
            route=f"platoon-{v.id}",
            depart="0",
            departPos=f"{pos:.9f}",
            departSpeed=f"{s:.9f}",
            departLane=str(scenario.sumo.lane if v.lane is None else v.lane),
            insertionChecks="none",
        )
    for k, flow in enumerate(scenario.sumo.background):
        if flow.route not in net.routes:
            raise SimulatorError(f"sumo.background.{k}.route: no route {flow.route!r} in network {net.name!r}")
        end = scenario.duration if flow.end is None else flow.end
        ET.SubElement(
            root,
            "flow",
            id=f"background-{k}",
            type=f"background-{k}",
            route=flow.route,
            begin=f"{flow.begin}",
            end=f"{end}",
            vehsPerHour=f"{flow.vehs_per_hour}",
            departLane=str(flow.lane),
            departSpeed=str(flow.speed),
        )
    return ET.tostring(root, encoding="unicode")


def fallback_mask(problem: PlatoonProblem, graph: CommGraph) -> tuple[np.ndarray, np.ndarray]:
    """Which vehicles drive on the ACC fallback under ``graph``, and which of them are cut off.

    A follower with no path to its leader falls back; so does every follower
    behind a fallback vehicle in its platoon, whatever links it still has:
    its formation slot assumes the vehicle ahead holds its own, which an ACC
    vehicle opening its gap does not, and following the formation regardless
    drives into it.
    """
    unreachable = set(graph.unreachable_from(problem.leader_ids))
    cut = np.array([vid in unreachable for vid in problem.ids])
    mask = cut.copy()
    ro = problem.roles
    order = np.argsort(ro["rank"], kind="stable")
    for f, ahead in zip(ro["followers"][order], ro["ahead"][order], strict=True):
        mask[f] |= mask[ahead]
    return mask, cut


class Diverged(Exception):  # noqa: N818 - an outcome of the run, not an error of the program
    """The on-board loop's state stopped being finite."""


class Bridge:
    """The members' on-board loops between SUMO steps, vectorised over all members."""

    def __init__(self, problem: PlatoonProblem) -> None:
        sc = problem.scenario
        self.problem = problem
        self.ids = sc.ids
        self.n = problem.n_vehicles
        fb = sc.fallback
        self.acc = HeadwayACC(fb.headway, fb.standstill, fb.k_gap, fb.k_speed, fb.max_accel, fb.max_brake)
        self.fallback = np.zeros(self.n, bool)
        self.radar_t = 0.0
        self.radar_gap = np.full(self.n, np.nan)
        self.radar_speed = np.zeros(self.n)
        self.radar_p = np.zeros(self.n)
        self.channel: V2VChannel | None = None
        comm = sc.communication
        if comm.mode == "v2v":
            links = sorted({e for g in problem.timeline.graphs for e in g.weights})
            loss = LossModel(
                comm.loss.model,
                comm.loss.p,
                comm.loss.p_good_to_bad,
                comm.loss.p_bad_to_good,
                comm.loss.loss_good,
                comm.loss.loss_bad,
                np.random.default_rng(comm.seed),
            )
            self.channel = V2VChannel(self.ids, links, comm.beacon_period, comm.delay, loss, comm.extrapolate)
        self._active: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # Per vehicle: the coefficients of K (x - d) its receivers apply to its packets.
        g, ro = problem.gains, problem.roles
        self.k_p, self.k_v, self.k_a, self.bias = (np.zeros(self.n) for _ in range(4))
        fol, lead = ro["followers"], ro["leaders"]
        self.k_p[fol], self.k_v[fol], self.k_a[fol], self.bias[fol] = g.K[:, 0], g.k_v, g.K[:, 2], g.bias
        self.k_p[lead], self.k_v[lead], self.k_a[lead] = g.root_k[:, 0], g.root_k[:, 1], g.root_k[:, 2]
        self.follower_pos = np.full(self.n, -1)
        self.follower_pos[fol] = np.arange(fol.size)

    def sampled_controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, xi: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (6.6) on the received (and extrapolated) neighbour states."""
        ch = self.channel
        assert ch is not None
        key = id(graph)
        if key not in self._active:
            self._active[key] = ch.active(graph)
        idx, w = self._active[key]
        pr = self.problem
        est = ch.estimates(t)[idx]
        src, dst = ch.src[idx], self.follower_pos[ch.dst[idx]]
        # Each sender's state is projected as its own platoon projects it (links stay in a platoon).
        s_hat = self.k_p[src] * est[:, 0] + self.k_v[src] * est[:, 1] + self.k_a[src] * est[:, 2] + self.bias[src]
        fol, lead = pr.roles["followers"], pr.roles["leaders"]
        s_own = project(p[fol], v[fol], a[fol], pr.gains)
        n_f = fol.size
        k_e = np.bincount(dst, weights=w, minlength=n_f) * s_own - np.bincount(dst, weights=w * s_hat, minlength=n_f)
        u = np.empty(self.n)
        u[lead] = pr.leader_input.value(t)
        u[fol], xi_dot = adaptive_input(a[fol], k_e, pr.gains, xi)
        return u, xi_dot

    def controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, xi: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """The commanded accelerations of every member: cooperative, or the ACC fallback."""
        if self.channel is None:
            u, xi_dot = self.problem.ideal_controls(t, p, v, a, xi, graph)
        else:
            u, xi_dot = self.sampled_controls(t, p, v, a, xi, graph)
        if self.fallback.any():
            # The radar's last reading, moved on by the vehicle ahead's and the member's own motion.
            gap = self.radar_gap + self.radar_speed * (t - self.radar_t) - (p - self.radar_p)
            acc = np.where(np.isnan(gap), 0.0, self.acc.command(np.nan_to_num(gap, nan=1e9), v, self.radar_speed))
            u = np.where(self.fallback, acc, u)
            xi_dot = np.where(self.fallback[self.problem.roles["followers"]], 0.0, xi_dot)
        return u, xi_dot

    def piece(self, a: float, b: float):
        return self.problem.piece(a, b, self.controls)

    def advance(self, y: np.ndarray, t0: float, t1: float, breaks: list[float]) -> np.ndarray:
        """Run the on-board loops from ``t0`` to ``t1`` [s]; returns the new state."""
        pr = self.problem
        h = pr.scenario.integrator.step
        inner = [b for b in breaks if t0 < b < t1]
        cuts = [t0, *(self.channel.events_in(t0, t1) if self.channel is not None else []), t1]
        cuts = sorted({round(c, 12) for c in cuts})
        for a, b in itertools.pairwise(cuts):
            if b - a < TIME_EPS:
                continue
            res = integrate(
                self.piece, (a, b), y, np.array([b]), method="rk4", step=h, breakpoints=[c for c in inner if a < c < b]
            )
            if res.status == "diverged":
                raise Diverged(f"diverged in the on-board loop: {res.message}")
            if res.status != "succeeded":
                raise SimulatorError(f"on-board loop: {res.message}")
            y = res.y[-1]
            if self.channel is not None:
                X, _ = pr.split(y)
                self.channel.at(b, X)
        return y


def simulate(
    scenario: PlatoonScenario, progress: Callable[[float], None] | None = None, api: str = "libsumo"
) -> RunResult:
    """Run a platoon scenario with SUMO hosting the vehicles.

    Raises
    ------
    StepSizeError, DesignError, NetworkError
        Before SUMO starts, for a step outside RK4's region, a failed design or
        an unknown network or route.
    """
    problem = PlatoonProblem.from_scenario(scenario)
    sc, ss = scenario, scenario.sumo
    safe_step = check_rk4_step(sc.integrator.step, problem.poles())
    net = network(ss.network)
    if ss.route not in net.routes:
        raise SimulatorError(f"sumo.route: no route {ss.route!r} in network {net.name!r}; known: {sorted(net.routes)}")
    ids, n = sc.ids, problem.n_vehicles
    member_set = set(ids)
    index = {vid: j for j, vid in enumerate(ids)}
    fallback_masks: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # per graph of the timeline
    dt = ss.step_length
    n_steps = round(sc.duration / dt)
    every = max(1, round(sc.integrator.record_interval / dt))
    bridge = Bridge(problem)
    y = problem.initial_state()
    X0, _ = problem.split(y)
    depart = X0[:, 0].copy()
    breaks = sorted(set(problem.timeline.breakpoints) | set(problem.leader_input.breakpoints))
    threshold = sc.metrics.divergence_threshold

    ts, ys, us, gaps, modes = [], [], [], [], []
    status, message = "succeeded", ""
    events: list[dict] = []
    sumo_collisions: set[str] = set()
    teleports: set[str] = set()
    mismatch = 0.0
    co2 = np.zeros(n)
    fuel = np.zeros(n)
    t = 0.0
    loop_s = float("nan")
    onboard_s = 0.0
    with scratch_dir() as tmp:
        work = Path(tmp)
        world: SumoWorld | None = None
        try:
            routes = work / "members.rou.xml"
            try:
                routes.write_text(member_routes(sc, net, depart, X0[:, 1]), encoding="utf-8")
            except (ET.ParseError, KeyError) as exc:
                # The network does not parse, or a route names an edge it lacks: let SUMO say
                # what is wrong, in its own words.
                SumoWorld.start(
                    net_file=net.net_file, route_files=[net.routes_file], step_length=dt, seed=ss.seed, work_dir=work
                ).close()
                raise SimulatorError(f"SUMO could not start: {net.name} network or routes unusable: {exc}") from None
            world = SumoWorld.start(
                net_file=net.net_file,
                route_files=[net.routes_file, routes],
                step_length=dt,
                seed=ss.seed,
                work_dir=work,
                fcd_file=None if not ss.fcd_output else work / "fcd.xml",
                api=api,
            )
            world.step()  # inserts the members where the scenario puts them
            inserted = world.present()
            missing = [v for v in ids if v not in inserted]
            if missing:
                raise SimulatorError(f"vehicle(s) {missing} could not be inserted: {world.sumo_said()}")
            world.configure_members(ids)
            if bridge.channel is not None:
                bridge.channel.prime(X0)
            loop_start = time.perf_counter()
            for k in range(n_steps + 1):
                t = k * dt
                present = world.present()
                gone = [v for v in ids if v not in present]
                if gone:
                    raise SimulatorError(
                        f"member(s) {gone} left the simulation at t = {t:.6g} s (end of route or removed by SUMO)"
                        + (f": {world.sumo_said()}" if world.sumo_said() else "")
                    )
                p_obs = depart + world.odometers(ids)
                mismatch = max(mismatch, float(np.abs(p_obs - y[:n]).max()))
                y[:n] = p_obs  # SUMO is the world: its positions are the truth
                gap, ahead = world.leaders(ids, RADAR_RANGE)
                X, xi = problem.split(y)
                graph_now = problem.timeline.graph_at(t)
                if id(graph_now) not in fallback_masks:
                    fallback_masks[id(graph_now)] = fallback_mask(problem, graph_now)
                now, cut = fallback_masks[id(graph_now)]
                for j in np.flatnonzero(now != bridge.fallback):
                    mode = "fallback" if now[j] else "cooperative"
                    event = {"t_s": t, "vehicle": ids[j], "mode": mode}
                    if now[j]:
                        event["reason"] = "no path to its leader" if cut[j] else "the vehicle ahead is on fallback"
                    events.append(event)
                    log.warning("t = %.6g s: %s switches to %s control", t, ids[j], mode)
                bridge.fallback = now
                if now.any():
                    bridge.radar_t, bridge.radar_gap, bridge.radar_p = t, gap.copy(), p_obs.copy()
                    bridge.radar_speed = np.array(
                        [X[index[a], 1] if a in index else (world.api.vehicle.getSpeed(a) if a else 0.0) for a in ahead]
                    )
                if k % every == 0 or k == n_steps:
                    ts.append(t)
                    ys.append(y.copy())
                    us.append(bridge.controls(t, X[:, 0], X[:, 1], X[:, 2], xi, graph_now)[0])
                    gaps.append(gap)
                    modes.append(now.astype(float))
                    if progress is not None:
                        progress(t)
                    eps = np.abs(problem.spacing_errors(X))
                    if eps.max() > threshold:
                        j = int(np.argmax(eps))
                        status = "diverged"
                        message = (
                            f"diverged at t = {t:.6g} s: spacing error of {problem.follower_ids[j]} is {eps[j]:.4g} m "
                            f"(metrics.divergence_threshold = {threshold:g} m)"
                        )
                        break
                if k == n_steps:
                    break
                onboard_start = time.perf_counter()
                y = bridge.advance(y, t, t + dt, breaks)
                onboard_s += time.perf_counter() - onboard_start
                world.set_speeds(ids, (y[:n] - p_obs) / dt)
                world.step()
                sumo_collisions.update(v for v in world.colliding() if v in member_set)
                teleports.update(v for v in world.teleporting() if v in member_set)
                if ss.emissions:
                    rate_co2, rate_fuel = world.emission_rates(ids)
                    co2 += rate_co2 * dt
                    fuel += rate_fuel * dt
            loop_s = time.perf_counter() - loop_start
        except Diverged as exc:
            status, message = "diverged", str(exc)
            log.warning("%s", message)
        except SimulatorError as exc:
            status, message = "failed", str(exc)
            log.warning("%s", message)
        finally:
            if world is not None:
                world.close()
        fcd = work / "fcd.xml"
        fcd_text = fcd.read_text(encoding="utf-8") if ss.fcd_output and fcd.is_file() else None

    if not ts:
        ts, ys, us = [0.0], [problem.initial_state()], [np.full(n, np.nan)]
        gaps, modes = [np.full(n, np.nan)], [np.zeros(n)]
    t_arr, y_arr = np.array(ts), np.array(ys)
    extra = {
        "rk4_max_stable_step_s": safe_step,
        "sumo_step_s": dt,
        "sumo_steps": n_steps,
        "bridge_loop_s": loop_s,
        "onboard_loop_s": onboard_s,
        "onboard_step_s": sc.integrator.step,
        "communication": sc.communication.mode,
        "max_sumo_position_mismatch_m": mismatch,
        "sumo_collisions": sorted(sumo_collisions),
        "teleported_members": sorted(teleports),
        "fallback_events": events,
        "fallback_s": _fallback_time(events, problem.follower_ids, float(t_arr[-1])),
    }
    if bridge.channel is not None:
        extra.update(bridge.channel.stats())
    if ss.emissions:
        extra["emissions"] = [
            {"id": v, "co2_g": c / 1000.0, "fuel_g": f / 1000.0} for v, c, f in zip(ids, co2, fuel, strict=True)
        ]
    result = package(problem, t_arr, y_arr, status, message, extra, u=np.array(us))
    result.trajectory.columns["gap"] = np.array(gaps)
    result.trajectory.columns["fallback"] = np.array(modes)
    if fcd_text is not None:
        result.attachments["fcd.xml"] = fcd_text
    return result


def _fallback_time(events: list[dict], followers: list[str], t_end: float) -> dict[str, float]:
    """Seconds each follower spent in the fallback mode."""
    spent = dict.fromkeys(followers, 0.0)
    since: dict[str, float] = {}
    for ev in events:
        if ev["mode"] == "fallback":
            since[ev["vehicle"]] = ev["t_s"]
        elif ev["vehicle"] in since:
            spent[ev["vehicle"]] += ev["t_s"] - since.pop(ev["vehicle"])
    for vid, start in since.items():
        spent[vid] += t_end - start
    return spent
