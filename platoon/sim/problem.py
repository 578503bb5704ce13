"""Platoon scenarios assembled for simulation: fleet, gains, graphs and the closed loop.

A scenario holds one or more platoons; all of them are simulated as one
system. The state is one flat vector, quantity-major:
``[p_1 .. p_n, v_1 .. v_n, a_1 .. a_n, xi_1 .. xi_N]`` over the n vehicles in
scenario order and the N followers in scenario order, so that every quantity
of every vehicle is one contiguous slice and the right-hand side is a
handful of whole-array operations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from platoon.control.platoon import (
    FollowerGains,
    PlatoonGains,
    closed_loop_poles,
    design_gains,
    protocol,
)
from platoon.control.spacing import SPACING_POLICIES, SpacingPolicy
from platoon.core.graph import CommGraph, Timeline
from platoon.core.integrate import RHS
from platoon.core.signals import Signal
from platoon.scenario.schema import PlatoonScenario, build_signal
from platoon.vehicles.longitudinal import Fleet

Controls = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, CommGraph], tuple[np.ndarray, np.ndarray]]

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


def spacing_policy_of(scenario: PlatoonScenario) -> SpacingPolicy:
    """The scenario's spacing policy object."""
    spec = scenario.spacing
    if spec.policy == "headway":
        return SPACING_POLICIES["headway"](spec.d_r, spec.headway)
    return SPACING_POLICIES["constant"](spec.d_r)


def gains_of(scenario: PlatoonScenario) -> list[PlatoonGains]:
    """Theorem 6.3.1's design for each platoon, over every graph of the timeline."""
    tau = {v.id: v.tau for v in scenario.vehicles}
    graphs = scenario.timeline().graphs
    designs = []
    for members in scenario.platoons.values():
        designs.append(
            design_gains(
                tau[members[0]],
                [tau[m] for m in members[1:]],
                scenario.controller.gamma,
                scenario.controller.phi,
                [g.subgraph(members) for g in graphs],
                members[0],
                on_phi_below_bound=scenario.controller.phi_below_bound,
            )
        )
    return designs


@dataclass
class PlatoonProblem:
    """Everything a backend needs to step a platoon scenario."""

    scenario: PlatoonScenario
    fleet: Fleet
    designs: list[PlatoonGains]
    timeline: Timeline
    policy: SpacingPolicy
    leader_input: Signal
    _matrices: dict[int, tuple[sp.csr_array | np.ndarray, np.ndarray | sp.csr_array]] = field(
        default_factory=dict, repr=False
    )

    @classmethod
    def from_scenario(cls, scenario: PlatoonScenario) -> PlatoonProblem:
        return cls(
            scenario,
            fleet_of(scenario),
            gains_of(scenario),
            scenario.timeline(),
            spacing_policy_of(scenario),
            build_signal(scenario.leader_input),
        )

    @property
    def ids(self) -> list[str]:
        return self.scenario.ids

    @property
    def n_vehicles(self) -> int:
        return len(self.scenario.vehicles)

    @cached_property
    def roles(self) -> dict[str, np.ndarray]:
        """Index arrays: ``leaders`` (R,), ``followers`` (N,), and per follower its ``rank``
        (1 right behind its leader), its platoon (``platoon``, into :attr:`designs`),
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

    @property
    def follower_ids(self) -> list[str]:
        return [self.ids[k] for k in self.roles["followers"]]

    @property
    def leader_ids(self) -> list[str]:
        return [self.ids[k] for k in self.roles["leaders"]]

    @cached_property
    def gains(self) -> FollowerGains:
        """Each follower's share of its platoon's design, with the spacing policy folded in."""
        rank = self.roles["rank"]
        return FollowerGains.stack(
            self.designs,
            self.roles["platoon"],
            self.policy.offsets(rank, np.zeros_like(rank)),
            self.policy.speed_sensitivity(rank),
        )

    @property
    def lengths(self) -> np.ndarray:
        """Vehicle lengths [m]."""
        return np.array([v.length for v in self.scenario.vehicles])

    def initial_state(self) -> np.ndarray:
        """The flat initial state (layout in the module docstring)."""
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
            X[fol, 0] = lead_x[:, 0] + self.policy.offsets(ro["rank"], lead_x[:, 1])
            X[fol, 1] = lead_x[:, 1]
            X[fol, 2] = lead_x[:, 2]
        else:
            X[fol] = [(s.position, s.speed, s.acceleration) for s in init.followers]
        return np.concatenate([X.T.ravel(), np.full(fol.size, init.xi)])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(X, xi)``: (..., n, 3) vehicle states ``[p, v, a]`` and (..., N) coupling weights."""
        n = self.n_vehicles
        return np.swapaxes(y[..., : 3 * n].reshape(*y.shape[:-1], 3, n), -1, -2), y[..., 3 * n :]

    def matrices(self, graph: CommGraph) -> tuple[sp.csr_array | np.ndarray, np.ndarray | sp.csr_array]:
        """``L + G`` and the leaders' block of a graph, cached per graph.

        ``L + G`` is sparse for large platoons and dense up to
        :data:`DENSE_LAPLACIAN_MAX` followers, where a dense product is
        cheaper than the sparse dispatch; with a single leader its block is
        the (N,) pinning column.
        """
        key = id(graph)
        if key not in self._matrices:
            l1, l2, _ = graph.partition(self.leader_ids)
            dense = l1.shape[0] <= DENSE_LAPLACIAN_MAX
            lead = l2.toarray()[:, 0] if l2.shape[1] == 1 else l2
            self._matrices[key] = (l1.toarray() if dense else l1, lead)
        return self._matrices[key]

    def controls(self, t: float, X: np.ndarray, xi: np.ndarray, graph: CommGraph) -> tuple[np.ndarray, np.ndarray]:
        """Commanded accelerations ``u`` (n,) [m/s^2] and ``xi'`` (N,)."""
        return self.ideal_controls(t, X[:, 0], X[:, 1], X[:, 2], xi, graph)

    def ideal_controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, xi: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """Leaders' input and Eq. (6.6) with exact neighbour states: ``u`` (n,) [m/s^2], ``xi'`` (N,)."""
        l1, l2 = self.matrices(graph)
        lead, fol = self.roles["leaders"], self.roles["followers"]
        x_roots = np.stack((p[lead], v[lead], a[lead]), axis=1)
        u = np.empty(self.n_vehicles)
        u[lead] = self.leader_input.value(t)
        u[fol], xi_dot = protocol(p[fol], v[fol], a[fol], x_roots, l1, l2, self.gains, xi)
        return u, xi_dot

    def piece(self, a: float, b: float, controls: Controls | None = None) -> RHS:
        """Right-hand side on ``[a, b)``: graph and input pieces frozen, Eq. (6.1), (6.2), (6.6).

        ``controls(t, p, v, a, xi, graph) -> (u, xi_dot)`` replaces the ideal
        protocol (exact neighbour states) when given: the SUMO bridge passes
        one that uses received packets and the local fallback.
        """
        graph = self.timeline.graph_at(a)
        law = self.ideal_controls if controls is None else controls
        # Signals are right-continuous: inside [a, b) read them just before b.
        last = float(np.nextafter(b, -np.inf))
        fleet = self.fleet
        n = self.n_vehicles

        def f(t: float, y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
            v, a = y[n : 2 * n], y[2 * n : 3 * n]
            u, xi_dot = law(min(t, last), y[:n], v, a, y[3 * n :], graph)
            dy = np.empty_like(y) if out is None else out
            dy[: 2 * n] = y[n : 3 * n]
            dy[2 * n : 3 * n] = fleet.jerk(v, a, fleet.linearising_input(u, v, a))
            dy[3 * n :] = xi_dot
            return dy

        return f

    def spacing_errors(self, X: np.ndarray) -> np.ndarray:
        """eps_i = p_i - (p_leader(i) + d_i) [m] for (..., n, 3) states; (..., N)."""
        ro = self.roles
        fol = ro["followers"]
        offsets = self.policy.offsets(ro["rank"], X[..., fol, 1])
        return X[..., fol, 0] - (X[..., ro["leader"], 0] + offsets)

    def gaps(self, X: np.ndarray) -> np.ndarray:
        """Bumper-to-bumper gap of each follower to the vehicle ahead in its platoon [m]; (..., N)."""
        ro = self.roles
        return X[..., ro["ahead"], 0] - X[..., ro["followers"], 0] - self.lengths[ro["ahead"]]

    def poles(self) -> np.ndarray:
        """Closed-loop poles at the initial coupling weights, over every graph of the run [rad/s]."""
        _X, xi = self.split(self.initial_state())
        ro = self.roles
        taus = self.fleet.tau[ro["followers"]]
        sens = self.policy.speed_sensitivity(ro["rank"])
        root_taus = self.fleet.tau[ro["leaders"]]
        return np.concatenate(
            [closed_loop_poles(taus, root_taus, self.gains, g, self.leader_ids, xi, sens) for g in self.timeline.graphs]
        )
