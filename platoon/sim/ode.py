"""The ``ode`` backend: the platoon's nonlinear model integrated by the project's own integrator."""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from platoon.core.integrate import check_rk4_step, integrate
from platoon.report.platoon_metrics import platoon_metrics
from platoon.report.platoon_plots import platoon_plots
from platoon.results import RunResult, Trajectory
from platoon.scenario.schema import PlatoonScenario
from platoon.sim.problem import PlatoonProblem

log = logging.getLogger(__name__)


def record_times(duration: float, interval: float) -> np.ndarray:
    """``0, interval, 2 interval, ...`` up to and including ``duration`` [s]."""
    n = int(np.floor(duration / interval + 1e-9))
    times = np.arange(n + 1) * interval
    return times if np.isclose(times[-1], duration) else np.append(times, duration)


def connectivity(problem: PlatoonProblem, until: float) -> tuple[list[dict], list[tuple[float, float]]]:
    """When followers lose (and regain) every path to their leader over ``[0, until]``.

    Returns the change events ``{"t_s", "unreachable"}`` and the intervals
    during which some follower was cut off.
    """
    leaders = problem.leader_ids
    events: list[dict] = []
    lost: list[tuple[float, float]] = []
    previous: list[str] = []
    for a, b, graph in problem.timeline.segments(until):
        cut = graph.unreachable_from(leaders)
        if cut != previous:
            events.append({"t_s": a, "unreachable": cut})
        if cut:
            lost.append((a, b))
        previous = cut
    return events, lost


def simulate(scenario: PlatoonScenario, progress: Callable[[float], None] | None = None) -> RunResult:
    """Integrate a platoon scenario and return its trajectory and metrics.

    Raises
    ------
    StepSizeError
        Before starting, when the RK4 step is outside the stability region.
    DesignError
        When Theorem 6.3.1's design fails.
    """
    problem = PlatoonProblem.from_scenario(scenario)
    integ = scenario.integrator
    safe_step = None
    if integ.method == "rk4":
        safe_step = check_rk4_step(integ.step, problem.poles())
    leaders = problem.leader_ids
    announced: set[float] = set()

    def piece(a: float, b: float):
        cut = problem.timeline.graph_at(a).unreachable_from(leaders)
        if cut and a not in announced:
            announced.add(a)
            log.warning("t = %.6g s: %s lost every path to the leader %s", a, ", ".join(cut), ", ".join(leaders))
        return problem.piece(a, b)

    threshold = scenario.metrics.divergence_threshold

    def check(t: float, y: np.ndarray) -> str | None:
        X, _ = problem.split(y)
        eps = np.abs(problem.spacing_errors(X))
        k = int(np.argmax(eps))
        if eps[k] > threshold:
            return (
                f"diverged at t = {t:.6g} s: spacing error of {problem.follower_ids[k]} is {eps[k]:.4g} m "
                f"(metrics.divergence_threshold = {threshold:g} m)"
            )
        return None

    breaks = sorted(set(problem.timeline.breakpoints) | set(problem.leader_input.breakpoints))
    res = integrate(
        piece,
        (0.0, scenario.duration),
        problem.initial_state(),
        record_times(scenario.duration, integ.record_interval),
        method=integ.method,
        step=integ.step,
        breakpoints=breaks,
        rtol=integ.rtol,
        atol=integ.atol,
        check=check,
        progress=progress,
    )
    if res.status != "succeeded":
        log.warning("%s", res.message)
    return package(problem, res.t, res.y, res.status, res.message, {"rk4_max_stable_step_s": safe_step})


def package(
    problem: PlatoonProblem,
    t: np.ndarray,
    y: np.ndarray,
    status: str,
    message: str,
    extra: dict,
    u: np.ndarray | None = None,
) -> RunResult:
    """Turn recorded states into the run's trajectory, metrics and plot marks.

    ``u`` (K, N+1) are the commanded accelerations at the record times; when
    omitted they are those of the ideal protocol, recomputed from the states.
    """
    scenario = problem.scenario
    X, xi = problem.split(y)
    k = t.size
    if u is None:
        u = np.array([problem.controls(t[j], X[j], xi[j], problem.timeline.graph_at(t[j]))[0] for j in range(k)])
    eps = problem.spacing_errors(X)
    fol = problem.roles["followers"]
    eps_all = np.full((k, problem.n_vehicles), np.nan)
    eps_all[:, fol] = eps
    xi_all = np.full((k, problem.n_vehicles), np.nan)
    xi_all[:, fol] = xi
    columns = {"p": X[..., 0], "v": X[..., 1], "a": X[..., 2], "u": u, "eps": eps_all, "xi": xi_all}
    t_end = float(t[-1]) if k else 0.0
    conn_events, lost = connectivity(problem, t_end if k else scenario.duration)
    strings = [np.flatnonzero(problem.roles["platoon"] == j) for j in range(len(problem.designs))]
    metrics = platoon_metrics(
        problem.follower_ids, strings, t, eps, problem.gaps(X), xi, scenario.metrics.settle_tol, lost
    )
    lead = problem.roles["leaders"]
    metrics.update(
        leader_final_speed_mps=float(X[-1, lead[0], 1]) if k else None,
        t_end_s=t_end,
        connectivity_events=conn_events,
        unreachable_followers=sorted({f for ev in conn_events for f in ev["unreachable"]}),
        design=problem.designs[0].as_dict() if len(problem.designs) == 1 else [d.as_dict() for d in problem.designs],
        **extra,
    )
    marks = [(b, "w0 step") for b in problem.leader_input.breakpoints if b <= scenario.duration]
    for ev in problem.timeline.events:
        links = ", ".join(f"{s}->{r}" for s, r in ev.edges)
        marks.append((ev.t_s, f"{ev.kind} {links}"))
    return RunResult(scenario, status, message, metrics, Trajectory(t, scenario.ids, columns), marks, platoon_plots)
