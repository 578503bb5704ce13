"""What a run returns and how it is written to its run folder.

A run folder holds ``scenario.json`` (resolved), ``metrics.json``,
``timeseries.csv`` (long format: ``t, agent`` then one column per quantity)
and ``plots/*.png``, plus what a backend attaches (SUMO's ``fcd.xml``).
Every file is written to a temporary name and renamed, so a reader never
sees half a file.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from platoon.statuses import RunStatus

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    from platoon.scenario.base import ScenarioBase


@dataclass
class Trajectory:
    """Recorded time series.

    Attributes
    ----------
    t : (K,) ndarray
        Sample times [s].
    agents : list of str
        Agent ids, the second axis of every column.
    columns : dict of str to (K, A) ndarray
        One array per quantity; NaN where a quantity does not apply to an
        agent (the leader has no spacing error).
    """

    t: np.ndarray
    agents: list[str]
    columns: dict[str, np.ndarray]

    def to_csv(self) -> str:
        """Long format: one row per (time, agent)."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        names = list(self.columns)
        writer.writerow(["t", "agent", *names])
        stacked = np.stack([self.columns[n] for n in names], axis=-1) if names else None
        for k, tk in enumerate(self.t):
            for j, agent in enumerate(self.agents):
                vals = stacked[k, j] if stacked is not None else []
                writer.writerow([f"{tk:.10g}", agent, *("" if math.isnan(x) else f"{x:.10g}" for x in vals)])
        return buf.getvalue()


@dataclass
class RunResult:
    """Outcome of :func:`platoon.run.run`.

    ``status`` says how the run ended (:class:`platoon.statuses.RunStatus`);
    a run that did not succeed keeps everything recorded up to its end and
    says why in ``message``. ``attachments`` are further files of the run
    folder by name: text, or bytes for a binary file (highway's animation.gif).
    """

    scenario: ScenarioBase
    status: RunStatus
    message: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    marks: list[tuple[float, str]] = field(default_factory=list)
    plotter: Callable[[RunResult, Path], list[Path]] | None = None
    attachments: dict[str, str | bytes] = field(default_factory=dict)
    out_dir: Path | None = None


def _write_atomic(path: Path, content: str | bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    if isinstance(content, bytes):
        tmp.write_bytes(content)
    else:
        tmp.write_text(content, encoding="utf-8")
    tmp.replace(path)


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None: JSON has no inf or NaN."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def metrics_document(metrics: dict[str, Any]) -> dict[str, Any]:
    """A run's metrics as ``metrics.json`` holds them: plain JSON, None where a value is not finite."""
    return _finite(json.loads(json.dumps(metrics, default=_json_default)))


def write_run_folder(result: RunResult, out: Path, *, plots: bool = True) -> Path:
    """Write the run folder and return its path."""
    out.mkdir(parents=True, exist_ok=True)
    _write_atomic(out / "scenario.json", json.dumps(result.scenario.resolved(), indent=2) + "\n")
    _write_atomic(out / "timeseries.csv", result.trajectory.to_csv())
    for name, content in result.attachments.items():
        _write_atomic(out / name, content)
    if plots and result.plotter is not None and result.trajectory.t.size > 1:
        try:
            result.metrics["plots"] = [p.name for p in result.plotter(result, out / "plots")]
        except Exception as exc:  # a figure that cannot be drawn must not cost the run its metrics
            result.metrics["plot_error"] = f"{type(exc).__name__}: {exc}"
            log.warning("%s: plots not drawn: %s", out, result.metrics["plot_error"])
    _write_atomic(out / "metrics.json", json.dumps(metrics_document(result.metrics), indent=2, allow_nan=False) + "\n")
    result.out_dir = out
    return out


def figure_lines(metrics: dict[str, Any], keys: Sequence[str]) -> list[str]:
    """``  key = value`` lines of the figures among ``keys`` that a run has (what ``platoon run`` prints)."""
    return [f"  {key} = {metrics[key]:.4g}" for key in keys if metrics.get(key) is not None]
