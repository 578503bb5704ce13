"""A platoon scenario assembled for simulation, once per run: fleet, timeline, policy, input, controller.

A scenario holds one or more platoons; all of them are simulated as one
system. The state is one flat vector, quantity-major:
``[p_1 .. p_n, v_1 .. v_n, a_1 .. a_n, c_1 .. c_(kN)]`` over the n vehicles in
scenario order, then the controller's k states of each of the N followers
(the thesis's coupling weights xi_i: k = 1), so that every quantity of every
vehicle is one contiguous slice and the right-hand side is a handful of
whole-array operations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from platoon.controllers import CONTROLLERS
from platoon.controllers.contract import PlatoonController
from platoon.controllers.neighbours import ExactNeighbours, NeighbourView
from platoon.controllers.radar import Radar
from platoon.controllers.spacing import SPACING_POLICIES, Layout, SpacingPolicy
from platoon.core.graph import CommGraph, GraphError, GraphEvent, Timeline
from platoon.core.integrate import RHS, check_rk4_step
from platoon.core.signals import Signal, make_signal
from platoon.scenario.platoon import PlatoonScenario
from platoon.scenario.specs import SinusoidSpec
from platoon.vehicles.longitudinal import CommandLimits, Fleet

Controls = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, CommGraph], tuple[np.ndarray, np.ndarray]]
"""``controls(t, p, v, a, state, graph) -> (u, state_dot)``: every vehicle's input and the controller's rates."""

DENSE_LAPLACIAN_MAX = 200  # [followers] measured crossover of dense vs sparse products in the RHS


def fleet_of(scenario: PlatoonScenario) -> Fleet:
    """The physical parameters of every vehicle, leader first."""
    vs = scenario.vehicles

    def col(name: str, none: float) -> list[float]:
        return [none if getattr(v, name) is None else getattr(v, name) for v in vs]

    return Fleet.build(
        [v.mass for v in vs],
        [v.tau for v in vs],
        air_density=[v.air_density for v in vs],
        frontal_area=[v.frontal_area for v in vs],
        drag_coefficient=[v.drag_coefficient for v in vs],
        mechanical_drag=[v.mechanical_drag for v in vs],
        force_min=col("force_min", -np.inf),
        force_max=col("force_max", np.inf),
    )


def limits_of(scenario: PlatoonScenario, fleet: Fleet) -> CommandLimits:
    """Every vehicle's acceleration, braking and jerk limits (its own, or its class's)."""
    vs = scenario.vehicles
    return CommandLimits.build(
        [v.max_accel for v in vs], [v.max_brake for v in vs], [v.max_jerk for v in vs], fleet.tau
    )


def spacing_policy_of(scenario: PlatoonScenario, roles: dict[str, np.ndarray]) -> SpacingPolicy:
    """The scenario's spacing policy over its followers."""
    spec = scenario.spacing
    vs = scenario.vehicles
    fol = roles["followers"]
    position = np.full(len(vs), -1)
    position[fol] = np.arange(fol.size)
    layout = Layout(
        rank=roles["rank"],
        ahead=position[roles["ahead"]],
        ahead_length=np.array([vs[j].length for j in roles["ahead"]]),
        standstill=np.array([spec.standstill if vs[i].standstill_gap is None else vs[i].standstill_gap for i in fol]),
        headway=np.array([spec.headway if vs[i].time_headway is None else vs[i].time_headway for i in fol]),
    )
    return SPACING_POLICIES[spec.policy](spec, layout)


def signal_of(spec) -> Signal:
    """The core signal a leader-input spec describes."""
    if isinstance(spec, SinusoidSpec):
        params = spec.model_dump(exclude={"kind"})
        params["stop_s"] = np.inf if spec.stop_s is None else spec.stop_s
        return make_signal(spec.kind, **params)
    return make_signal(spec.kind, times=tuple(spec.times), values=tuple(spec.values))


def random_failures(scenario: PlatoonScenario, graph: CommGraph) -> list[GraphEvent]:
    """The seeded random link failures and restores over the run (``topology.random_failures``).

    Parameters
    ----------
    scenario
        The validated scenario.
    graph
        Its communication graph at t = 0.

    Returns
    -------
    list of GraphEvent
        One ``fail`` or ``restore`` of one link each, in the order drawn (the
        timeline sorts them): per link in rate mode, per drawn link in count
        mode. Times [s] lie in ``[0, duration]``; no restore lies at or past
        the end of the run.
    """
    spec = scenario.topology.random_failures
    if spec is None:
        return []
    candidates = scenario.random_failure_candidates(graph)
    rng = np.random.default_rng(spec.seed)
    if spec.count is not None:
        return _counted_failures(spec.count, spec.window, spec.mean_outage, candidates, rng, scenario.duration)
    events = []
    for link in candidates:
        t = rng.exponential(1.0 / spec.rate)
        while t < scenario.duration:
            events.append(GraphEvent(float(t), "fail", (link,)))
            back = t + rng.exponential(spec.mean_outage)
            if back >= scenario.duration:
                break
            events.append(GraphEvent(float(back), "restore", (link,)))
            t = back + rng.exponential(1.0 / spec.rate)
    return events


def _counted_failures(
    count: int,
    window: list[float] | None,
    mean_outage: float | None,
    candidates: list[tuple[str, str]],
    rng: np.random.Generator,
    duration: float,
) -> list[GraphEvent]:
    """``count`` distinct links of ``candidates`` failing once each, at uniform times in ``window`` [s].

    With ``mean_outage`` [s], each comes back after an exponential outage of
    that mean unless that falls at or past ``duration`` [s]; without it they
    stay down. ``window`` None is ``[0, duration]``.
    """
    if count > len(candidates):  # validation refuses it; a scenario built by hand may not have been validated
        raise GraphError(
            f"topology.random_failures.count: {count} links to fail, but only {len(candidates)} candidate links"
        )
    t_from, t_to = (0.0, duration) if window is None else window
    # All draws of one kind at once, in a fixed order (links, times, outages): the events of a
    # seed do not depend on whether outages are drawn, except for the restores themselves.
    picked = rng.choice(len(candidates), size=count, replace=False)
    times = rng.uniform(t_from, t_to, size=count)
    events = [GraphEvent(float(t), "fail", (candidates[k],)) for k, t in zip(picked, times, strict=True)]
    if mean_outage is not None:
        backs = times + rng.exponential(mean_outage, size=count)
        events += [
            GraphEvent(float(b), "restore", (candidates[k],))
            for k, b in zip(picked, backs, strict=True)
            if b < duration
        ]
    return events


def timeline_of(scenario: PlatoonScenario) -> Timeline:
    """The communication graph over time: the explicit events, then the seeded random failures."""
    graph = scenario.initial_graph()
    return Timeline(graph, scenario.explicit_events() + random_failures(scenario, graph))


@dataclass
class PlatoonProblem:
    """Everything a backend needs to step a platoon scenario; built once per run by :func:`assemble`.

    Attributes
    ----------
    scenario
        The validated scenario.
    fleet
        Each vehicle's physical parameters.
    limits
        Each vehicle's limits on its commanded acceleration and jerk.
    timeline
        The communication graph over time, random failures drawn.
    policy
        The spacing policy.
    leader_input
        w_0(t) [m/s^2], Eq. (6.20).
    controller
        The designed control law of every follower.
    """

    scenario: PlatoonScenario
    fleet: Fleet
    limits: CommandLimits
    timeline: Timeline
    leader_input: Signal
    policy: SpacingPolicy = field(init=False)
    controller: PlatoonController = field(init=False)
    _views: dict[int, ExactNeighbours] = field(default_factory=dict, repr=False)
    _bounds: dict[int, Callable] = field(default_factory=dict, repr=False)

    @cached_property
    def ids(self) -> list[str]:
        # The scenario builds its list anew on each access; backends read it at every record.
        return self.scenario.ids

    @property
    def n_vehicles(self) -> int:
        return len(self.scenario.vehicles)

    @cached_property
    def roles(self) -> dict[str, np.ndarray]:
        """Index arrays: ``leaders`` (R,), ``followers`` (N,), and per follower its ``rank``
        (1 right behind its leader), its platoon (``platoon``, in platoon order),
        its leader (``leader``) and the vehicle ahead of it (``ahead``), as vehicle indices."""
        index = {vid: k for k, vid in enumerate(self.ids)}
        leaders, followers, rank, platoon, leader, ahead = [], [], [], [], [], []
        for k, members in enumerate(self.scenario.platoons.values()):
            leaders.append(index[members[0]])
            for r, vid in enumerate(members[1:], start=1):
                followers.append(index[vid])
                rank.append(r)
                platoon.append(k)
                leader.append(index[members[0]])
                ahead.append(index[members[r - 1]])
        order = np.argsort(followers, kind="stable")
        arr = {"rank": rank, "platoon": platoon, "leader": leader, "ahead": ahead, "followers": followers}
        out = {key: np.asarray(val)[order] for key, val in arr.items()}
        out["rank"] = out["rank"].astype(float)
        out["leaders"] = np.asarray(leaders)
        return out

    @cached_property
    def follower_ids(self) -> list[str]:
        return [self.ids[k] for k in self.roles["followers"]]

    @cached_property
    def leader_ids(self) -> list[str]:
        return [self.ids[k] for k in self.roles["leaders"]]

    @property
    def lengths(self) -> np.ndarray:
        """Vehicle lengths [m]."""
        return np.array([v.length for v in self.scenario.vehicles])

    @property
    def breakpoints(self) -> list[float]:
        """Times [s] where the graph or the leader's input changes."""
        return sorted(set(self.timeline.breakpoints) | set(self.leader_input.breakpoints))

    def initial_state(self) -> np.ndarray:
        """The flat initial state (layout in the module docstring)."""
        return np.concatenate([self.initial_vehicles().T.ravel(), self.controller.initial_state()])

    def initial_vehicles(self) -> np.ndarray:
        """Every vehicle's ``[p, v, a]`` at t = 0, (n, 3); a controller's design may read the leaders' rows and
        the accelerations (the followers' places follow the spacing policy, which the design may replace)."""
        init = self.scenario.initial
        n = self.n_vehicles
        ro = self.roles
        X = np.zeros((n, 3))
        for name, members in self.scenario.platoons.items():
            lead = init.leaders.get(name, init.leader)
            X[self.ids.index(members[0])] = (lead.position, lead.speed, lead.acceleration)
        fol = ro["followers"]
        if init.followers == "desired":
            lead_x = X[ro["leader"]]
            X[fol, 0] = lead_x[:, 0] + self.policy.offsets(lead_x[:, 1])
            X[fol, 1] = lead_x[:, 1]
            X[fol, 2] = lead_x[:, 2]
        else:
            X[fol] = [(s.position, s.speed, s.acceleration) for s in init.followers]
        return X

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(X, state)``: (..., n, 3) vehicle states ``[p, v, a]`` and (..., kN) controller states."""
        n = self.n_vehicles
        return np.swapaxes(y[..., : 3 * n].reshape(*y.shape[:-1], 3, n), -1, -2), y[..., 3 * n :]

    def matrices(self, graph: CommGraph) -> tuple[sp.csr_array | np.ndarray, np.ndarray | sp.csr_array]:
        """``L + G`` and the leaders' block of a graph.

        ``L + G`` is sparse for large platoons and dense up to
        :data:`DENSE_LAPLACIAN_MAX` followers, where a dense product is
        cheaper than the sparse dispatch; with a single leader its block is
        the (N,) pinning column.
        """
        l1, l2, _ = graph.partition(self.leader_ids)
        dense = l1.shape[0] <= DENSE_LAPLACIAN_MAX
        lead = l2.toarray()[:, 0] if l2.shape[1] == 1 else l2
        return (l1.toarray() if dense else l1), lead

    def exact_view(self, graph: CommGraph) -> ExactNeighbours:
        """Ideal communication under ``graph`` (built once per graph of the run)."""
        key = id(graph)
        if key not in self._views:
            l1, l2 = self.matrices(graph)
            index = {vid: k for k, vid in enumerate(self.ids)}
            links = np.array([(index[s], index[r]) for s, r in graph.weights], dtype=int).reshape(-1, 2)
            weights = np.fromiter(graph.weights.values(), float, len(graph.weights))
            self._views[key] = ExactNeighbours(l1, l2, self.roles["leaders"], self.roles["followers"], links, weights)
        return self._views[key]

    def law(
        self,
        t: float,
        p: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        state: np.ndarray,
        view: NeighbourView,
        extra: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every vehicle's input ``u`` (n,) [m/s^2]: the leaders' w_0(t), the followers' control law,
        plus ``extra`` (n,) [m/s^2] where given (an agent's input), each within the vehicle's limits."""
        u = np.empty(self.n_vehicles)
        u[self.roles["leaders"]] = self.leader_input.value(t)
        u[self.roles["followers"]], state_dot = self.controller.law(t, p, v, a, state, view)
        if extra is not None:
            u += extra
        return self.limits.apply(u, a), state_dot

    def ideal_controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """The law with exact neighbour states (:data:`Controls`)."""
        return self.law(t, p, v, a, state, self.exact_view(graph))

    def piece(
        self,
        a: float,
        b: float,
        controls: Controls | None = None,
        view: NeighbourView | None = None,
        supervision=None,
        extra: np.ndarray | None = None,
    ) -> RHS:
        """Right-hand side on ``[a, b)``: graph and input pieces frozen, Eq. (6.1), (6.2) and the law.

        The law sees the neighbours through ``view`` (exact states when
        None); ``controls`` replaces the law and its limits altogether (the
        SUMO bridge's numpy path). Without ``controls``, where the control
        law provides its compiled form and ``integrator.kernel`` is
        ``compiled``, the piece is the compiled kernel's
        (:class:`platoon.apps.platoon.kernel.CompiledPiece`), which agrees
        with the numpy path to rounding; ``supervision``
        (:class:`platoon.apps.platoon.kernel.Supervision`) then carries the
        SUMO bridge's modes into it. ``extra`` (n,) [m/s^2] is added to every
        vehicle's input before its limits (an agent's, :mod:`platoon.backends.episode`),
        read at every evaluation so that its owner may overwrite it in place
        between advances; ``controls`` must add it itself.

        Raises
        ------
        ValueError
            With ``supervision`` where the kernel cannot run.
        """
        graph = self.timeline.graph_at(a)
        # Signals are right-continuous: inside [a, b) read them just before b.
        last = float(np.nextafter(b, -np.inf))
        if controls is None:
            view = self.exact_view(graph) if view is None else view
            if self.kernel is not None and hasattr(view, "table"):
                from platoon.apps.platoon.kernel import LAW_ALONE, CompiledPiece

                bound = lambda: self.bound_under(graph)  # noqa: E731  (built on the first sub-stepped advance)
                return CompiledPiece(self.kernel, view.table(), last, bound, supervision or LAW_ALONE, extra)
            if supervision is not None:
                raise ValueError("supervision needs the compiled kernel; pass controls instead")

            def law(t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, state: np.ndarray, graph: CommGraph):
                return self.law(t, p, v, a, state, view, extra)

        else:
            law = controls
        fleet = self.fleet
        n = self.n_vehicles

        def f(t: float, y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
            v, a = y[n : 2 * n], y[2 * n : 3 * n]
            u, state_dot = law(min(t, last), y[:n], v, a, y[3 * n :], graph)
            dy = np.empty_like(y) if out is None else out
            dy[: 2 * n] = y[n : 3 * n]
            dy[2 * n : 3 * n] = fleet.jerk(v, a, fleet.linearising_input(u, v, a))
            dy[3 * n :] = state_dot
            return dy

        return f

    @cached_property
    def kernel(self):
        """The compiled kernel's layout of this run (:class:`platoon.apps.platoon.kernel.PlatoonKernel`), or None
        where the law has no compiled form or ``integrator.kernel`` is ``numpy``."""
        compiled = getattr(self.controller, "compiled_law", None)
        if compiled is None or self.scenario.integrator.kernel != "compiled":
            return None
        from platoon.apps.platoon.kernel import PlatoonKernel

        ro, law = self.roles, compiled()
        return PlatoonKernel.build(self.fleet, self.limits, ro["leaders"], ro["followers"], law, self.leader_input)

    def bound_under(self, graph: CommGraph):
        """The controller's pole bound under ``graph`` (built once per graph), :class:`ClosedLoopPoleBound`."""
        key = id(graph)
        if key not in self._bounds:
            self._bounds[key] = self.controller.pole_bound(graph)
        return self._bounds[key]

    def spacing_errors(self, X: np.ndarray) -> np.ndarray:
        """eps_i = p_i - (p_leader(i) + d_i) [m] for (..., n, 3) states; (..., N)."""
        ro = self.roles
        fol = ro["followers"]
        offsets = self.policy.offsets(X[..., fol, 1])
        return X[..., fol, 0] - (X[..., ro["leader"], 0] + offsets)

    def gap_errors(self, X: np.ndarray) -> np.ndarray:
        """Predecessor-gap error of each follower [m] for (..., n, 3) states; (..., N).

        ``(p_ahead - p_i) - front_gap(v_i)``: how far the follower is from the
        distance its policy asks of it behind the vehicle ahead, positive when
        it lags. Unlike :meth:`spacing_errors`, which measure each follower
        against its slot relative to the leader, these do not add up along the
        string, so their peaks compare a follower with its predecessor.
        """
        ro = self.roles
        fol = ro["followers"]
        return X[..., ro["ahead"], 0] - X[..., fol, 0] - self.policy.front_gap(X[..., fol, 1])

    @cached_property
    def radar(self) -> Radar:
        """Each follower's own radar on the vehicle ahead in its platoon (:class:`platoon.controllers.radar.Radar`)."""
        ro = self.roles
        return Radar(ro["followers"], ro["ahead"], self.lengths[ro["ahead"]])

    def gaps(self, X: np.ndarray) -> np.ndarray:
        """Bumper-to-bumper gap of each follower to the vehicle ahead in its platoon [m]; (..., N)."""
        ro = self.roles
        return X[..., ro["ahead"], 0] - X[..., ro["followers"], 0] - self.lengths[ro["ahead"]]

    def check_rk4_step(self, step: float) -> float | None:
        """Refuse an RK4 step outside the stability region of the controller's closed-loop poles.

        Returns the largest stable step [s], or None when the controller
        knows no poles (the step is then not checked).

        Raises
        ------
        StepSizeError
        """
        poles = self.controller.closed_loop_poles(self.timeline.graphs)
        return None if poles is None else check_rk4_step(step, poles)

    def pole_bound(self) -> ClosedLoopPoleBound | None:
        """The bound that re-checks the RK4 step as the controller's states and the graph change.

        None when the controller offers no ``pole_bound(graph)`` (the step is then checked only before the run).
        """
        return ClosedLoopPoleBound(self) if hasattr(self.controller, "pole_bound") else None


class ClosedLoopPoleBound:
    """The controller's bound on the closed-loop poles at ``(t, y)``, under the graph in force at ``t``.

    What :class:`platoon.core.integrate.Substeps` asks before every RK4
    step: the controller builds one bound per graph, once, in O(N + E)
    (for Theorem 6.3.1's law :func:`platoon.controllers.hu2020.closed_loop_bound`);
    each step then evaluates it at the controller's states, a few
    whole-array operations, instead of solving for the poles.
    """

    def __init__(self, problem: PlatoonProblem) -> None:
        self._problem = problem
        self._start = 3 * problem.n_vehicles

    def _at(self, t: float):
        return self._problem.bound_under(self._problem.timeline.graph_at(t))

    def __call__(self, t: float, y: np.ndarray) -> float:
        """The bound at ``(t, y)`` [rad/s]."""
        return self._at(t)(y[self._start :])

    def explain(self, t: float, y: np.ndarray) -> str:
        """What sets the bound at ``(t, y)``."""
        return self._at(t).explain(y[self._start :], self._problem.follower_ids)


def assemble(scenario: PlatoonScenario) -> PlatoonProblem:
    """Assemble a validated platoon scenario, once per run: draw the random failures, design the controller.

    Raises
    ------
    DesignError
        When the scenario's control law cannot be designed for it.
    """
    fleet = fleet_of(scenario)
    problem = PlatoonProblem(
        scenario, fleet, limits_of(scenario, fleet), timeline_of(scenario), signal_of(scenario.leader_input)
    )
    problem.policy = spacing_policy_of(scenario, problem.roles)
    problem.controller = CONTROLLERS[scenario.controller.law].design(problem, scenario.controller)
    # A law with a gap policy of its own (ACC's s0 + h v, say) is measured against it, not the scenario's.
    problem.policy = getattr(problem.controller, "policy", None) or problem.policy
    return problem


def design_summary(problem: PlatoonProblem) -> dict:
    """What ``platoon gains`` prints: the design, per platoon when there are several."""
    designs = problem.controller.design_summary()
    if len(designs) == 1:
        return designs[0]
    return {"platoons": dict(zip(problem.scenario.platoons, designs, strict=True))}
