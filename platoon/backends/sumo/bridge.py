"""The bridge between SUMO and the members' on-board loops: what each member senses, runs and commands.

The bridge owns everything a member knows between two SUMO steps: its
position as SUMO's odometer reports it, its radar reading, whether it drives
cooperatively or on the local fallback, and the V2V packets it holds. Per
step it

1. observes the world (:meth:`Bridge.observe`): positions, radar gaps, the
   graph in force and who must fall back under it;
2. advances every member's on-board loop to the next step
   (:meth:`Bridge.advance`) at ``integrator.step`` with RK4, vectorised over
   all members: Eq. (6.1) under Eq. (6.2) and the scenario's control law on
   what communication delivers, or the ACC fallback;
3. commands SUMO's speeds (:meth:`Bridge.command`) so that SUMO's Euler
   position update lands each member exactly where its model is.
"""

from __future__ import annotations

import itertools
import logging
import time

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.v2v import TIME_EPS, LossModel, V2VChannel
from platoon.backends.sumo.world import SumoWorld
from platoon.backends.toolkit import divergence
from platoon.controllers.acc import HeadwayACC
from platoon.controllers.neighbours import NeighbourView, ReceivedNeighbours
from platoon.core.graph import CommGraph
from platoon.core.integrate import RHS, integrate
from platoon.errors import RunDiverged, SimulatorError
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

RADAR_RANGE = 250.0  # [m] how far ahead a member's radar sees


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


def v2v_channel(problem: PlatoonProblem) -> V2VChannel | None:
    """The run's V2V channel over every link of every graph of the timeline; None for ideal communication."""
    comm = problem.scenario.communication
    if comm.mode != "v2v":
        return None
    links = sorted({e for g in problem.timeline.graphs for e in g.weights})
    loss = comm.loss
    rng = np.random.default_rng(comm.seed)
    model = LossModel(loss.model, loss.p, loss.p_good_to_bad, loss.p_bad_to_good, loss.loss_good, loss.loss_bad, rng)
    return V2VChannel(problem.ids, links, comm.beacon_period, comm.delay, model, comm.extrapolate)


class Bridge:
    """Every member's on-board state and loop between SUMO steps, vectorised over all members.

    Attributes
    ----------
    y : ndarray
        The members' flat state (:class:`PlatoonProblem`'s layout); its
        positions are SUMO's after each :meth:`observe`.
    gap : (n,) ndarray
        The radar gap of each member at the last observation [m] (NaN: nothing ahead).
    fallback : (n,) ndarray of bool
        Who drives on the fallback now.
    events : list of dict
        Every switch between cooperative and fallback control, with its time and reason.
    mismatch_m : float
        The largest distance between SUMO's position of a member and its model's so far [m].
    onboard_s : float
        Wall time spent in the on-board loops [s].
    """

    def __init__(self, problem: PlatoonProblem) -> None:
        sc = problem.scenario
        self.problem = problem
        self.ids = sc.ids
        self.n = problem.n_vehicles
        fb = sc.fallback
        self.acc = HeadwayACC(fb.headway, fb.standstill, fb.k_gap, fb.k_speed, fb.max_accel, fb.max_brake)
        self.channel = v2v_channel(problem)
        self.y = problem.initial_state()
        X0, _ = problem.split(self.y)
        self.depart = X0[:, 0].copy()
        self.depart_speed = X0[:, 1].copy()
        self.p_obs = self.depart.copy()
        self.index = {vid: j for j, vid in enumerate(self.ids)}
        self.graph = problem.timeline.initial
        self.fallback = np.zeros(self.n, bool)
        self.gap = np.full(self.n, np.nan)
        self.radar_t = 0.0
        self.radar_gap = np.full(self.n, np.nan)
        self.radar_speed = np.zeros(self.n)
        self.radar_p = np.zeros(self.n)
        self.events: list[dict] = []
        self.mismatch_m = 0.0
        self.onboard_s = 0.0
        self._masks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._views: dict[int, NeighbourView] = {}
        self.breaks = problem.breakpoints
        fol = problem.roles["followers"]
        self._follower_pos = np.full(self.n, -1)
        self._follower_pos[fol] = np.arange(fol.size)
        if self.channel is not None:
            self.channel.prime(X0)

    def observe(self, world: SumoWorld, t: float) -> None:
        """Read the world at ``t`` [s]: SUMO's positions (the truth), the radar, the graph and who falls back."""
        present = world.present()
        gone = [v for v in self.ids if v not in present]
        if gone:
            said = world.sumo_said()
            raise SimulatorError(
                f"member(s) {gone} left the simulation at t = {t:.6g} s (end of route or removed by SUMO)"
                + (f": {said}" if said else "")
            )
        n = self.n
        self.p_obs = self.depart + world.odometers(self.ids)
        self.mismatch_m = max(self.mismatch_m, float(np.abs(self.p_obs - self.y[:n]).max()))
        self.y[:n] = self.p_obs
        self.gap, ahead = world.leaders(self.ids, RADAR_RANGE)
        self.graph = self.problem.timeline.graph_at(t)
        self._switch(t)
        if self.fallback.any():
            X, _ = self.problem.split(self.y)
            self.radar_t, self.radar_gap, self.radar_p = t, self.gap.copy(), self.p_obs.copy()
            index = self.index
            self.radar_speed = np.array(
                [X[index[a], 1] if a in index else (world.speed(a) if a else 0.0) for a in ahead]
            )

    def _switch(self, t: float) -> None:
        """Move members between cooperative and fallback control as the graph in force requires."""
        key = id(self.graph)
        if key not in self._masks:
            self._masks[key] = fallback_mask(self.problem, self.graph)
        now, cut = self._masks[key]
        for j in np.flatnonzero(now != self.fallback):
            mode = "fallback" if now[j] else "cooperative"
            event = {"t_s": t, "vehicle": self.ids[j], "mode": mode}
            if now[j]:
                event["reason"] = "no path to its leader" if cut[j] else "the vehicle ahead is on fallback"
            self.events.append(event)
            log.warning("t = %.6g s: %s switches to %s control", t, self.ids[j], mode)
        self.fallback = now

    def view(self, graph: CommGraph) -> NeighbourView:
        """What communication delivers under ``graph``: exact states, or the V2V packets held."""
        if self.channel is None:
            return self.problem.exact_view(graph)
        key = id(graph)
        if key not in self._views:
            idx, w = self.channel.active(graph)
            self._views[key] = ReceivedNeighbours(
                self.channel, idx, w, self._follower_pos, self.problem.roles["followers"]
            )
        return self._views[key]

    def controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every member's commanded acceleration: the control law, or the ACC fallback on the radar."""
        u, state_dot = self.problem.law(t, p, v, a, state, self.view(graph))
        if self.fallback.any():
            # The radar's last reading, moved on by the vehicle ahead's and the member's own motion.
            gap = self.radar_gap + self.radar_speed * (t - self.radar_t) - (p - self.radar_p)
            acc = np.where(np.isnan(gap), 0.0, self.acc.command(np.nan_to_num(gap, nan=1e9), v, self.radar_speed))
            u = np.where(self.fallback, acc, u)
            # A member on the fallback does not run its control law: the law's states hold still.
            fol = self.problem.roles["followers"]
            held = np.tile(self.fallback[fol], self.problem.controller.state_size)
            state_dot = np.where(held, 0.0, state_dot)
        return u, state_dot

    def piece(self, a: float, b: float) -> RHS:
        return self.problem.piece(a, b, self.controls)

    def advance(self, t0: float, t1: float) -> None:
        """Run the on-board loops from ``t0`` to ``t1`` [s], stopping at graph, input and packet events."""
        start = time.perf_counter()
        h = self.problem.scenario.integrator.step
        inner = [b for b in self.breaks if t0 < b < t1]
        cuts = [t0, *(self.channel.events_in(t0, t1) if self.channel is not None else []), t1]
        cuts = sorted({round(c, 12) for c in cuts})
        y = self.y
        for a, b in itertools.pairwise(cuts):
            if b - a < TIME_EPS:
                continue
            res = integrate(
                self.piece, (a, b), y, np.array([b]), method="rk4", step=h, breakpoints=[c for c in inner if a < c < b]
            )
            if res.status == RunStatus.DIVERGED:
                raise RunDiverged(f"diverged in the on-board loop: {res.message}")
            if res.status != RunStatus.SUCCEEDED:
                raise SimulatorError(f"on-board loop: {res.message}")
            y = res.y[-1]
            if self.channel is not None:
                X, _ = self.problem.split(y)
                self.channel.at(b, X)
        self.y = y
        self.onboard_s += time.perf_counter() - start

    def command(self, world: SumoWorld, dt: float) -> None:
        """Speeds for the next SUMO step of ``dt`` [s] that land every member on its model's position."""
        world.set_speeds(self.ids, (self.y[: self.n] - self.p_obs) / dt)

    def inputs(self, t: float) -> np.ndarray:
        """Every member's commanded acceleration at ``t`` [s], on the state observed then (for the record)."""
        X, state = self.problem.split(self.y)
        return self.controls(t, X[:, 0], X[:, 1], X[:, 2], state, self.graph)[0]

    def diverged(self, t: float) -> str | None:
        """Why the run diverged at ``t`` [s], if a spacing error passed the scenario's threshold."""
        X, _ = self.problem.split(self.y)
        return divergence(
            t,
            self.problem.spacing_errors(X),
            self.problem.follower_ids,
            self.problem.scenario.metrics.divergence_threshold,
            quantity="spacing error",
            unit="m",
            field="metrics.divergence_threshold",
        )
