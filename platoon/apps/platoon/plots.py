"""The panels of Fig. 6.4 and what a control engineer checks beside them.

Positions, velocities, accelerations, the controller's own series (the
coupling weights of Eq. (6.6)), spacing errors and bumper gaps; each vehicle
keeps one colour in every panel, and the intervals where a follower drives
on its fallback are shaded.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from platoon.results import RunResult


def platoon_plots(
    result: RunResult,
    folder: Path,
    panels: Sequence[tuple[str, str, str, str]] = (),
    gaps: np.ndarray | None = None,
) -> list[Path]:
    """Write one PNG per panel and ``overview.png`` with all of them.

    ``panels`` are ``(column, file name, y label, title)`` of the controller's
    own series (:attr:`platoon.controllers.contract.PlatoonController.panels`);
    ``gaps`` (K, n) are the bumper gaps to the vehicle ahead [m] (NaN for leaders).
    """
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    from platoon.core import plots

    tr = result.trajectory
    ids = tr.agents
    followers = [p["id"] for p in result.metrics["per_vehicle"]]
    fcols = [ids.index(f) for f in followers]
    marks = result.marks
    name = result.scenario.name
    colors = plots.palette(ids)
    mode = tr.columns.get("fallback")
    shade = plots.intervals(tr.t, np.nan_to_num(mode[:, fcols]).any(axis=1)) if mode is not None else []
    figures = [
        ("positions.png", "p [m]", tr.columns["p"], ids, "Positions p_i"),
        ("velocities.png", "v [m/s]", tr.columns["v"], ids, "Velocities v_i"),
        ("accelerations.png", "a [m/s^2]", tr.columns["a"], ids, "Accelerations a_i"),
        *((fname, ylabel, tr.columns[column][:, fcols], followers, title) for column, fname, ylabel, title in panels),
        ("spacing_errors.png", "eps [m]", tr.columns["eps"][:, fcols], followers, "Spacing errors eps_i"),
    ]
    if gaps is not None:
        figures.append(("gaps.png", "gap [m]", gaps[:, fcols], followers, "Bumper gaps to the vehicle ahead"))
    out = [
        plots.single(folder / fname, tr.t, values, labels, ylabel, f"{name}: {title}", marks, colors, shade)
        for fname, ylabel, values, labels, title in figures
    ]
    out.append(
        plots.panels(
            folder / "overview.png",
            tr.t,
            [(ylabel, values, labels) for _, ylabel, values, labels, _ in figures],
            f"{name} ({result.metrics.get('backend', '')}, {result.status})" + (": fallback shaded" if shade else ""),
            marks,
            colors,
            shade,
        )
    )
    return out
