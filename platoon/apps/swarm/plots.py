"""The figures of a swarm run: 3D trajectories (Fig. 5.4), attitude (Fig. 5.6) and position (Fig. 5.7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from platoon.results import RunResult
from platoon.scenario.swarm import SwarmScenario


def swarm_plots(result: RunResult, folder: Path) -> list[Path]:
    """3D trajectories (Fig. 5.4), attitude (Fig. 5.6) and position (Fig. 5.7) responses."""
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    import matplotlib.pyplot as plt

    from platoon.core import plots

    sc: SwarmScenario = result.scenario  # type: ignore[assignment]
    tr = result.trajectory
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for j, agent in enumerate(tr.agents):
        ax.plot(tr.columns["x"][:, j], tr.columns["y"][:, j], tr.columns["z"][:, j], linewidth=0.9, label=agent)
        ax.scatter(tr.columns["x"][-1, j], tr.columns["y"][-1, j], tr.columns["z"][-1, j], s=20)
    x0 = sc.leader_state
    ax.scatter([x0[9]], [x0[10]], [x0[11]], marker="*", s=80, color="k", label="target")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{sc.name}: 3D trajectories")
    ax.legend(fontsize=7)
    out = [plots.save(fig, folder / "trajectories_3d.png")]
    deg = 180 / np.pi
    out.append(
        plots.panels(
            folder / "attitude.png",
            tr.t,
            [
                ("roll [deg]", tr.columns["roll"] * deg, tr.agents),
                ("pitch [deg]", tr.columns["pitch"] * deg, tr.agents),
                ("yaw [deg]", tr.columns["yaw"] * deg, tr.agents),
            ],
            f"{sc.name}: attitude",
            result.marks,
        )
    )
    out.append(
        plots.panels(
            folder / "position.png",
            tr.t,
            [
                ("x [m]", tr.columns["x"], tr.agents),
                ("y [m]", tr.columns["y"], tr.agents),
                ("z [m]", tr.columns["z"], tr.agents),
            ],
            f"{sc.name}: position",
            result.marks,
        )
    )
    return out
