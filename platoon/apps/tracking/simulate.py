"""The ``ode`` backend of group formation tracking scenarios (Chapter 3), on the shared integrator."""

from __future__ import annotations

import numpy as np

from platoon.apps.tracking.plots import tracking_plots
from platoon.apps.tracking.problem import TrackingProblem, design_summary
from platoon.backends.toolkit import integrate_run
from platoon.core.integrate import Progress
from platoon.core.metrics import settling_time
from platoon.results import RunResult, Trajectory, figure_lines


def simulate(pr: TrackingProblem, progress: Progress | None = None) -> RunResult:
    """Integrate an assembled group formation tracking scenario and report Theorem 3.3.1's figures."""
    sc = pr.scenario
    integ = sc.integrator
    res = integrate_run(pr.piece, pr.initial_state(), sc.duration, integ, pr.breakpoints, progress)
    t = res.t
    x_f, x_e, c = pr.split(res.y)
    track = np.zeros((t.size, pr.F))
    xi_norm = np.zeros((t.size, pr.F))
    for k, tk in enumerate(t):
        ph = pr.phase_at(tk)
        h, _ = ph.offsets(tk)
        track[k] = np.linalg.norm(x_f[k] - h - ph.alpha @ x_e[k], axis=-1)  # Eq. (3.3)
        xi_norm[k] = np.linalg.norm(pr.errors(ph, x_f[k], x_e[k], h), axis=-1)
    phase_report = []
    for ph in pr.phases:
        inside = (t >= ph.start) & (t < ph.end) if ph is not pr.phases[-1] else t >= ph.start
        if inside.any():
            k_end = int(np.flatnonzero(inside)[-1])
            phase_report.append(
                {
                    "start_s": ph.start,
                    "end_s": float(t[k_end]),
                    "max_formation_error_at_end": float(track[k_end].max()),
                    "max_xi_norm_at_end": float(xi_norm[k_end].max()),
                }
            )
    last = t >= pr.phases[-1].start
    metrics = {
        "t_end_s": float(t[-1]),
        "final_max_formation_error": float(track[-1].max()),
        "final_max_xi_norm": float(xi_norm[-1].max()),
        "max_coupling_weight": float(c.max()),
        "settling_time_s": settling_time(t[last], track[last], sc.settle_tol),
        "settle_tol": sc.settle_tol,
        "phases": phase_report,
        "design": design_summary(pr),
        "per_agent": [
            {"id": f, "final_formation_error": float(track[-1, k]), "final_coupling_weight": float(c[-1, k])}
            for k, f in enumerate(sc.followers)
        ],
    }
    states = np.concatenate([x_f, x_e], axis=1)
    nan = np.full((t.size, pr.E), np.nan)
    columns = {f"x{j}": states[..., j] for j in range(pr.n)}
    columns["error_norm"] = np.hstack([track, nan])
    columns["coupling"] = np.hstack([c, nan])
    marks = [(p.start, "subgroups change") for p in pr.phases[1:]]
    return RunResult(sc, res.status, res.message, metrics, Trajectory(t, sc.ids, columns), marks, tracking_plots)


def summary(metrics: dict) -> list[str]:
    """The lines ``platoon run`` prints for a tracking run."""
    return figure_lines(metrics, ("final_max_formation_error", "max_coupling_weight"))
