"""The ``ode`` backend: the platoon's nonlinear model integrated on its own, with exact neighbour states."""

from __future__ import annotations

import logging

import numpy as np

from platoon.apps.platoon.assembly import PlatoonProblem
from platoon.apps.platoon.linear import ExponentialSplit
from platoon.apps.platoon.results import package
from platoon.backends import Problems
from platoon.backends.toolkit import divergence, integrate_run
from platoon.controllers.native import SumoCarFollowingParams
from platoon.core.expint import Fallback, SplitRHS
from platoon.core.integrate import RHS, Progress, Substeps
from platoon.results import RunResult
from platoon.scenario.platoon import PlatoonScenario

log = logging.getLogger(__name__)


def check(scenario: PlatoonScenario) -> Problems:
    """What the ode backend cannot do: V2V packets (it delivers exact neighbour states), and SUMO's own
    car-following models (:mod:`platoon.controllers.native`)."""
    problems: Problems = []
    if scenario.communication.mode == "v2v":
        problems.append(
            ("communication.mode", "backend 'ode' delivers exact neighbour states; 'v2v' runs on backend 'sumo'")
        )
    if isinstance(scenario.controller, SumoCarFollowingParams):
        problems.append(
            (
                "controller.law",
                f"{scenario.controller.law!r} runs only on backend 'sumo': SUMO's own car-following model "
                "drives the followers",
            )
        )
    return problems


def simulate(problem: PlatoonProblem, progress: Progress | None = None) -> RunResult:
    """Integrate an assembled platoon scenario and return its trajectory and metrics.

    With RK4 the step is also re-checked before every step against a bound
    on the closed-loop poles at the state reached, and halved where it fails
    (:class:`platoon.core.integrate.Substeps`, with a warning). With
    ETDRK4 every piece carries its exact linear part
    (:class:`platoon.apps.platoon.linear.ExponentialSplit`), and a step in
    which a limit binds is taken again with RK4 at ``integrator.fallback_step``
    (:class:`platoon.core.expint.Fallback`, with a warning).

    Raises
    ------
    StepSizeError
        Before starting, when the RK4 step is outside the stability region.
    ScenarioError
        Before starting, when ETDRK4 cannot split the controller (``integrator.method``).
    """
    sc = problem.scenario
    integ = sc.integrator
    split = ExponentialSplit(problem) if integ.method == "etdrk4" else None
    safe_step = problem.check_rk4_step(integ.step) if integ.method == "rk4" else None
    bound = problem.pole_bound()  # RK4's steps, and ETDRK4's where it falls back to RK4
    leaders = problem.leader_ids
    announced: set[float] = set()

    def piece(a: float, b: float) -> RHS | SplitRHS:
        cut = problem.timeline.graph_at(a).unreachable_from(leaders)
        if cut and a not in announced:
            announced.add(a)
            log.warning("t = %.6g s: %s lost every path to the leader %s", a, ", ".join(cut), ", ".join(leaders))
        return problem.piece(a, b) if split is None else split.piece(a, b)

    threshold = sc.metrics.divergence_threshold

    def check(t: float, y: np.ndarray) -> str | None:
        X, _ = problem.split(y)
        return divergence(
            t,
            problem.spacing_errors(X),
            problem.follower_ids,
            threshold,
            quantity="spacing error",
            unit="m",
            field="metrics.divergence_threshold",
        )

    substeps = None if bound is None else Substeps(bound)
    fallback = None if split is None else Fallback(integ.fallback_step)
    res = integrate_run(
        piece, problem.initial_state(), sc.duration, integ, problem.breakpoints, progress, check, substeps, fallback
    )
    extra: dict = {"rk4_max_stable_step_s": safe_step}
    if fallback is not None:
        extra["etdrk4_rk4_steps"] = fallback.steps
        extra["etdrk4_rk4_by_reason"] = dict(fallback.by_kind)
        extra["etdrk4_rk4_episodes"] = len(fallback.episodes)
    return package(problem, res.t, res.y, res.status, res.message, extra)
