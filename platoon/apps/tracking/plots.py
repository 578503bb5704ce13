"""The figures of a tracking run: trajectories (Fig. 3.3), error norms (Fig. 3.6), coupling gains (Fig. 3.5)."""

from __future__ import annotations

from pathlib import Path

from platoon.results import RunResult
from platoon.scenario.tracking import TrackingScenario


def tracking_plots(result: RunResult, folder: Path) -> list[Path]:
    """x-y trajectories with the final formation (Fig. 3.3), error norms (Fig. 3.6), coupling gains (Fig. 3.5)."""
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    import matplotlib.pyplot as plt

    from platoon.core import plots

    sc: TrackingScenario = result.scenario  # type: ignore[assignment]
    tr = result.trajectory
    xs, ys = (tr.columns["x0"], tr.columns["x2"]) if sc.dynamics.n >= 4 else (tr.columns["x0"], tr.columns["x1"])
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for j, agent in enumerate(tr.agents):
        leader = agent in sc.leader_ids
        color = "tab:red" if leader else "tab:blue"
        ax.plot(xs[:, j], ys[:, j], color=color, linewidth=0.6, alpha=0.6)
        ax.plot(
            xs[-1, j],
            ys[-1, j],
            marker="*" if leader else "o",
            color=color,
            markersize=9 if leader else 5,
            linestyle="none",
        )
    ax.set_title(f"{sc.name}: trajectories (* targets, o followers)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    out = [plots.save(fig, folder / "trajectories.png")]
    F = len(sc.followers)
    out.append(
        plots.single(
            folder / "errors.png",
            tr.t,
            tr.columns["error_norm"][:, :F],
            sc.followers,
            "||x_i - h_i - sum a_k x_k||",
            f"{sc.name}: formation tracking errors, Eq. (3.3)",
            result.marks,
        )
    )
    out.append(
        plots.single(
            folder / "coupling_weights.png",
            tr.t,
            tr.columns["coupling"][:, :F],
            sc.followers,
            "c_i [-]",
            f"{sc.name}: coupling weights, Eq. (3.4)",
            result.marks,
        )
    )
    return out
