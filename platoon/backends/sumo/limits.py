"""The road's limits as the platoon keeps to them: a speed cap on each leader, and the members' legal limits.

Every leader follows its reference input ``w_0(t)`` (the leader of
Eq. (6.6)) unless the road ahead of its platoon asks for less:

    u_0 = min(w_0(t) + r, k (v_allowed - v_0)),

where ``v_allowed`` is the lowest, over the platoon's members, of the
braking envelope (:meth:`RoadPath.envelope`) at the leader's comfortable
deceleration, read ``preview`` seconds ahead of each member: the tail keeps
to the limit it is in until it has left it, and the head slows down for a
curve or a lower limit early enough to arrive at it at the limit. The
preview (the leader's lag plus ``1 / k``) makes up for the time a
proportional cap lags a falling envelope. Followers inherit the cap through
the formation. Once past the limit, the leader returns to the speed it
would have had without the road, ``v_ref``: that of its own lag, Eq. (6.2)
``tau_0 a' + a = w_0``, driven by ``w_0`` alone, with
``r = min(k (v_ref - v_0), resume_accel)``; ``r`` is zero until the cap has
slowed the leader, so a road that never binds leaves the run as it was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.safety import ViolationLog
from platoon.backends.sumo.networks import Network, road_path
from platoon.backends.sumo.road import SAMPLE_M
from platoon.core.jit import njit
from platoon.core.packing import joined, padded

RESUME_TOL = 1e-3  # [m/s] a leader this far below its reference speed resumes it
LAGS_KEPT = 64  # on-board steps h whose lag factors e^(-h/tau) SpeedGovernor.advance keeps


@njit(cache=True)
def _sample(s, lap, wrap, size, spacing):
    """The index of route position ``s`` [m] in a profile of ``size`` samples ``spacing`` [m] apart
    (:meth:`RoadPath.sample`)."""
    s = s % lap if wrap else min(max(s, 0.0), lap)
    return min(max(int(s / spacing), 0), size - 1)


@njit(cache=True)
def _read_road(p, v, members, preview, platoon, lap, wrap, envelopes, row, legal, spacing, allowed, limits):
    """One lane's members at positions ``p`` [m] and speeds ``v`` [m/s] (n,): the braking envelope ``preview``
    [s] ahead of each, row ``row`` of ``envelopes``, lowers its platoon's entry of ``allowed`` [m/s]; its lane's
    limit where it is, from the profile ``legal``, goes into ``limits`` [m/s] (:meth:`SpeedGovernor.observe`).
    The profiles' samples lie ``spacing`` [m] apart (passed, not read: numba's cache would keep a constant of
    another module as it was compiled)."""
    size = envelopes.shape[1]
    for q in range(members.size):
        # Indices read from arrays are taken unsigned: a signed one costs a test for a negative index.
        j, r, m = np.uint64(members[q]), np.uint64(platoon[q]), np.uint64(row[q])
        k = np.uint64(_sample(p[j] + v[j] * preview[q], lap, wrap, size, spacing))
        allowed[r] = min(allowed[r], envelopes[m, k])
        limits[j] = legal[np.uint64(_sample(p[j], lap, wrap, legal.size, spacing))]


@njit(cache=True)
def _read_roads(
    p, v, members, preview, platoon, row, bounds, laps, wraps, envelopes, shapes, legal, sizes, spacing, allowed, limits
):
    """:func:`_read_road` for every lane driven at once (one call a step, not one a lane): lane ``g``'s members,
    previews, platoons and envelope rows at ``bounds[g]:bounds[g + 1]`` of ``members``, ``preview``, ``platoon``
    and ``row``, its lap ``laps[g]`` [m], whether it repeats ``wraps[g]``, its envelopes
    ``envelopes[g, :shapes[g, 0], :shapes[g, 1]]`` and its limits ``legal[g, :sizes[g]]`` [m/s]."""
    for g in range(laps.size):
        at, to = bounds[g], bounds[g + 1]
        envelope = envelopes[g, : shapes[g, 0], : shapes[g, 1]]
        _read_road(
            p,
            v,
            members[at:to],
            preview[at:to],
            platoon[at:to],
            laps[g],
            wraps[g],
            envelope,
            row[at:to],
            legal[g, : sizes[g]],
            spacing,
            allowed,
            limits,
        )


@njit(cache=True)
def _may_cap(v, leaders, v_ref, allowed, max_accel, step, gain, resume_tol, behind):
    """Into ``behind`` (R,): whether each leader is more than ``resume_tol`` [m/s] below its reference speed
    ``v_ref``; returns whether any is, or whether a cap ``allowed`` [m/s] comes within reach: the cap cannot
    bind before the next observation, ``step`` [s] on, while ``gain`` times its distance to every speed a
    leader can reach by then stays above its largest acceleration ``max_accel`` [m/s^2], and the on-board loop
    then skips it."""
    active = False
    for r in range(leaders.size):
        speed = v[leaders[r]]
        behind[r] = v_ref[r] - speed > resume_tol
        active |= behind[r] or gain * (allowed[r] - (speed + max_accel[r] * step)) < max_accel[r]
    return active


@njit(cache=True)
def _observe_roads(p, v, roads, spacing, allowed, legal, leaders, v_ref, max_accel, step, gain, resume_tol, behind):
    """:meth:`SpeedGovernor.observe` in one call: ``allowed`` and ``legal`` filled by :func:`_read_roads` on
    ``roads`` (its arrays from ``members`` on), ``behind`` by :func:`_may_cap`; returns what that returns and
    the most any member is above its lane's limit [m/s] (NaN where a speed or limit is, as ``np.max`` takes it)."""
    allowed[:] = np.inf
    _read_roads(p, v, *roads, spacing, allowed, legal)
    active = _may_cap(v, leaders, v_ref, allowed, max_accel, step, gain, resume_tol, behind)
    worst = -np.inf
    for j in range(v.size):
        over = v[j] - legal[j]
        if over != over:
            return active, np.nan
        worst = max(worst, over)
    return active, worst


@njit(cache=True)
def _lag(v, a, w, h, tau, decay, rest):
    """One step of :meth:`SpeedGovernor.advance` on input ``w`` [m/s^2], in place on the speeds ``v`` and
    accelerations ``a`` (R,)."""
    for r in range(v.size):
        v[r] = v[r] + w * h + (a[r] - w) * tau[r] * rest[r]
        a[r] = w + (a[r] - w) * decay[r]


@njit(cache=True)
def _lagged_reference(v, a, inputs, h, tau, decay, rest):
    """:meth:`SpeedGovernor.advance`'s steps, one per entry of ``inputs``."""
    for w in inputs:
        _lag(v, a, w, h, tau, decay, rest)


@njit(cache=True)
def _lagged_steps(v, a, times, values, t0, n, h, tau, decay, rest):
    """:func:`_lagged_reference` over ``n`` steps of ``h`` [s] from ``t0`` [s] on a piecewise-constant input
    ``(times, values)`` (:attr:`platoon.core.signals.PiecewiseConstant.steps`), read at each step's midpoint."""
    for k in range(n):
        _lag(v, a, values[np.searchsorted(times, t0 + (k + 0.5) * h, side="right")], h, tau, decay, rest)


def _laid_end_to_end(groups: list[tuple]) -> tuple:
    """Every lane's ``(members, previews, platoons, lap, wraps, envelopes, rows, limits)`` as :func:`_read_roads`
    reads them: the per-member arrays joined with their bounds, the profiles padded to the longest."""
    members, preview, platoon, laps, wraps, envelopes, row, legal = zip(*groups, strict=True)
    members, bounds = joined(members)
    per_member = [members, *(np.concatenate(k) for k in (preview, platoon, row))]
    lanes = (np.array(laps, dtype=float), np.array(wraps, dtype=bool))
    envelopes, shapes = padded(envelopes, 2)
    legal, sizes = padded(legal, 1)
    return (*per_member, bounds, *lanes, envelopes, shapes, legal, sizes[:, 0])


class SpeedGovernor:
    """Speed caps of every leader and legal limits of every member along the scenario's route.

    Parameters
    ----------
    problem
        The assembled platoon (its ``sumo.road`` options, vehicles, lanes and roles).
    net
        The network the route lies on.

    Attributes
    ----------
    allowed : (R,) ndarray
        Each leader's allowed speed at the last :meth:`observe` [m/s].
    legal : (n,) ndarray
        Each member's lane limit where it was at the last :meth:`observe` [m/s].
    """

    def __init__(self, problem: PlatoonProblem, net: Network) -> None:
        sc = problem.scenario
        opts = sc.sumo.road
        ro = problem.roles
        self.leaders = ro["leaders"]
        self.gain = opts.speed_gain
        lanes = np.array([sc.sumo.lane if v.lane is None else v.lane for v in sc.vehicles])
        platoon_of = np.empty(problem.n_vehicles, dtype=int)
        platoon_of[self.leaders] = np.arange(self.leaders.size)
        platoon_of[ro["followers"]] = ro["platoon"]
        tau = problem.fleet.tau[self.leaders]
        self.preview = np.full(self.leaders.size, opts.preview) if opts.preview is not None else tau + 1.0 / self.gain
        decel = np.array([sc.vehicles[j].comfort_decel for j in self.leaders])
        # Per lane driven, what _read_road reads: its members, their previews and platoons, the route laid
        # out for it (lap, whether it repeats), one envelope per comfortable deceleration of the leaders
        # concerned and each member's row in them, the lane limits.
        groups = []
        for lane in np.unique(lanes):
            path = road_path(net, sc.sumo.route, int(lane))
            limits = path.limits(opts.max_lateral_accel)
            members = np.flatnonzero(lanes == lane)
            platoons = platoon_of[members]
            decels, row = np.unique(decel[platoons], return_inverse=True)
            envelopes = np.stack([path.envelope(limits, d) for d in decels])
            where = (members, self.preview[platoons], platoons, float(path.lap), path.repeats > 1)
            groups.append((*where, envelopes, row.ravel(), path.limits(np.inf)))
        self._roads = _laid_end_to_end(groups)
        self.resume_accel = opts.resume_accel
        self.signal = problem.leader_input
        self._steps = getattr(self.signal, "steps", None)
        X0, _ = problem.split(problem.initial_state())
        self.v_ref = X0[self.leaders, 1].copy()
        self._a_ref = X0[self.leaders, 2].copy()
        self._tau = tau
        self._substep = sc.integrator.step
        self.allowed = np.full(self.leaders.size, np.inf)
        self.legal = np.full(problem.n_vehicles, np.inf)
        self.behind = np.zeros(self.leaders.size, dtype=bool)
        self.active = False
        self._max_accel = problem.limits.max_accel[self.leaders]
        self._step = sc.sumo.step_length
        self._overspeed_margin = sc.metrics.overspeed_margin
        self._lags: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def observe(self, p: np.ndarray, v: np.ndarray) -> float:
        """Read the road at every member's position ``p`` [m] and speed ``v`` [m/s]: each leader's allowed
        speed (:attr:`allowed`), the lowest of its members' braking envelopes read their preview ahead, and
        each member's lane limit where it is (:attr:`legal`); returns the most any member is above that limit
        [m/s] (negative: all below; NaN where a speed is NaN).

        One compiled call a SUMO step, into the same arrays: their readers copy what they keep.
        """
        knobs = (self._max_accel, self._step, self.gain, RESUME_TOL, self.behind)
        args = (self._roads, SAMPLE_M, self.allowed, self.legal, self.leaders, self.v_ref, *knobs)
        self.active, worst = _observe_roads(p, v, *args)
        return worst

    def check(self, t: float, p: np.ndarray, v: np.ndarray, found: ViolationLog, ids: Sequence[str]) -> float:
        """:meth:`observe` at ``t`` [s], noting in ``found`` every member of ``ids`` more than the scenario's
        ``metrics.overspeed_margin`` [m/s] above its lane's limit; returns what :meth:`observe` returns."""
        worst = self.observe(p, v)
        if not worst <= self._overspeed_margin:  # NaN included, as for the mismatch
            over = v - self.legal
            hit = over > self._overspeed_margin
            found.note("overspeed", t, hit, over, ids, "{worst:.3g} m/s above the lane's limit")
        return worst

    def advance(self, t0: float, t1: float) -> None:
        """Move the leaders' unhindered speeds on from ``t0`` to ``t1`` [s].

        Over each on-board step ``w_0`` is held at its midpoint value and the
        lag solved exactly: ``a -> w + (a - w) e^(-h/tau)``,
        ``v -> v + w h + (a - w) tau (1 - e^(-h/tau))``.
        """
        n = max(math.ceil((t1 - t0) / self._substep - 1e-9), 1)
        h = (t1 - t0) / n
        if h not in self._lags:
            # (t0 + dt) - t0 rounds to a few values of h over a run: each is kept, bit for bit as computed.
            if len(self._lags) >= LAGS_KEPT:
                self._lags.clear()
            decay = np.exp(-h / self._tau)
            self._lags[h] = decay, 1.0 - decay
        decay, rest = self._lags[h]
        if self._steps is not None:
            # A piecewise-constant input looked up in the compiled loop: no numpy call after SUMO's step.
            _lagged_steps(self.v_ref, self._a_ref, *self._steps, t0, n, h, self._tau, decay, rest)
            return
        # Every midpoint's input in one call, the recurrence compiled: per step both cost more in Python than
        # the members' whole on-board loop.
        inputs = np.empty(n)
        inputs[:] = self.signal.value(t0 + (np.arange(n) + 0.5) * h)
        _lagged_reference(self.v_ref, self._a_ref, inputs, h, self._tau, decay, rest)

    def cap(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The commands ``u`` [m/s^2] with each leader's capped by the road, or resuming its reference speed."""
        if not self.active:
            return u
        u = u.copy()
        lead = self.leaders
        resume = np.where(self.behind, np.minimum(self.gain * (self.v_ref - v[lead]), self.resume_accel), 0.0)
        u[lead] = np.minimum(u[lead] + resume, self.gain * (self.allowed - v[lead]))
        return u
