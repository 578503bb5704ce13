"""The panels of Fig. 6.4: positions, velocities, the controller's own (coupling weights), spacing errors."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from platoon.results import RunResult


def platoon_plots(result: RunResult, folder: Path, panels: Sequence[tuple[str, str, str, str]] = ()) -> list[Path]:
    """Write ``positions``, ``velocities``, the controller's ``panels``, ``spacing_errors`` and ``overview`` PNGs.

    ``panels`` are ``(column, file name, y label, title)`` of the controller's
    own series (:attr:`platoon.controllers.contract.PlatoonController.panels`).
    """
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    from platoon.core import plots

    tr = result.trajectory
    ids = tr.agents
    followers = [p["id"] for p in result.metrics["per_vehicle"]]
    fcols = [ids.index(f) for f in followers]
    marks = result.marks
    name = result.scenario.name
    figures = [
        ("positions.png", "p [m]", tr.columns["p"], ids, "Positions p_i"),
        ("velocities.png", "v [m/s]", tr.columns["v"], ids, "Velocities v_i"),
        *((fname, ylabel, tr.columns[column][:, fcols], followers, title) for column, fname, ylabel, title in panels),
        ("spacing_errors.png", "eps [m]", tr.columns["eps"][:, fcols], followers, "Spacing errors eps_i"),
    ]
    out = [
        plots.single(folder / fname, tr.t, values, labels, ylabel, f"{name}: {title}", marks)
        for fname, ylabel, values, labels, title in figures
    ]
    out.append(
        plots.panels(
            folder / "overview.png",
            tr.t,
            [(ylabel, values, labels) for _, ylabel, values, labels, _ in figures],
            f"{name} ({result.metrics.get('backend', '')}, {result.status})",
            marks,
        )
    )
    return out
