"""The figures of a formation-containment run: trajectories and hull (Fig. 4.10), errors (Fig. 4.6), weights (4.5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from platoon.results import RunResult
from platoon.scenario.containment import ContainmentScenario


def containment_plots(result: RunResult, folder: Path) -> list[Path]:
    """x-y trajectories with the final formation and hull (Fig. 4.10), error norms (Fig. 4.6), weights (Fig. 4.5)."""
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    import matplotlib.pyplot as plt
    from scipy.spatial import ConvexHull, QhullError

    from platoon.core import plots

    sc: ContainmentScenario = result.scenario  # type: ignore[assignment]
    tr = result.trajectory
    default = [0, 2] if sc.dynamics.n >= 4 else [0, 1]  # [x, v_x, y, v_y] puts y third
    chosen = sc.metrics.hull_coords or []
    coords = chosen[:2] if len(chosen) >= 2 else default  # a hull in one coordinate is drawn in the default plane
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
        # A diverged run ends on a state that is not finite: it has no hull to draw.
        hull = ConvexHull(pts) if np.all(np.isfinite(pts)) else None
    except QhullError:
        hull = None  # collinear leaders span no area to draw
    if hull is not None:
        ring = np.append(hull.vertices, hull.vertices[0])
        ax.plot(pts[ring, 0], pts[ring, 1], "r--", linewidth=1.2, label="leaders' hull at the end")
        ax.legend(fontsize=8)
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
