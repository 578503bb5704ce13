"""The ``highway`` backend: the platoon on a highway-env road, its members' longitudinal motion the model's.

Per highway-env step of ``1 / highway.simulation_frequency`` seconds
(:class:`HighwayRun`):

1. the radar: each member's nearest background vehicle ahead in its lane,
   from highway-env's road (:meth:`HighwayRun.sense`);
2. the model: Eq. (6.1)-(6.2) under the scenario's law, integrated with RK4
   at ``integrator.step`` through :meth:`PlatoonProblem.piece`, on the same
   step grid and record times as the ``ode`` backend, so that without
   traffic the two agree to rounding. A law that reads the radar
   (:mod:`platoon.controllers.radar`) sees a background vehicle that cut in,
   its reading moved on at that vehicle's speed between highway-env steps
   (:class:`RoadRadar`);
3. the road: every member's vehicle is put where its model is along its
   lane, keeping the lateral offset and heading highway-env's steering
   controller gives it; the background vehicles step on highway-env's own
   IDM/MOBIL models (:mod:`platoon.backends.highway.road`).

Collisions: a member's radar gap to a background vehicle at or below zero,
or highway-env's ``crashed`` flag on a member, is a ``collision``; the
members' gaps to each other are checked at every record time as on every
backend (:mod:`platoon.apps.platoon.safety`). Communication is exact, as on
``ode``; there is no fallback to ACC when a follower loses its leader.
"""

from __future__ import annotations

import copy
import logging
import time

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.results import package
from platoon.apps.platoon.safety import ViolationLog
from platoon.backends.episode import EpisodeState
from platoon.backends.highway import animation
from platoon.backends.highway.options import LANE_WIDTH, member_lanes
from platoon.backends.highway.road import (
    LEADER_COLOR,
    RADAR_MARGIN,
    Camera,
    Member,
    Route,
    add_background,
    build_road,
)
from platoon.backends.toolkit import divergence, record_times
from platoon.controllers.radar import RADAR_RANGE, Radar
from platoon.core.integrate import Progress, Substeps, integrate
from platoon.errors import RunStopped, ScenarioError
from platoon.results import RunResult
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

BEHIND = 10.0  # [m] of road behind the last member's rear at t = 0
AHEAD = 50.0  # [m] of road past the furthest the leaders can drive, when highway.length is none
TIME_EPS = 1e-9  # [s] a grid time this close to a record time is that record time


class RoadRadar:
    """A follower's radar on the road: the vehicle ahead in its platoon, or a background vehicle closer than it.

    Wraps :class:`platoon.controllers.radar.Radar` (same :meth:`read`). At each
    highway-env step :meth:`HighwayRun.sense` sets each follower's nearest
    background vehicle ahead in its lane (its rear [m] in the run's positions,
    its speed [m/s]); between steps the reading moves on at that speed, the
    time read from :attr:`now` [s], which the right-hand side sets.
    """

    def __init__(self, base: Radar) -> None:
        self.base = base
        self.now = self.t0 = 0.0
        size = base.followers.size
        self.seen, self.rear, self.speed = np.zeros(size, dtype=bool), np.zeros(size), np.zeros(size)

    def read(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bumper gap [m] and speed [m/s] of what each follower's radar sees ahead, (N,) each."""
        gap, ahead = self.base.read(p, v)
        if not self.seen.any():
            return gap, ahead
        other = self.rear + self.speed * (self.now - self.t0) - p[self.base.followers]
        closer = self.seen & (other < gap)
        return np.where(closer, other, gap), np.where(closer, self.speed, ahead)


def road_length(problem: PlatoonProblem, front: float) -> float:
    """Route length [m] that holds the run: ``front`` [m] (the leaders' furthest front, on the route, at t = 0) plus
    the most a leader can drive in the run, its speed growing by at most its input's positive part, Eq. (6.20)."""
    sc = problem.scenario
    X0, _ = problem.split(problem.initial_state())
    t = np.linspace(0.0, sc.duration, 2001)
    w = np.array([np.max(problem.leader_input.value(s)) for s in t])
    v_top = float(X0[problem.roles["leaders"], 1].max()) + float(np.sum(np.maximum(w, 0.0)) * (t[1] - t[0]))
    return front + v_top * sc.duration + AHEAD


class HighwayRun:
    """One platoon run on a highway-env road, advanced one highway-env step at a time (module docstring).

    Parameters
    ----------
    problem
        The assembled platoon.
    seed
        Seeds the background traffic; None: ``highway.traffic.seed``.
    frames
        Whether to keep a frame every ``highway.animation.every`` steps for the animation.

    Raises
    ------
    StepSizeError
        For an RK4 step outside the stability region.
    ScenarioError
        When ``highway.length`` does not hold the platoon at t = 0.
    """

    def __init__(self, problem: PlatoonProblem, seed: int | None = None, frames: bool = False) -> None:
        sc = self.scenario = problem.scenario
        hw = self.options = sc.highway
        self.problem, self.n = problem, problem.n_vehicles
        self.safe_step = problem.check_rk4_step(sc.integrator.step)
        bound = problem.pole_bound()
        self.substeps = None if bound is None else Substeps(bound)
        self.y = problem.initial_state()
        X0, _ = problem.split(self.y)
        self.lengths = problem.lengths
        self.offset = BEHIND - float(np.min(X0[:, 0] - self.lengths))
        front = self.offset + float(X0[:, 0].max())
        length = road_length(problem, front) if hw.length is None else hw.length
        if length <= front:
            raise ScenarioError([("highway.length", f"{length:g} m does not hold the platoon at t = 0 ({front:g} m)")])
        self.route = route = Route(hw, length)
        self.hw_lanes = np.array([route.hw_lane(lane) for lane in member_lanes(sc)])
        traffic = hw.traffic
        self.road = road = build_road(route, (traffic.seed if traffic else 0) if seed is None else seed)
        centres = X0[:, 0] + self.offset - self.lengths / 2
        road.members = [
            Member(road, route, int(j), float(L), float(s), float(v))
            for j, L, s, v in zip(self.hw_lanes, self.lengths, centres, X0[:, 1], strict=True)
        ]
        for k in problem.roles["leaders"]:
            road.members[k].color = LEADER_COLOR
        road.vehicles.extend(road.members)
        if traffic is not None:
            self._place_traffic(np.random.default_rng(traffic.seed if seed is None else seed))
        reads_radar = isinstance(getattr(problem.controller, "radar", None), Radar)
        self.radar = RoadRadar(problem.radar) if reads_radar and (traffic or hw.cut_ins) else None
        if self.radar is not None:
            problem.controller.radar = self.radar
        self.pending = sorted(hw.cut_ins, key=lambda c: c.t)
        self.cut_in_events: list[dict] = []
        self.records = record_times(sc.duration, sc.integrator.record_interval)
        self.found = ViolationLog()
        self.crashed: set[str] = set()
        self.status, self.message = RunStatus.SUCCEEDED, ""
        self.t, self.steps, self.loop_s = 0.0, 0, 0.0
        self.extra = np.zeros(self.n)
        self.intruder = np.full(self.n, np.nan)  # each member's gap to the background vehicle it sees [m]
        self.intruder_rear, self.intruder_speed = np.zeros(self.n), np.zeros(self.n)
        self.sense(0.0)
        self.rec_t, self.rec_y, self.rec_u, self.rec_gap = [], [], [], []
        self.touched = False  # whether two members' bumpers met at a record time
        self._record(0.0, self.y)
        self.keep_frames = frames
        self.camera: Camera | None = None
        self.frames: list[np.ndarray] = [self.frame()] if frames else []

    def _place_traffic(self, rng: np.random.Generator) -> None:
        """The background vehicles, spread along the lanes no member drives with seeded jitter."""
        spec, route = self.options.traffic, self.route
        free = [j for j in range(route.lanes) if j not in set(self.hw_lanes.tolist())]
        if spec.count is not None:
            counts = [spec.count // len(free) + (k < spec.count % len(free)) for k in range(len(free))]
        else:
            counts = [round(spec.density * route.length / 1000.0)] * len(free)
        for j, count in zip(free, counts, strict=True):
            spacing = route.length / max(count, 1)
            for i in range(count):
                s = (i + 0.5 + rng.uniform(-0.3, 0.3)) * spacing
                speed = spec.speed * (1.0 + rng.uniform(-0.1, 0.1))
                add_background(self.road, route, j, s, speed, speed)

    # -- the radar -------------------------------------------------------------------------------------------

    def sense(self, t: float) -> None:
        """Each member's nearest background vehicle ahead in its lane at ``t`` [s]; a touch is a collision."""
        self.intruder[:] = np.nan
        self.sensed_at = t
        others = self.road.background
        if not others:
            return
        p = self.problem.split(self.y)[0][:, 0]
        centre = p + self.offset - self.lengths / 2
        length = np.array([o.LENGTH for o in others])
        speed = np.array([o.speed for o in others])
        for lane in np.unique(self.hw_lanes):
            mine = np.flatnonzero(self.hw_lanes == lane)
            s, r = np.array([self.route.along(o, int(lane)) for o in others]).T
            inside = np.abs(r) <= LANE_WIDTH / 2 + RADAR_MARGIN
            rear = s - length / 2 - self.offset
            gap = rear[None, :] - p[mine, None]
            visible = inside[None, :] & (s[None, :] > centre[mine, None]) & (gap < RADAR_RANGE)
            if not visible.any():
                continue
            near = np.argmin(np.where(visible, gap, np.inf), axis=1)
            hit = visible[np.arange(mine.size), near]
            rows = mine[hit]
            self.intruder[rows] = gap[hit, near[hit]]
            self.intruder_rear[rows], self.intruder_speed[rows] = rear[near[hit]], speed[near[hit]]
        touch = self.intruder <= 0
        self.found.note(
            "collision",
            t,
            touch,
            self.intruder,
            self.problem.ids,
            "touched a background vehicle ({worst:.3g} m)",
            worst="min",
        )
        if self.radar is not None:
            fol = self.problem.roles["followers"]
            self.radar.t0 = t
            self.radar.seen = ~np.isnan(self.intruder[fol])
            self.radar.rear, self.radar.speed = self.intruder_rear[fol], self.intruder_speed[fol]

    def radar_gaps(self, t: float, p: np.ndarray) -> np.ndarray:
        """What every member's radar reads at ``t`` [s] from positions ``p`` [m]: the gap to the vehicle ahead
        in its platoon or to a closer background vehicle [m], (n,); NaN where nothing is seen."""
        pr = self.problem
        gap = np.full(self.n, np.nan)
        fol = pr.roles["followers"]
        gap[fol] = p[pr.roles["ahead"]] - p[fol] - self.lengths[pr.roles["ahead"]]
        other = self.intruder_rear + self.intruder_speed * (t - self.sensed_at) - p
        return np.where(~np.isnan(self.intruder) & ~(other >= gap), other, gap)

    # -- the model -------------------------------------------------------------------------------------------

    def controls(self, t, p, v, a, state, graph):
        """Every vehicle's input [m/s^2] with :attr:`extra` added before the limits, and the law's rates."""
        pr = self.problem
        if self.radar is not None:
            self.radar.now = t
        u = np.empty(self.n)
        u[pr.roles["leaders"]] = pr.leader_input.value(t)
        u[pr.roles["followers"]], state_dot = pr.controller.law(t, p, v, a, state, pr.exact_view(graph))
        return pr.limits.apply(u + self.extra, a), state_dot

    def piece(self, a: float, b: float):
        """The right-hand side on ``[a, b)``: the ``ode`` backend's own where nothing is added to it."""
        if self.radar is None and not self.extra.any():
            return self.problem.piece(a, b)
        return self.problem.piece(a, b, self.controls)

    def check(self, t: float, y: np.ndarray) -> str | None:
        """Why the run diverged at ``t`` [s] (the ``ode`` backend's check)."""
        X, _ = self.problem.split(y)
        return divergence(
            t,
            self.problem.spacing_errors(X),
            self.problem.follower_ids,
            self.scenario.metrics.divergence_threshold,
            quantity="spacing error",
            unit="m",
            field="metrics.divergence_threshold",
        )

    def _record(self, t: float, y: np.ndarray) -> None:
        X, state = self.problem.split(y)
        graph = self.problem.timeline.graph_at(t)
        self.rec_t.append(t)
        self.rec_y.append(y.copy())
        self.rec_u.append(self.controls(t, X[:, 0], X[:, 1], X[:, 2], state, graph)[0])
        self.rec_gap.append(self.radar_gaps(t, X[:, 0]))
        self.touched = self.touched or bool(np.any(self.problem.gaps(X) <= 0))

    def _grid_after(self, t: float) -> float:
        """The first highway-env step time after ``t`` [s], on a record time where one is that close."""
        g = (np.floor(t / self.options.step + TIME_EPS) + 1) * self.options.step
        k = int(np.argmin(np.abs(self.records - g)))
        return float(self.records[k]) if abs(self.records[k] - g) < TIME_EPS else float(g)

    def advance(self, t_to: float, progress: Progress | None = None) -> None:
        """Run from :attr:`t` to ``t_to`` [s] (at most the scenario's end), one highway-env step at a time.

        A step that ends off highway-env's grid (``t_to`` between two grid
        times) is a shorter road step; the next starts back on the grid.
        """
        t_to = min(t_to, self.scenario.duration)
        start = time.perf_counter()
        while self.status == RunStatus.SUCCEEDED and self.t < t_to - TIME_EPS:
            a = self.t
            b = min(self._grid_after(a), t_to)
            self._cut_ins(a)
            self.sense(a)
            self._integrate(a, b, progress)
            if self.status != RunStatus.SUCCEEDED:
                break
            self._move_road(b, b - a)
        self.loop_s += time.perf_counter() - start

    def _integrate(self, a: float, b: float, progress: Progress | None) -> None:
        integ = self.scenario.integrator
        rec = self.records[(self.records > a + TIME_EPS) & (self.records <= b + TIME_EPS)]
        stops = np.unique(np.append(rec, b))
        res = integrate(
            self.piece,
            (a, b),
            self.y,
            stops,
            method="rk4",
            step=integ.step,
            breakpoints=[c for c in self.problem.breakpoints if a < c < b],
            check=self.check,
            substeps=self.substeps,
        )
        for t, y in zip(res.t, res.y, strict=True):
            if np.any(np.abs(rec - t) < TIME_EPS):
                self._record(float(t), y)
                if progress is not None:
                    try:
                        progress(float(t))
                    except RunStopped as exc:
                        self.status, self.message = RunStatus.CANCELLED, str(exc)
                        return
        if res.status != RunStatus.SUCCEEDED:
            self.status, self.message = res.status, res.message
            log.warning("%s", res.message)
            return
        self.y, self.t = res.y[-1], b

    def _move_road(self, t: float, dt: float) -> None:
        """Put the members where their model is at ``t`` [s] and step highway-env's road by ``dt`` [s]."""
        X, _ = self.problem.split(self.y)
        road, ids = self.road, self.problem.ids
        fronts = X[:, 0] + self.offset
        for member, s, v, L in zip(road.members, fronts, X[:, 1], self.lengths, strict=True):
            member.target_s, member.target_v = float(s - L / 2), float(v)
        road.act()
        road.step(dt)
        self.steps += 1
        crashed = np.array([m.crashed for m in road.members])
        if crashed.any():
            self.found.note("collision", t, crashed, np.zeros(self.n), ids, "highway-env reported a collision")
            self.crashed.update(ids[k] for k in np.flatnonzero(crashed))
        ends = np.array([self.route.end(int(j)) for j in self.hw_lanes])
        past = np.flatnonzero(fronts > ends)
        if past.size:
            self.status = RunStatus.FAILED
            self.message = (
                f"member(s) {[ids[k] for k in past]} reached the end of the highway-env road at t = {t:.6g} s "
                f"(highway.length = {self.route.length:g} m)"
            )
            log.warning("%s", self.message)
        if self.keep_frames and self.steps % self.options.animation.every == 0:
            self.frames.append(self.frame())

    def _cut_ins(self, t: float) -> None:
        """Put the cut-ins due by ``t`` [s] beside their gaps, heading for the platoon's lane."""
        pr = self.problem
        X, _ = pr.split(self.y)
        while self.pending and self.pending[0].t <= t + TIME_EPS:
            cut = self.pending.pop(0)
            j = pr.ids.index(cut.ahead_of)
            k = int(pr.roles["ahead"][np.flatnonzero(pr.roles["followers"] == j)[0]])
            middle = (X[k, 0] - self.lengths[k] + X[j, 0]) / 2 + self.offset
            lane = int(self.hw_lanes[j])
            beside = lane - 1 if cut.side == "left" else lane + 1
            speed = float(X[j, 1]) if cut.speed is None else cut.speed
            car = add_background(self.road, self.route, beside, middle, speed, speed)
            car.enable_lane_change = False
            car.target_lane_index = (*car.lane_index[:2], lane)
            self.cut_in_events.append({"t_s": t, "ahead_of": cut.ahead_of, "side": cut.side, "speed_mps": speed})
            log.info("t = %.6g s: a background vehicle cuts in ahead of %s", t, cut.ahead_of)

    # -- what the run shows ----------------------------------------------------------------------------------

    def state(self) -> EpisodeState:
        X, _ = self.problem.split(self.y)
        gap = self.radar_gaps(self.t, X[:, 0])
        collided = self.touched or any(e["condition"] == "collision" for e in self.found.entries())
        return EpisodeState(self.t, X[:, 0].copy(), X[:, 1].copy(), X[:, 2].copy(), gap, collided)

    def frame(self) -> np.ndarray:
        """highway-env's picture of the road now, centred on the first platoon's middle member."""
        spec = self.options.animation
        if self.camera is None:
            self.camera = Camera(spec.size, spec.scaling)
        first = [self.problem.ids.index(v) for v in next(iter(self.scenario.platoons.values()))]
        centre = self.road.members[first[len(first) // 2]].position
        return self.camera.frame(self.road, centre, f"t = {self.t:.1f} s")

    def result(self) -> RunResult:
        """What the run recorded, packed as every platoon backend packs it, the animation attached."""
        hw = self.options
        extra = {
            "rk4_max_stable_step_s": self.safe_step,
            "highway_step_s": hw.step,
            "highway_steps": self.steps,
            "highway_loop_s": self.loop_s,
            "road_length_m": self.route.length,
            "background_vehicles": len(self.road.background),
            "cut_ins": self.cut_in_events,
            "highway_collisions": sorted(self.crashed),
        }
        attachments = {}
        if self.frames:
            fps = hw.animation.fps or hw.simulation_frequency / hw.animation.every
            attachments["animation.gif"] = animation.gif(self.frames, fps)
            video = animation.mp4(self.frames, fps) if hw.animation.mp4 else None
            if video is not None:
                attachments["animation.mp4"] = video
            extra.update(animation_frames=len(self.frames), animation_fps=fps)
        t, y, u = np.array(self.rec_t), np.array(self.rec_y), np.array(self.rec_u)
        found = copy.deepcopy(self.found)
        result = package(self.problem, t, y, self.status, self.message, extra, u=u, found=found)
        result.trajectory.columns["gap"] = np.array(self.rec_gap)
        result.attachments.update(attachments)
        return result


def simulate(problem: PlatoonProblem, progress: Progress | None = None) -> RunResult:
    """Run an assembled platoon scenario on a highway-env road (module docstring).

    Raises
    ------
    StepSizeError
        Before starting, for an RK4 step outside the stability region.
    ScenarioError
        Before starting, when ``highway.length`` does not hold the platoon.
    """
    run = HighwayRun(problem, frames=problem.scenario.highway.animation.enabled)
    run.advance(problem.scenario.duration, progress)
    return run.result()


class HighwayEpisode:
    """A highway run advanced from outside (:class:`platoon.backends.episode.Episode`)."""

    def __init__(self, problem: PlatoonProblem, seed: int | None = None) -> None:
        self.run: HighwayRun | None = HighwayRun(problem, seed)

    def _open(self) -> HighwayRun:
        if self.run is None:
            raise RuntimeError("the episode is closed")
        return self.run

    def state(self) -> EpisodeState:
        return self._open().state()

    def advance(self, t_to: float, extra: np.ndarray) -> EpisodeState:
        run = self._open()
        run.extra = np.asarray(extra, dtype=float).reshape(run.n)
        run.advance(t_to)
        return run.state()

    def frame(self) -> np.ndarray:
        return self._open().frame()

    def result(self) -> RunResult:
        return self._open().result()

    def close(self) -> None:
        self.run = None


def open_episode(problem: PlatoonProblem, seed: int | None = None) -> HighwayEpisode:
    """An episode of ``problem`` on a highway-env road; ``seed`` seeds the background traffic (None: the
    scenario's ``highway.traffic.seed``)."""
    return HighwayEpisode(problem, seed)
