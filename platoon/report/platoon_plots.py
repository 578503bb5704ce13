"""The four panels of Fig. 6.4: positions, velocities, coupling weights, spacing errors."""

from __future__ import annotations

from pathlib import Path

from platoon.results import RunResult


def platoon_plots(result: RunResult, folder: Path) -> list[Path]:
    """Write ``positions``, ``velocities``, ``coupling_weights``, ``spacing_errors`` and ``overview`` PNGs."""
    # matplotlib takes a third of a second to import: only runs that plot pay for it.
    from platoon.core import plots

    tr = result.trajectory
    ids = tr.agents
    followers = [p["id"] for p in result.metrics["per_vehicle"]]
    fcols = [ids.index(f) for f in followers]
    marks = result.marks
    name = result.scenario.name
    panels = [
        ("positions.png", "p [m]", tr.columns["p"], ids, "Positions p_i"),
        ("velocities.png", "v [m/s]", tr.columns["v"], ids, "Velocities v_i"),
        ("coupling_weights.png", "xi [-]", tr.columns["xi"][:, fcols], followers, "Coupling weights xi_i, Eq. (6.6)"),
        ("spacing_errors.png", "eps [m]", tr.columns["eps"][:, fcols], followers, "Spacing errors eps_i"),
    ]
    out = [
        plots.single(folder / fname, tr.t, values, labels, ylabel, f"{name}: {title}", marks)
        for fname, ylabel, values, labels, title in panels
    ]
    out.append(
        plots.panels(
            folder / "overview.png",
            tr.t,
            [(ylabel, values, labels) for _, ylabel, values, labels, _ in panels],
            f"{name} ({result.metrics.get('backend', '')}, {result.status})",
            marks,
        )
    )
    return out
