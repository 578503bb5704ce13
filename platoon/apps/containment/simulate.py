"""The ``ode`` backend of formation-containment scenarios (Chapter 4), on the shared integrator."""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from platoon.apps.containment.design import hull_weights
from platoon.apps.containment.plots import containment_plots
from platoon.apps.containment.problem import ContainmentProblem, design_summary
from platoon.backends.toolkit import integrate_run
from platoon.core.integrate import Progress
from platoon.core.metrics import settling_time
from platoon.results import RunResult, Trajectory, figure_lines


def hull_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance of each point (P, d) to the convex hull of ``vertices`` (V, d).

    A non-negative least-squares fit of convex weights, the sum-to-one row
    weighted heavily; unlike an exact-membership LP it tolerates a hull that is
    flat in its space (the satellites' hexagon lies in a plane of R^3).
    NaN for a point that is not finite, and for every point where a vertex
    is not (a diverged run's last sample): there is no distance to report.
    """
    out = np.full(points.shape[0], np.nan)
    if not np.all(np.isfinite(vertices)):
        return out
    scale = 1e3 * (1.0 + np.abs(vertices).max())
    M = np.vstack([vertices.T, np.full((1, vertices.shape[0]), scale)])
    for k, p in enumerate(points):
        if np.all(np.isfinite(p)):
            w, _ = nnls(M, np.append(p, scale))
            out[k] = np.linalg.norm(vertices.T @ w - p)
    return out


def simulate(pr: ContainmentProblem, progress: Progress | None = None) -> RunResult:
    """Integrate an assembled formation-containment scenario and report Theorem 4.3.1 / 4.3.2's figures."""
    sc = pr.scenario
    res = integrate_run(
        pr.piece, pr.initial_state(), sc.duration, sc.integrator, pr.virtual_input.breakpoints, progress
    )
    t = res.t
    x_f, x_e, x_v, c_f, c_e = pr.split(res.y)
    h, _ = pr.offsets(t)
    formation_err = np.linalg.norm(x_e - h - x_v[..., None, :], axis=-1)
    xi = np.array([pr.law.leader_errors(x_e[k], h[k], x_v[k]) for k in range(t.size)])
    vs = np.array([pr.law.follower_errors(x_f[k], x_e[k]) for k in range(t.size)]) if pr.F else x_f
    containment_err = np.linalg.norm(vs, axis=-1)
    coords = sc.metrics.hull_coords or list(range(pr.n))
    l1, l2 = pr.law.l1.toarray(), pr.law.l2.toarray()
    metrics: dict = {
        "t_end_s": float(t[-1]),
        "final_max_formation_error": float(formation_err[-1].max()),
        "final_max_leader_xi_norm": float(np.linalg.norm(xi[-1], axis=-1).max()),
        "max_coupling_weight": float(np.concatenate([c_f.ravel(), c_e.ravel()]).max(initial=0.0)),
        "settling_time_s": settling_time(t, np.hstack([formation_err, containment_err]), sc.metrics.settle_tol),
        "settle_tol": sc.metrics.settle_tol,
        "design": design_summary(pr),
    }
    if pr.F:
        W = hull_weights(l1, l2)
        predicted = np.einsum("fe,ken->kfn", W, x_e)
        dist = hull_distance(x_f[-1][:, coords], x_e[-1][:, coords])
        # A distance that is not known (a diverged run's last sample) says neither inside nor out.
        inside = float(np.mean(dist < sc.metrics.hull_tol)) if np.all(np.isfinite(dist)) else np.nan
        metrics.update(
            final_max_containment_error=float(containment_err[-1].max()),
            final_max_hull_distance=float(dist.max()),
            inside_hull_fraction_final=inside,
            hull_tol=sc.metrics.hull_tol,
            hull_coords=coords,
            predicted_hull_weights={
                f: dict(zip(sc.leaders, W[k].tolist(), strict=True)) for k, f in enumerate(sc.followers)
            },
            final_max_prediction_error=float(np.linalg.norm(x_f[-1] - predicted[-1], axis=-1).max()),
        )
    metrics["per_agent"] = [
        {
            "id": a,
            "role": "leader",
            "final_formation_error": float(formation_err[-1, k]),
            "final_coupling_weight": float(c_e[-1, k]),
        }
        for k, a in enumerate(sc.leaders)
    ] + [
        {
            "id": a,
            "role": "follower",
            "final_containment_error": float(containment_err[-1, k]),
            "final_coupling_weight": float(c_f[-1, k]),
        }
        for k, a in enumerate(sc.followers)
    ]
    agents = [*sc.followers, *sc.leaders, sc.virtual_leader]
    states = np.concatenate([x_f, x_e, x_v[:, None, :]], axis=1)
    nan = np.full((t.size, 1), np.nan)
    columns = {f"x{j}": states[..., j] for j in range(pr.n)}
    columns["error_norm"] = np.hstack([containment_err, formation_err, nan])
    columns["coupling"] = np.hstack([c_f, c_e, nan])
    return RunResult(sc, res.status, res.message, metrics, Trajectory(t, agents, columns), [], containment_plots)


def summary(metrics: dict) -> list[str]:
    """The lines ``platoon run`` prints for a formation-containment run."""
    keys = ("final_max_formation_error", "final_max_containment_error", "inside_hull_fraction_final")
    return figure_lines(metrics, (*keys, "max_coupling_weight"))
