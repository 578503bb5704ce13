"""A platoon scenario assembled for simulation: fleet, gains, graphs and the closed loop.

The state of the whole platoon is one flat vector, quantity-major:
``[p_0 .. p_N, v_0 .. v_N, a_0 .. a_N, xi_1 .. xi_N]``, so that every
quantity of every vehicle is one contiguous slice and the right-hand side
is a handful of whole-array operations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from platoon.control.platoon import (
    PlatoonGains,
    closed_loop_poles,
    design_gains,
    pinned_laplacian,
    projection,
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


def gains_of(scenario: PlatoonScenario) -> PlatoonGains:
    """Theorem 6.3.1's design for a scenario, over every graph of its timeline."""
    taus = [v.tau for v in scenario.vehicles]
    return design_gains(
        taus[0],
        taus[1:],
        scenario.controller.gamma,
        scenario.controller.phi,
        scenario.timeline().graphs,
        scenario.leader,
        on_phi_below_bound=scenario.controller.phi_below_bound,
    )


@dataclass
class PlatoonProblem:
    """Everything a backend needs to step a platoon scenario."""

    scenario: PlatoonScenario
    fleet: Fleet
    gains: PlatoonGains
    timeline: Timeline
    policy: SpacingPolicy
    leader_input: Signal
    _matrices: dict[int, tuple[sp.csr_array | np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)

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
    def ranks(self) -> np.ndarray:
        """Platoon rank of each follower (1 right behind the leader)."""
        return np.arange(1, self.n_vehicles, dtype=float)

    @cached_property
    def offset_projection(self) -> tuple[np.ndarray, np.ndarray]:
        zero = np.zeros(self.n_vehicles - 1)
        return projection(
            self.gains.K, self.policy.offsets(self.ranks, zero), self.policy.speed_sensitivity(self.ranks)
        )

    @property
    def lengths(self) -> np.ndarray:
        """Vehicle lengths [m], leader first."""
        return np.array([v.length for v in self.scenario.vehicles])

    def initial_state(self) -> np.ndarray:
        """The flat initial state (layout in the module docstring)."""
        init = self.scenario.initial
        n = self.n_vehicles
        X = np.zeros((n, 3))
        lead = init.leader
        X[0] = (lead.position, lead.speed, lead.acceleration)
        if init.followers == "desired":
            v = np.full(n - 1, lead.speed)
            X[1:, 0] = lead.position + self.policy.offsets(self.ranks, v)
            X[1:, 1] = lead.speed
            X[1:, 2] = lead.acceleration
        else:
            X[1:] = [(s.position, s.speed, s.acceleration) for s in init.followers]
        return np.concatenate([X.T.ravel(), np.full(n - 1, init.xi)])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(X, xi)``: (..., N+1, 3) vehicle states ``[p, v, a]`` and (..., N) coupling weights."""
        n = self.n_vehicles
        return np.swapaxes(y[..., : 3 * n].reshape(*y.shape[:-1], 3, n), -1, -2), y[..., 3 * n :]

    def matrices(self, graph: CommGraph) -> tuple[sp.csr_array | np.ndarray, np.ndarray]:
        """``L + G`` and the leader column (dense, (N,)) of a graph, cached per graph.

        ``L + G`` is sparse for large platoons and dense up to
        :data:`DENSE_LAPLACIAN_MAX` followers, where a dense product is
        cheaper than the sparse dispatch.
        """
        key = id(graph)
        if key not in self._matrices:
            l1, l2, _ = pinned_laplacian(graph, self.scenario.leader)
            dense = l1.shape[0] <= DENSE_LAPLACIAN_MAX
            self._matrices[key] = (l1.toarray() if dense else l1, l2.toarray()[:, 0])
        return self._matrices[key]

    def controls(self, t: float, X: np.ndarray, xi: np.ndarray, graph: CommGraph) -> tuple[np.ndarray, np.ndarray]:
        """Commanded accelerations ``u`` (N+1,) [m/s^2], leader first, and ``xi'`` (N,)."""
        return self.ideal_controls(t, X[:, 0], X[:, 1], X[:, 2], xi, graph)

    def ideal_controls(
        self, t: float, p: np.ndarray, v: np.ndarray, a: np.ndarray, xi: np.ndarray, graph: CommGraph
    ) -> tuple[np.ndarray, np.ndarray]:
        """Leader input and Eq. (6.6) with exact neighbour states: ``u`` (N+1,) [m/s^2], ``xi'`` (N,)."""
        l1, l2 = self.matrices(graph)
        speed_gain, bias = self.offset_projection
        x0 = np.array((p[0], v[0], a[0]))
        u = np.empty(self.n_vehicles)
        u[0] = self.leader_input.value(t)
        u[1:], xi_dot = protocol(p[1:], v[1:], a[1:], x0, speed_gain, bias, l1, l2, self.gains, xi)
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
        """eps_i = p_i - (p_0 + d_i) [m] for (..., N+1, 3) states; (..., N)."""
        offsets = self.policy.offsets(self.ranks, X[..., 1:, 1])
        return X[..., 1:, 0] - (X[..., :1, 0] + offsets)

    def gaps(self, X: np.ndarray) -> np.ndarray:
        """Bumper-to-bumper gap of each follower to the vehicle ahead [m]; (..., N)."""
        return X[..., :-1, 0] - X[..., 1:, 0] - self.lengths[:-1]

    def poles(self) -> np.ndarray:
        """Closed-loop poles at the initial coupling weights, over every graph of the run [rad/s]."""
        _X, xi = self.split(self.initial_state())
        taus = self.fleet.tau[1:]
        sens = self.policy.speed_sensitivity(self.ranks)
        return np.concatenate(
            [
                closed_loop_poles(taus, self.gains.tau0, self.gains, g, self.scenario.leader, xi, sens)
                for g in self.timeline.graphs
            ]
        )
