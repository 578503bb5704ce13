"""The ``ode`` backend for formation-containment scenarios (Chapter 4), on the shared integrator."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.optimize import nnls

from platoon.control.containment import FccLaw, check_formation_feasible, design, hull_weights
from platoon.core.integrate import IntegrationResult, integrate
from platoon.core.metrics import settling_time
from platoon.core.signals import PiecewiseConstant
from platoon.results import RunResult, Trajectory
from platoon.scenario.containment import AdaptiveIntegratorSpec, ContainmentScenario, GivenInitial
from platoon.sim.ode import record_times
from platoon.vehicles.unicycle import Unicycles

log = logging.getLogger(__name__)

FEASIBILITY_SAMPLES = 64  # times at which condition (4.18) is checked over the run


class ContainmentProblem:
    """A formation-containment scenario assembled: matrices, gains, law, offsets, initial state."""

    def __init__(self, scenario: ContainmentScenario) -> None:
        self.scenario = scenario
        sc = scenario
        self.A, self.B, K1 = sc.dynamics.matrices()
        self.gains = design(self.A, self.B, K1, np.asarray(sc.design.Q, float), np.asarray(sc.design.R, float))
        self.n = sc.dynamics.n
        self.F, self.E = len(sc.followers), len(sc.leaders)
        self.law = FccLaw.build(
            self.A,
            self.B,
            self.gains,
            sc.design.mu,
            sc.design.eta,
            sc.design.boundary_layer,
            sc.graph(),
            sc.followers,
            sc.leaders,
            sc.virtual_leader,
        )
        self.shapes = sc.shapes()
        self.robots = Unicycles(sc.unicycle.v_max, sc.unicycle.v_eps) if sc.agents == "unicycle" else None
        vi, m = sc.virtual_leader_input, self.B.shape[1]
        self.virtual_input = (
            PiecewiseConstant(tuple(vi.times), tuple(map(tuple, vi.values)))
            if vi is not None
            else PiecewiseConstant((), ((0.0,) * m,))
        )
        times = np.linspace(0.0, sc.duration, FEASIBILITY_SAMPLES)
        h, h_dot = self.offsets(times)
        check_formation_feasible(self.A, self.B, K1, self.law.l3.toarray(), h, h_dot, sc.leaders)

    def offsets(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leaders' h_i and dh_i/dt at ``t``: (..., E, n) each."""
        t = np.asarray(t, float)
        h = np.zeros((*t.shape, self.E, self.n))
        h_dot = np.zeros_like(h)
        for k, lid in enumerate(self.scenario.leaders):
            h[..., k, :] = self.shapes[lid].value(t)
            h_dot[..., k, :] = self.shapes[lid].derivative(t)
        return h, h_dot

    def initial_state(self) -> np.ndarray:
        sc = self.scenario
        agents = [*sc.followers, *sc.leaders]
        if isinstance(sc.initial, GivenInitial):
            X = np.array([sc.initial.states[a] for a in agents], float)
        else:
            rng = np.random.default_rng(sc.initial.seed)
            X = rng.uniform(sc.initial.low, sc.initial.high, size=(len(agents), self.n))
        if self.robots is not None:
            X = self.robots.from_linear(X)
        c = np.full(self.F + self.E, sc.design.c0)
        return np.concatenate([X.ravel(), np.asarray(sc.virtual_leader_state, float), c])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """``x_F (..., F, n), x_E (..., E, n), x_v (..., n), c_F (..., F), c_E (..., E)``.

        Agents' states are linear (Eq. 4.1) states; unicycles are mapped to theirs.
        """
        s_f, s_e, x_v, c_f, c_e = self._raw(y)
        if self.robots is not None:
            return self.robots.to_linear(s_f), self.robots.to_linear(s_e), x_v, c_f, c_e
        return s_f, s_e, x_v, c_f, c_e

    def _raw(self, y: np.ndarray) -> tuple[np.ndarray, ...]:
        F, E, n = self.F, self.E, self.n
        lead = y.shape[:-1]
        x_f = y[..., : F * n].reshape(*lead, F, n)
        x_e = y[..., F * n : (F + E) * n].reshape(*lead, E, n)
        x_v = y[..., (F + E) * n : (F + E + 1) * n]
        c = y[..., (F + E + 1) * n :]
        return x_f, x_e, x_v, c[..., :F], c[..., F:]

    def piece(self, a: float, b: float):
        """Right-hand side on ``[a, b)``, the virtual leader's input read just before b."""
        last = float(np.nextafter(b, -np.inf))

        law = self.law

        def plant(s: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
            return x @ self.A.T + u @ self.B.T if self.robots is None else self.robots.rates(s, u)

        def f(t: float, y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
            s_f, s_e, x_v, c_f, c_e = self._raw(y)
            x_f, x_e, _, _, _ = self.split(y)
            h, _ = self.offsets(t)
            u_f, u_e, dc_f, dc_e = law.inputs(x_f, x_e, x_v, h, c_f, c_e)
            u_v = self.virtual_input.value(min(t, last))
            dy = np.concatenate(
                [
                    plant(s_f, x_f, u_f).ravel(),
                    plant(s_e, x_e, u_e).ravel(),
                    law.virtual_leader_rate(x_v, u_v),
                    dc_f,
                    dc_e,
                ]
            )
            if out is not None:
                out[:] = dy
                return out
            return dy

        return f


def hull_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance of each point (P, d) to the convex hull of ``vertices`` (V, d).

    A non-negative least-squares fit of convex weights, the sum-to-one row
    weighted heavily; unlike an exact-membership LP it tolerates a hull that is
    flat in its space (the satellites' hexagon lies in a plane of R^3).
    """
    scale = 1e3 * (1.0 + np.abs(vertices).max())
    M = np.vstack([vertices.T, np.full((1, vertices.shape[0]), scale)])
    out = np.empty(points.shape[0])
    for k, p in enumerate(points):
        w, _ = nnls(M, np.append(p, scale))
        out[k] = np.linalg.norm(vertices.T @ w - p)
    return out


def integrate_run(
    piece,
    y0: np.ndarray,
    duration: float,
    integ: AdaptiveIntegratorSpec,
    breakpoints: list[float],
    progress: Callable[[float], None] | None,
) -> IntegrationResult:
    """Integrate a whole run with the scenario's integrator settings; a failure is logged and kept."""
    res = integrate(
        piece,
        (0.0, duration),
        y0,
        record_times(duration, integ.record_interval),
        method=integ.method,
        step=integ.step,
        breakpoints=breakpoints,
        rtol=integ.rtol,
        atol=integ.atol,
        progress=progress,
    )
    if res.status != "succeeded":
        log.warning("%s", res.message)
    return res


def simulate(scenario: ContainmentScenario, progress: Callable[[float], None] | None = None) -> RunResult:
    """Integrate a formation-containment scenario and report Theorem 4.3.1 / 4.3.2's figures."""
    pr = ContainmentProblem(scenario)
    sc = scenario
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
        "design": pr.gains.as_dict(),
    }
    if pr.F:
        W = hull_weights(l1, l2)
        predicted = np.einsum("fe,ken->kfn", W, x_e)
        dist = hull_distance(x_f[-1][:, coords], x_e[-1][:, coords])
        metrics.update(
            final_max_containment_error=float(containment_err[-1].max()),
            final_max_hull_distance=float(dist.max()),
            inside_hull_fraction_final=float(np.mean(dist < sc.metrics.hull_tol)),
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


def containment_plots(result: RunResult, folder: Path) -> list[Path]:
    """x-y trajectories with the final formation and hull (Fig. 4.10), error norms (Fig. 4.6), weights (Fig. 4.5)."""
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    import matplotlib.pyplot as plt
    from scipy.spatial import ConvexHull, QhullError

    from platoon.core import plots

    sc: ContainmentScenario = result.scenario  # type: ignore[assignment]
    tr = result.trajectory
    default = [0, 2] if sc.dynamics.n >= 4 else [0, 1]  # [x, v_x, y, v_y] puts y third
    coords = (sc.metrics.hull_coords or default)[:2]
    xs, ys = tr.columns[f"x{coords[0]}"], tr.columns[f"x{coords[1]}"]
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for j, agent in enumerate(tr.agents):
        role = "follower" if agent in sc.followers else ("leader" if agent in sc.leaders else "virtual")
        style = {"follower": ("^", "tab:blue"), "leader": ("o", "tab:red"), "virtual": ("*", "k")}[role]
        ax.plot(xs[:, j], ys[:, j], color=style[1], linewidth=0.7, alpha=0.6)
        ax.plot(xs[-1, j], ys[-1, j], marker=style[0], color=style[1], markersize=8, linestyle="none")
    lead = [tr.agents.index(a) for a in sc.leaders]
    pts = np.column_stack([xs[-1, lead], ys[-1, lead]])
    try:
        hull = ConvexHull(pts)
        ring = np.append(hull.vertices, hull.vertices[0])
        ax.plot(pts[ring, 0], pts[ring, 1], "r--", linewidth=1.2, label="leaders' hull at the end")
        ax.legend(fontsize=8)
    except QhullError:
        pass  # collinear leaders span no area to draw
    ax.set_xlabel(f"x{coords[0]}")
    ax.set_ylabel(f"x{coords[1]}")
    ax.set_title(f"{sc.name}: trajectories (o leaders, ^ followers, * virtual leader)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    out = [plots.save(fig, folder / "trajectories.png")]
    agents = [*sc.leaders, *sc.followers]
    idx = [tr.agents.index(a) for a in agents]
    out.append(
        plots.single(
            folder / "errors.png",
            tr.t,
            tr.columns["error_norm"][:, idx],
            agents,
            "error norm",
            f"{sc.name}: formation (leaders) and containment (followers) errors",
        )
    )
    out.append(
        plots.single(
            folder / "coupling_weights.png",
            tr.t,
            tr.columns["coupling"][:, idx],
            agents,
            "c_i [-]",
            f"{sc.name}: coupling weights, Eq. (4.6)-(4.7)",
        )
    )
    return out
