"""A toy backend and a toy control law, registered from outside the package: a plugin is this much.

- Backend ``euler``: the platoon's model integrated by explicit Euler at its
  own step (the scenario's ``euler: {step: ...}`` section), stopping at every
  event and recording at the scenario's record times.
- Control law ``toy-pf``: constant-gain predecessor following on what the
  view delivers of the vehicle ahead,
  ``u_i = k_gap (p_ahead - p_i - s_i) + k_speed (v_ahead - v_i)``, with
  ``s_i`` the spacing policy's front-to-front distance. With the engine lag
  of Eq. (6.3) the gap error obeys ``tau e''' + e'' + k_speed e' + k_gap e = 0``,
  stable when ``k_speed > tau k_gap``.

A package registers both from its ``platoon.plugins`` entry point::

    [project.entry-points."platoon.plugins"]
    toy = "toy_platoon:register"
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.results import package
from platoon.backends import register_backend, unregister_backend
from platoon.backends.toolkit import divergence, record_times
from platoon.controllers import ControllerParams, register_controller, unregister_controller
from platoon.results import RunResult
from platoon.scenario.specs import Strict
from platoon.statuses import RunStatus


class EulerOptions(Strict):
    step: float = Field(0.0005, gt=0, description="the Euler step [s]")


def check(scenario) -> list[tuple[str, str]]:
    if scenario.euler.step > scenario.integrator.record_interval:
        return [("euler.step", "must not exceed integrator.record_interval")]
    return []


def simulate(problem: PlatoonProblem, progress=None) -> RunResult:
    sc = problem.scenario
    h = sc.euler.step
    record = record_times(sc.duration, sc.integrator.record_interval)
    stops = np.union1d(record, [b for b in problem.breakpoints if 0.0 < b < sc.duration])
    recorded = set(record.tolist())
    y, t = problem.initial_state(), 0.0
    ts, ys = [t], [y.copy()]
    status, message = RunStatus.SUCCEEDED, ""
    for stop in stops[1:]:
        f = problem.piece(t, stop)
        while stop - t > 1e-12:
            dt = min(h, stop - t)
            y = y + dt * f(t, y)
            t += dt
        t = float(stop)
        if t in recorded:
            ts.append(t)
            ys.append(y.copy())
            if progress is not None:
                progress(t)
            X, _ = problem.split(y)
            reason = "non-finite state" if not np.isfinite(y).all() else None
            reason = reason or divergence(
                t,
                problem.spacing_errors(X),
                problem.follower_ids,
                sc.metrics.divergence_threshold,
                quantity="spacing error",
                unit="m",
                field="metrics.divergence_threshold",
            )
            if reason:
                status, message = RunStatus.DIVERGED, reason
                break
    return package(problem, np.array(ts), np.array(ys), status, message, {"euler_step_s": h})


class ToyParams(ControllerParams):
    law: Literal["toy-pf"] = "toy-pf"
    k_gap: float = Field(1.0, gt=0, description="[1/s^2]")
    k_speed: float = Field(2.0, gt=0, description="[1/s]")


class ToyController:
    state_size = 0
    panels = ()

    def __init__(self, problem: PlatoonProblem, params: ToyParams) -> None:
        ro = problem.roles
        self.followers, self.ahead = ro["followers"], ro["ahead"]
        self.policy = problem.policy
        self.params = params
        self.n_platoons = len(problem.scenario.platoons)

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def law(self, t, p, v, a, state, view):
        fol = self.followers
        ahead = view.states(t, self.ahead, p, v, a)
        spacing = self.policy.front_gap(v[fol])
        k = self.params
        u = k.k_gap * (ahead[:, 0] - p[fol] - spacing) + k.k_speed * (ahead[:, 1] - v[fol])
        return np.where(np.isnan(u), 0.0, u), np.zeros(0)

    def design_summary(self) -> list[dict]:
        return [{"k_gap": self.params.k_gap, "k_speed": self.params.k_speed}] * self.n_platoons

    def columns(self, state):
        return {}

    def metrics(self, state):
        return {}, [{} for _ in self.followers]

    def closed_loop_poles(self, graphs):
        return None


def design(problem: PlatoonProblem, params: ToyParams) -> ToyController:
    return ToyController(problem, params)


def register() -> None:
    register_backend("platoon", "euler", simulate, options=EulerOptions, check=check, description="explicit Euler")
    register_controller("toy-pf", ToyParams, design, description="constant-gain predecessor following")


def unregister() -> None:
    unregister_backend("platoon", "euler")
    unregister_controller("toy-pf")
