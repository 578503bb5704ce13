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

The radar is read where its reading is used: every member at a recorded
step (the ``gap`` column); the members off the cooperative law, or about to
leave it, whose ACC drives on it; and the followers whose radar gap can
differ from the model's at all, those whose predecessor is in another lane
of the route or within :data:`LANE_MARGIN` of one (:func:`_observed`).
Within one lane SUMO's gap is the difference of two lane positions that
advance exactly as the odometers do, which the position check compares
with the model every step already; the radar check therefore sees every
step's disagreement, at a few reads per step instead of one per member.

Each follower is in one of three modes. *Cooperative*: the scenario's control
law. *Fallback*: no path to its leader, or the vehicle ahead is not
cooperative; it follows on its radar with the ACC of
:mod:`platoon.controllers.acc`, its desired gap opening from the gap it had
at ``fallback.open_rate``, so that the platoon loosens instead of braking
hard. *Closing*: a path is back; the desired gap closes towards the
formation's at ``fallback.close_rate``, and the follower rejoins once its
spacing error and relative speed are within ``fallback.join_error`` and
``fallback.join_speed``, so that the cooperative law never starts from an
error it would answer with a saturated command. Every switch blends the
command from the vehicle's acceleration at the switch over
``fallback.blend_time``, and every command passes the vehicle's limits.
The law's own states (the thesis's coupling weights xi_i) hold still outside
the cooperative mode and resume from their held values: they estimate the
follower's own lag against the leader's model, which an outage does not
change, and a rejoin within the join bounds gives them no error to wind up on.
"""

from __future__ import annotations

import bisect
import itertools
import logging
import time
from functools import cached_property, partial

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.kernel import (
    A_SWITCH,
    ALLOWED,
    BEHIND,
    CAPPED,
    FORMATION_0,
    FORMATION_1,
    GAP_SWITCH,
    HEADWAY,
    OFF,
    RADAR_GAP,
    RADAR_P,
    RADAR_SPEED,
    RATE_SWITCH,
    ROWS,
    T_SWITCH,
    V_REF,
    Supervision,
)
from platoon.apps.platoon.kernel import CLOSING as CLOSING_ROW
from platoon.apps.platoon.linear import ExponentialSplit
from platoon.apps.platoon.safety import ViolationLog
from platoon.apps.platoon.v2v import TIME_EPS, LossModel, V2VChannel
from platoon.backends.sumo.limits import SpeedGovernor
from platoon.backends.sumo.networks import Network, road_path
from platoon.backends.sumo.world import SumoWorld
from platoon.backends.toolkit import divergence
from platoon.controllers.acc import HeadwayACC, string_stable_headway
from platoon.controllers.neighbours import NeighbourView, ReceivedNeighbours
from platoon.controllers.radar import RADAR_RANGE
from platoon.core.expint import Fallback
from platoon.core.graph import CommGraph
from platoon.core.integrate import RHS, Substeps, integrate
from platoon.core.jit import njit
from platoon.core.packing import joined, padded
from platoon.errors import RunDiverged, SimulatorError
from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

# [m] A pair this close to a lane boundary is read as if it straddled it: SUMO may put a vehicle at a
# lane's very end on the next lane, and its odometer and lane position may round apart there.
LANE_MARGIN = 1.0


COOPERATIVE, FALLBACK, CLOSING = 0, 1, 2
MODES = ("cooperative", "fallback", "closing")
BLEND_OR_CAP = "blend_or_road_cap"
"""Why the on-board loop ran RK4 instead of ETDRK4 where :class:`platoon.core.expint.Fallback` does not count it:
a member blending after a switch, or a road limit capping a leader (:attr:`Bridge.rk4_instead`)."""


def cut_off(problem: PlatoonProblem, graph: CommGraph) -> np.ndarray:
    """Which vehicles have no path to their leader under ``graph``, (n,) bool."""
    unreachable = set(graph.unreachable_from(problem.leader_ids))
    return np.array([vid in unreachable for vid in problem.ids])


def member_odometers(world: SumoWorld, ids: list[str], index: dict[str, int], t: float) -> np.ndarray:
    """Every member's distance driven since departure [m] at ``t`` [s]; ``index`` maps each id to its place.

    Raises
    ------
    SimulatorError
        When a member left the simulation in the last step (arrived, teleporting or removed), naming it
        and quoting SUMO: a member off the road is a failed run.
    """
    gone = sorted((v for v in world.left() if v in index), key=index.__getitem__)
    if not gone:
        try:
            return world.odometers(ids)
        except world.errors:
            # Removed outside SUMO's step, so in none of its lists: the one case that needs the id list.
            gone = world.missing(ids)
            if not gone:
                raise
    said = world.sumo_said()
    raise SimulatorError(
        f"member(s) {gone} left the simulation at t = {t:.6g} s (end of route or removed by SUMO)"
        + (f": {said}" if said else "")
    )


@njit(cache=True)
def _landed(depart, odometers, y, p_obs, off):
    """SUMO's position of every member, ``p_obs = depart + odometers`` [m], its distance from its model's
    ``off = |p_obs - y[:n]|`` [m], then ``y[:n] = p_obs``, in one pass; returns the largest distance (NaN where
    one is, as ``np.max`` takes it)."""
    worst, nan = -np.inf, False
    for j in range(p_obs.size):
        p = depart[j] + odometers[j]
        d = abs(p - y[j])
        p_obs[j], off[j], y[j] = p, d, p
        nan |= d != d
        worst = max(worst, d)
    return np.nan if nan else worst


@njit(cache=True)
def _lane_ordinal(position, starts, lap):
    """Which lane of a route whose lanes start at ``starts`` [m] within a lap of ``lap`` [m] holds the route
    position ``position`` [m], counted along the whole route (every lap)."""
    laps = np.floor(position / lap)
    return laps * starts.size + np.searchsorted(starts, position - laps * lap, side="right")


@njit(cache=True)
def _changes_lane(p, members, ahead, starts, lap, margin, out):
    """Into ``out``: whether each of ``members`` has its front on another lane of the route than its
    predecessor ``ahead[member]``, either taken ``margin`` [m] towards the other (positions ``p`` [m])."""
    for q in range(members.size):
        # Indices read from arrays are taken unsigned: a signed one costs a test for a negative index.
        j = np.uint64(members[q])
        out[j] = _lane_ordinal(p[j] - margin, starts, lap) != _lane_ordinal(
            p[np.uint64(ahead[j])] + margin, starts, lap
        )


@njit(cache=True)
def _changes_lanes(p, members, bounds, starts, counts, laps, ahead, margin, out):
    """:func:`_changes_lane` for every lane index at once: lane ``g``'s members ``members[bounds[g]:bounds[g +
    1]]``, its route's lane starts ``starts[g, :counts[g]]`` [m] and lap ``laps[g]`` [m] (one call a step, not one
    a lane)."""
    for g in range(laps.size):
        lane = members[bounds[g] : bounds[g + 1]]
        _changes_lane(p, lane, ahead, starts[g, : counts[g]], laps[g], margin, out)


@njit(cache=True)
def _observed(depart, odometers, y, p_obs, off, other, members, bounds, starts, counts, laps, ahead, margin, acc):
    """A step's observation between records in one call (one code path of its own after SUMO's step, where
    each numpy function's first call costs 5 to 10 us): :func:`_landed`, then the members whose radar to read,
    the followers whose radar gap can differ from the model's now (``other`` (n,) bool: their predecessor
    drives another lane index; :func:`_changes_lanes` on the rest) and those ``acc`` (n,) bool (empty: none);
    returns the largest distance, those members' indices and a gap of NaN for every member [m]."""
    worst = _landed(depart, odometers, y, p_obs, off)
    read = other.copy()
    _changes_lanes(p_obs, members, bounds, starts, counts, laps, ahead, margin, read)
    if acc.size:
        read |= acc
    return worst, np.flatnonzero(read), np.full(p_obs.size, np.nan)


@njit(cache=True)
def _speeds(y, p_obs, dt):
    """``np.maximum((y[:n] - p_obs) / dt, 0.0)`` [m/s], entry for entry: NaN kept, -0.0 made 0.0."""
    out = np.empty(p_obs.size)
    for j in range(p_obs.size):
        v = (y[j] - p_obs[j]) / dt
        out[j] = v if v > 0.0 or v != v else 0.0
    return out


def closing_profile(
    distance: np.ndarray, since: np.ndarray, rate: np.ndarray, settle: float
) -> tuple[np.ndarray, np.ndarray]:
    """What is left of ``distance`` [m] to close ``since`` [s] the closing began, and how fast it shrinks [m/s].

    The gap closes at ``rate`` until it is ``rate * settle`` from its target, then
    exponentially with time constant ``settle`` [s]: the approach slows down as it
    arrives, so that the ACC behind it does not overshoot into the vehicle ahead.
    """
    distance = np.maximum(distance, 0.0)
    knee = rate * settle
    linear = np.maximum(distance - knee, 0.0) / np.maximum(rate, 1e-12)  # [s] spent at the full rate
    start = np.minimum(distance, knee)
    after = np.maximum(since - linear, 0.0)
    left = np.where(since < linear, distance - rate * since, start * np.exp(-after / settle))
    return left, np.where(since < linear, rate, left / settle)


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

    Parameters
    ----------
    problem
        The assembled platoon.
    governor
        The road's speed caps, when ``sumo.road.limits`` is on.
    net
        The network the route lies on, for the lane boundaries where a radar
        gap can differ from the model's; without it every radar is read every step.

    Attributes
    ----------
    y : ndarray
        The members' flat state (:class:`PlatoonProblem`'s layout); its
        positions are SUMO's after each :meth:`observe`.
    gap : (n,) ndarray
        The radar gap of each member at the last observation [m] (NaN: nothing
        ahead, or not read then: every member is read at a recorded step).
    mode : (n,) ndarray of int
        Each member's mode now: :data:`COOPERATIVE`, :data:`FALLBACK` or :data:`CLOSING` (leaders: cooperative).
    events : list of dict
        Every switch of mode, with its time and reason.
    mismatch_m : float
        The largest distance between SUMO's position of a member and its model's so far [m].
    radar_mismatch_m : float
        The largest difference between a member's radar gap to its predecessor and the model's gap [m].
    governor : SpeedGovernor or None
        The road's speed caps on the leaders (:mod:`platoon.backends.sumo.limits`).
    overspeed_mps : float
        The most any member has been above its lane's limit so far [m/s] (negative: always below).
    found : ViolationLog
        What the bridge saw: members SUMO put elsewhere than their model, radars that disagree.
    onboard_s : float
        Wall time spent in the on-board loops [s].
    rk4_instead : int
        With ETDRK4: how many of its steps the on-board loop ran with RK4 instead, where a member blended after
        a switch or a road limit capped a leader (:meth:`_split_holds`; steps a limit or fast weights took
        with RK4 are counted by its :class:`platoon.core.expint.Fallback`).
    extra : (n,) ndarray or None
        An agent's input added to every member's command before its limits [m/s^2]
        (:mod:`platoon.backends.sumo.episode`); None adds nothing.
    """

    def __init__(
        self, problem: PlatoonProblem, governor: SpeedGovernor | None = None, net: Network | None = None
    ) -> None:
        sc = problem.scenario
        self.problem = problem
        self.governor = governor
        self.ids = sc.ids
        self.n = problem.n_vehicles
        fb = self.spec = sc.fallback
        headway = string_stable_headway(problem.fleet.tau, fb.k_gap, fb.k_speed, fb.headway)
        self.acc = HeadwayACC(headway, fb.standstill, fb.k_gap, fb.k_speed, fb.max_accel, fb.max_brake)
        self.channel = v2v_channel(problem)
        self.y = problem.initial_state()
        X0, _ = problem.split(self.y)
        self.depart = X0[:, 0].copy()
        self.depart_speed = X0[:, 1].copy()
        self.p_obs = self.depart.copy()
        self._off = np.zeros(self.n)
        self._nobody = np.zeros(0, dtype=bool)
        self.index = {vid: j for j, vid in enumerate(self.ids)}
        self.graph = problem.timeline.initial
        self.mode = np.full(self.n, COOPERATIVE)
        # Kept by _switch, the only writer of mode and t_switch: asked at every step, cheaper than the arrays.
        self._anyone_off = False
        self._last_switch = -np.inf
        self.t_switch = np.full(self.n, -np.inf)
        self.a_switch = np.zeros(self.n)
        self.gap_switch = np.zeros(self.n)
        self.rate_switch = np.zeros(self.n)
        self.gap = np.full(self.n, np.nan)
        self.radar_t = 0.0
        self.radar_gap = np.full(self.n, np.nan)
        self.radar_speed = np.zeros(self.n)
        self.radar_p = np.zeros(self.n)
        self.events: list[dict] = []
        self.mismatch_m = 0.0
        self.radar_mismatch_m = 0.0
        self.overspeed_mps = -np.inf
        self.found = ViolationLog()
        self.onboard_s = 0.0
        self.rk4_instead = 0
        # An agent's input on top of every member's (n,) [m/s^2], before the limits; None: none (simulate).
        self.extra: np.ndarray | None = None
        self._cut: dict[int, tuple[np.ndarray, bool]] = {}
        ro = problem.roles
        self._levels = [ro["followers"][ro["rank"] == r] for r in np.unique(ro["rank"])]
        self._ahead = np.arange(self.n)
        self._ahead[ro["followers"]] = ro["ahead"]
        self._platoon = np.full(self.n, -1)
        self._platoon[ro["followers"]] = ro["platoon"]
        self._views: dict[int, NeighbourView] = {}
        self.breaks = problem.breakpoints
        fol = problem.roles["followers"]
        self._follower_pos = np.full(self.n, -1)
        self._follower_pos[fol] = np.arange(fol.size)
        # Each follower's predecessor id; None for a leader, which no radar reading can equal.
        self._names = np.array(self.ids, dtype=object)
        self._pred_ids = np.full(self.n, None, dtype=object)
        self._pred_ids[fol] = [self.ids[j] for j in ro["ahead"]]
        # Once here: the problem builds its id lists anew on each access.
        self._follower_names = [self.ids[j] for j in fol]
        self._other_lane, self._lanes = self._lane_groups(net)
        # Only a law that feeds its predecessor's command forward pays for the commands in every packet.
        self._sends_commands = bool(getattr(problem.controller, "reads_commands", False))
        if self.channel is not None:
            self.channel.prime(
                X0, self.controls(0.0, *X0.T, self.y[3 * self.n :], self.graph)[0] if self._sends_commands else None
            )
        self.exponential = self._exponential()

    def _lane_groups(self, net: Network | None) -> tuple[np.ndarray, tuple | None]:
        """The followers whose predecessor drives another lane index, (n,) bool; and, per lane index that both
        members of a pair drive, those followers and the route laid out for that lane, packed as
        :func:`_changes_lanes` reads them (None without ``net``)."""
        sc, ro = self.problem.scenario, self.problem.roles
        lanes = np.array([sc.sumo.lane if v.lane is None else v.lane for v in sc.vehicles])
        fol = ro["followers"]
        same = lanes[fol] == lanes[ro["ahead"]]
        other = np.zeros(self.n, dtype=bool)
        other[fol[~same]] = True
        if net is None:
            return other, None
        members, paths = [], []
        for lane in np.unique(lanes[fol[same]]):
            members.append(fol[same & (lanes[fol] == lane)])
            paths.append(road_path(net, sc.sumo.route, int(lane)))
        starts, counts = padded([path.starts for path in paths], 1)
        members, bounds = joined(members)
        laps = np.array([path.lap for path in paths], dtype=float)
        return other, (members.astype(np.int64), bounds, starts, counts[:, 0], laps)

    def observe(self, world: SumoWorld, t: float, everyone: bool = False) -> None:
        """Read the world at ``t`` [s]: SUMO's positions (the truth), the radar, the graph and who falls back.

        ``everyone``: read every member's radar (a recorded step); otherwise
        only the readings something uses now (module docstring).

        Raises
        ------
        SimulatorError
            When a member left the simulation in the last step, naming it and quoting SUMO.
        """
        odometers = member_odometers(world, self.ids, self.index, t)
        n, pr = self.n, self.problem
        # The graph and the modes, not the positions, say who drives on the radar from here.
        self.graph = pr.timeline.graph_at(t)
        acc = self._acc_members()
        off = self._off
        if everyone or self._lanes is None:
            worst = _landed(self.depart, odometers, self.y, self.p_obs, off)
            rows, self.gap = np.arange(n), np.full(n, np.nan)
        else:
            lanes = (self._other_lane, *self._lanes, self._ahead, LANE_MARGIN, self._nobody if acc is None else acc)
            worst, rows, self.gap = _observed(self.depart, odometers, self.y, self.p_obs, off, *lanes)
        self.mismatch_m = max(self.mismatch_m, worst)
        tol = pr.scenario.metrics.mismatch_tol
        if not worst <= tol:  # NaN included: the log notes the finite entries past it
            self.found.note("mismatch", t, off > tol, off, self.ids, "SUMO put it {worst:.3g} m from its model")
        if rows.size:
            # Only here: the ACC's members below are among the rows read.
            ahead = np.full(n, "", dtype=object)
            self.gap[rows], ahead[rows] = world.leaders(self._names[rows], RADAR_RANGE)
            self._check_radar(t, rows, ahead[rows])
        if self.governor is not None:
            self._check_speed(t)
        self._switch(t)
        if acc is not None and acc.any():
            # The ACC's reading for the members that may drive on it until the next observation; the others'
            # entries go stale and are never used (their mode is cooperative).
            X, _ = self.problem.split(self.y)
            index = self.index
            mine = np.flatnonzero(acc)
            self.radar_t = t
            self.radar_gap[mine], self.radar_p[mine] = self.gap[mine], self.p_obs[mine]
            self.radar_speed[mine] = [
                X[index[a], 1] if a in index else (world.speed(a) if a else 0.0) for a in ahead[mine]
            ]

    def _acc_members(self) -> np.ndarray | None:
        """The members that may drive on their radar after this observation's switch, (n,) bool; None where
        no member is off the law and none is cut off under the graph in force (the steady state).

        Every follower of a platoon where a follower is cut off under the graph
        in force or not cooperative: :meth:`_switch` moves only those, so each
        of them has its reading at its switch and on every step after it.
        """
        cut, anyone = self._cut_under(self.graph)
        if not self._anyone_off and not anyone:
            return None
        off = cut | self.fallback
        fol = self.problem.roles["followers"]
        platoon = self._platoon[fol]
        hit = np.bincount(platoon, weights=off[fol], minlength=platoon.max() + 1) > 0
        out = np.zeros(self.n, dtype=bool)
        out[fol] = hit[platoon]
        return out

    def _cut_under(self, graph: CommGraph) -> tuple[np.ndarray, bool]:
        """Which vehicles have no path to their leader under ``graph``, (n,) bool, and whether any has none
        (both computed once per graph: asked at every step)."""
        key = id(graph)
        if key not in self._cut:
            cut = cut_off(self.problem, graph)
            self._cut[key] = cut, bool(cut.any())
        return self._cut[key]

    def _check_radar(self, t: float, rows: np.ndarray, ahead: np.ndarray) -> None:
        """Compare the radar gap of the members read, ``rows``, with the model's where it sees their predecessor.

        ``ahead`` (rows.size,) holds the id each radar sees.
        """
        sees = rows[ahead == self._pred_ids[rows]]
        if not sees.size:
            return
        X, _ = self.problem.split(self.y)
        diff = np.abs(self.gap[sees] - self._model_gaps(X)[sees])
        self.radar_mismatch_m = max(self.radar_mismatch_m, float(diff.max()))
        tol = self.problem.scenario.metrics.mismatch_tol
        detail = "radar gap {worst:.3g} m from the model's"
        self.found.note("mismatch", t, diff > tol, diff, self._names[sees], detail)

    def _check_speed(self, t: float) -> None:
        """The leaders' allowed speeds from here, and every member's speed against its lane's limit."""
        n = self.n
        worst = self.governor.check(t, self.y[:n], self.y[n : 2 * n], self.found, self.ids)
        self.overspeed_mps = max(self.overspeed_mps, worst)

    @property
    def fallback(self) -> np.ndarray:
        """Who does not run the cooperative law now (fallback or closing), (n,) bool."""
        return self.mode != COOPERATIVE

    def _switch(self, t: float) -> None:
        """Move followers between the modes (module docstring), platoon by platoon from the front."""
        cut, anyone = self._cut_under(self.graph)
        if not self._anyone_off and not anyone:
            return
        fb, pr = self.spec, self.problem
        X, _ = pr.split(self.y)
        v, a = X[:, 1], X[:, 2]
        error = np.zeros(self.n)
        error[pr.roles["followers"]] = np.abs(pr.spacing_errors(X))
        gap = np.where(np.isnan(self.gap), self._model_gaps(X), self.gap)
        # How hard the cooperative law would pull each follower away from its acceleration now.
        jolt = np.abs(self._cooperative(t) - a)
        mode = self.mode.copy()
        for idx in self._levels:
            # Behind a vehicle that falls back, a follower falls back too: its slot assumes the vehicle ahead
            # holds its own. Behind one that closes up it may close up as well, and rejoin once that one has.
            ahead = mode[self._ahead[idx]]
            need = cut[idx] | (ahead == FALLBACK)
            now = mode[idx]
            near = (error[idx] <= fb.join_error) & (np.abs(v[idx] - v[self._ahead[idx]]) <= fb.join_speed)
            ready = near & (ahead == COOPERATIVE) & (jolt[idx] <= fb.join_accel)
            mode[idx] = np.select(
                [need, now == FALLBACK, (now == CLOSING) & ready], [FALLBACK, CLOSING, COOPERATIVE], now
            )
        changed = np.flatnonzero(mode != self.mode)
        if changed.size == 0:
            return
        # The followers that open (or close) their gaps at once share the rate, so that the last of them
        # changes speed by fallback.open_rate (close_rate) at most, not by the sum of every share.
        platoons = self._platoon.clip(0)
        opening = np.bincount(platoons, weights=mode == FALLBACK, minlength=platoons.max() + 1)
        closing = np.bincount(platoons, weights=mode == CLOSING, minlength=platoons.max() + 1)
        for j in changed:
            event = {"t_s": t, "vehicle": self.ids[j], "mode": MODES[mode[j]]}
            if mode[j] == FALLBACK:
                event["reason"] = "no path to its leader" if cut[j] else "the vehicle ahead is on fallback"
                self.rate_switch[j] = fb.open_rate / opening[platoons[j]]
            elif mode[j] == CLOSING:
                event["reason"] = "a path to its leader is back: closing to its formation gap"
                self.rate_switch[j] = fb.close_rate / closing[platoons[j]]
            else:
                dv = abs(v[j] - v[self._ahead[j]])
                event["reason"] = f"rejoined within {error[j]:.2g} m and {dv:.2g} m/s of its slot"
            self.events.append(event)
            log.warning("t = %.6g s: %s switches to %s control", t, self.ids[j], MODES[mode[j]])
            self.t_switch[j], self.a_switch[j], self.gap_switch[j] = t, a[j], gap[j]
        self.mode = mode
        self._anyone_off, self._last_switch = bool(np.any(mode != COOPERATIVE)), t

    def _cooperative(self, t: float) -> np.ndarray:
        """Every member's command under the control law at ``t`` [s], on the state observed then."""
        X, state = self.problem.split(self.y)
        return self.problem.law(t, X[:, 0], X[:, 1], X[:, 2], state, self.view(self.graph))[0]

    def _model_gaps(self, X: np.ndarray) -> np.ndarray:
        """Each follower's bumper gap to its predecessor by the model [m], (n,) (NaN for leaders)."""
        out = np.full(self.n, np.nan)
        out[self.problem.roles["followers"]] = self.problem.gaps(X)
        return out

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
        """Every member's commanded acceleration in its mode, blended after a switch, within its limits."""
        u, state_dot = self.problem.law(t, p, v, a, state, self.view(graph), self.extra)
        if self.governor is not None and self.governor.active:
            u = self.problem.limits.apply(self.governor.cap(u, v), a)
        since = t - self.t_switch
        fb = self.spec
        blending = since < fb.blend_time
        off = self.fallback
        if not off.any() and not blending.any():
            return u, state_dot
        if off.any():
            u = np.where(off, self._fallback_command(t, p, v, since), u)
            # Outside the cooperative mode the law's states hold still.
            fol = self.problem.roles["followers"]
            state_dot = np.where(np.tile(off[fol], self.problem.controller.state_size), 0.0, state_dot)
        beta = np.clip(since / fb.blend_time, 0.0, 1.0) if fb.blend_time > 0 else 1.0
        u = np.where(blending, self.a_switch + beta * (u - self.a_switch), u)
        return self.problem.limits.apply(u, a), state_dot

    def _fallback_command(self, t: float, p: np.ndarray, v: np.ndarray, since: np.ndarray) -> np.ndarray:
        """The ACC command of every member in the fallback or closing mode (the others' entries are unused)."""
        fb = self.spec
        # The radar's last reading, moved on by the vehicle ahead's and the member's own motion.
        gap = self.radar_gap + self.radar_speed * (t - self.radar_t) - (p - self.radar_p)
        settled = self.acc.equilibrium_gap(v)
        # Members that never switched have since = inf and a zero rate: their entries are unused.
        opened = self.gap_switch + self.rate_switch * np.minimum(since, 1e9)
        desired = np.minimum(settled, opened)
        rate = np.where(opened < settled, self.rate_switch, 0.0)
        closing = np.flatnonzero(self.mode == CLOSING)
        if closing.size:
            formation = self._formation_gaps(v)[closing]
            left, left_rate = closing_profile(
                self.gap_switch[closing] - formation, since[closing], self.rate_switch[closing], fb.close_time
            )
            desired[closing] = formation + left
            rate[closing] = -left_rate
        u = self.acc.command(np.nan_to_num(gap, nan=1e9), v, self.radar_speed, desired, rate)
        return np.where(np.isnan(gap), 0.0, u)

    def _formation_gaps(self, v: np.ndarray) -> np.ndarray:
        """The bumper gap each follower's formation slot asks for at its speed [m], (n,) (NaN for leaders)."""
        pr = self.problem
        fol = pr.roles["followers"]
        out = np.full(self.n, np.nan)
        out[fol] = pr.policy.front_gap(v[fol]) - pr.lengths[pr.roles["ahead"]]
        return out

    def piece(self, a: float, b: float) -> RHS:
        """The members' right-hand side on ``[a, b)``: the compiled kernel's, with the modes of the members
        off the law or blending and the road's caps carried into it (:meth:`supervision`), where the law has
        one; else :meth:`controls` on the numpy path."""
        if self.problem.kernel is None:
            return self.problem.piece(a, b, self.controls)
        view = self.view(self.problem.timeline.graph_at(a))
        return self.problem.piece(a, b, view=view, supervision=self.supervision(a), extra=self.extra)

    def supervision(self, t: float) -> Supervision | None:
        """The modes as the compiled kernel reads them from ``t`` [s] to the next observation, None where every
        member runs the law unchanged (none off it or still blending after a switch, no road limit capping a
        leader)."""
        fb, gov = self.spec, self.governor
        capped = gov is not None and gov.active
        if not capped and not self._anyone_off and not t - self._last_switch < fb.blend_time:
            return None
        rows = np.zeros((ROWS, self.n))
        rows[OFF], rows[CLOSING_ROW] = self.fallback, self.mode == CLOSING
        rows[T_SWITCH], rows[A_SWITCH], rows[GAP_SWITCH] = self.t_switch, self.a_switch, self.gap_switch
        rows[RATE_SWITCH], rows[RADAR_GAP] = self.rate_switch, self.radar_gap
        rows[RADAR_SPEED], rows[RADAR_P], rows[HEADWAY] = self.radar_speed, self.radar_p, self.acc.headway
        # Every spacing policy's front gap is affine in the follower's own speed.
        zero, one = self._formation_gaps(np.zeros(self.n)), self._formation_gaps(np.ones(self.n))
        rows[FORMATION_0], rows[FORMATION_1] = zero, one - zero
        if capped:
            lead = gov.leaders
            rows[CAPPED, lead] = 1.0
            rows[BEHIND, lead], rows[V_REF, lead], rows[ALLOWED, lead] = gov.behind, gov.v_ref, gov.allowed
        acc = self.acc
        knobs = [self.radar_t, acc.standstill, acc.k_gap, acc.k_speed, acc.max_accel, acc.max_brake]
        road = (gov.gain, gov.resume_accel) if gov is not None else (0.0, 0.0)
        return Supervision(rows, np.array([*knobs, fb.blend_time, fb.close_time, *road], dtype=float))

    @cached_property
    def substeps(self) -> Substeps | None:
        """Halves the on-board step where the pole bound asks (:class:`platoon.core.integrate.Substeps`)."""
        bound = self.problem.pole_bound()
        return None if bound is None else Substeps(bound)

    def _exponential(self) -> tuple[ExponentialSplit, Fallback] | None:
        """With ``integrator.method: etdrk4``: the split of the law on what communication delivers (its
        coefficients at ``integrator.step`` built now, before SUMO runs), and the fallback to RK4 where a limit
        binds; None with rk4."""
        integ = self.problem.scenario.integrator
        if integ.method != "etdrk4":
            return None
        split = ExponentialSplit(self.problem, self.view, held=self.channel is not None, step=integ.step)
        return split, Fallback(integ.fallback_step)

    def _split_holds(self, t: float, supervision: Supervision | None) -> bool:
        """Whether ETDRK4's split holds from ``t`` [s] to the next observation: every member on the law or on
        the fallback's ACC (whose rows :func:`platoon.apps.platoon.linear.linear_matrix` lays out), none blending
        after a switch (its command a weighted mean of two, the weight a ramp in time) and no road limit capping a
        leader. The fallback's ACC runs in the compiled kernel only: the numpy path runs RK4 there."""
        if supervision is None:
            return True
        if self.problem.kernel is None:
            return False
        gov = self.governor
        capped = gov is not None and gov.active
        return not capped and not t - self._last_switch < self.spec.blend_time

    def advance(self, t0: float, t1: float) -> None:
        """Run the on-board loops from ``t0`` to ``t1`` [s], stopping at graph, input and packet events.

        With ETDRK4, while every member runs the law or the fallback's ACC
        (none blending, no road limit capping a leader: :meth:`_split_holds`),
        the loops take exponential steps of ``integrator.step``, their linear
        part per graph and fallback set; otherwise, and always with RK4, RK4 steps
        of ``integrator.step`` (``integrator.fallback_step`` with ETDRK4), each
        re-checked against the closed-loop pole bound and sub-stepped where the
        coupling weights have moved the poles out of RK4's region (:attr:`substeps`).
        """
        start = time.perf_counter()
        integ = self.problem.scenario.integrator
        exponential, supervision = False, None
        if self.exponential is not None:
            supervision = self.supervision(t0)
            exponential = self._split_holds(t0, supervision)
            if not exponential:
                self.rk4_instead += max(round((t1 - t0) / integ.step), 1)
        # Sorted: a run with thousands of link events finds a step's own in two bisections, not a pass.
        inner = self.breaks[bisect.bisect_right(self.breaks, t0) : bisect.bisect_left(self.breaks, t1)]
        if exponential and supervision is None and self.channel is None and not inner:
            # The steady state: the whole stretch one ETDRK4 step that stands, taken in one compiled call.
            try:
                y = self.exponential[0].standing_step(round(t0, 12), round(t1, 12), self.y, integ.step)
            except (ArithmeticError, ValueError, np.linalg.LinAlgError):
                # Taken again the general way, where integrate turns the same error into the run's reason.
                y = None
            if y is not None:
                self.exponential[1].end()
                self._advanced(y, t0, t1, start)
                return
        cuts = [t0, *(self.channel.events_in(t0, t1) if self.channel is not None else []), t1]
        cuts = sorted({round(c, 12) for c in cuts})
        y = self.y
        for a, b in itertools.pairwise(cuts):
            if b - a < TIME_EPS:
                continue
            within = [c for c in inner if a < c < b]
            if exponential:
                split, fallback = self.exponential
                res = integrate(
                    partial(split.piece, supervision=supervision),
                    (a, b),
                    y,
                    [b],
                    method="etdrk4",
                    step=integ.step,
                    breakpoints=within,
                    fallback=fallback,
                    substeps=self.substeps,
                )
            else:
                h = integ.step if integ.method == "rk4" else integ.fallback_step
                res = integrate(
                    self.piece, (a, b), y, [b], method="rk4", step=h, breakpoints=within, substeps=self.substeps
                )
            if res.status == RunStatus.DIVERGED:
                raise RunDiverged(f"diverged in the on-board loop: {res.message}")
            if res.status != RunStatus.SUCCEEDED:
                raise SimulatorError(f"on-board loop: {res.message}")
            y = res.y[-1]
            if self.channel is not None:
                X, state = self.problem.split(y)
                sent = self.controls(b, *X.T, state, self.graph)[0] if self._sends_commands else None
                self.channel.at(b, X, sent)
        self._advanced(y, t0, t1, start)

    def _advanced(self, y: np.ndarray, t0: float, t1: float, start: float) -> None:
        """Keep the state ``y`` the on-board loops reached at ``t1`` [s], move the road's governor on from ``t0``,
        and count the wall time since ``start`` [s] (``time.perf_counter``)."""
        self.y = y
        if self.governor is not None:
            self.governor.advance(t0, t1)
        self.onboard_s += time.perf_counter() - start

    def command(self, world: SumoWorld, dt: float) -> None:
        """Speeds for the next SUMO step of ``dt`` [s] that land every member on its model's position."""
        # SUMO reads a negative speed as "hand the vehicle back to its own car following": a member at rest
        # whose model moves back by rounding (1e-14 m) would drive off on SUMO's model. A real reversal shows
        # as a mismatch at the next observation.
        world.set_speeds(self.ids, _speeds(self.y, self.p_obs, dt))

    def inputs(self, t: float) -> np.ndarray:
        """Every member's commanded acceleration at ``t`` [s], on the state observed then (for the record)."""
        X, state = self.problem.split(self.y)
        return self.controls(t, X[:, 0], X[:, 1], X[:, 2], state, self.graph)[0]

    def diverged(self, t: float) -> str | None:
        """Why the run diverged at ``t`` [s], if a cooperative follower's spacing error passed the threshold.

        A follower on the fallback opens its gap on purpose: its spacing error is no sign of divergence.
        """
        X, _ = self.problem.split(self.y)
        cooperative = self.mode[self.problem.roles["followers"]] == COOPERATIVE
        return divergence(
            t,
            np.where(cooperative, self.problem.spacing_errors(X), 0.0),
            self._follower_names,
            self.problem.scenario.metrics.divergence_threshold,
            quantity="spacing error",
            unit="m",
            field="metrics.divergence_threshold",
        )
