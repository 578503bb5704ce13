"""Every built-in's figures, bit for bit as recorded before the pipeline was reshaped.

``tests/data/builtin_figures.json`` holds, per built-in (and per backend where
a built-in runs on more than one), its ``metrics.json`` without the wall-clock
figures and the SHA-256 of its ``timeseries.csv``. A refactor that changes a
single digit of any of them fails here; an issue that changes them on purpose
records them anew and says so.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from platoon.results import write_run_folder

FIGURES = json.loads((Path(__file__).parents[1] / "data" / "builtin_figures.json").read_text())
WALL_CLOCK = {"wall_time_s", "bridge_loop_s", "onboard_loop_s"}


SUMO = pytest.mark.sumo


@pytest.mark.parametrize(
    "key", [pytest.param(k, marks=SUMO) if v["metrics"]["backend"] == "sumo" else k for k, v in sorted(FIGURES.items())]
)
def test_builtin_figures_are_unchanged(builtin_run, key, tmp_path):
    name, _, backend = key.partition("@")
    write_run_folder(builtin_run(name, backend or None), tmp_path, plots=False)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    expected = FIGURES[key]
    assert {k: v for k, v in metrics.items() if k not in WALL_CLOCK} == expected["metrics"]
    assert hashlib.sha256((tmp_path / "timeseries.csv").read_bytes()).hexdigest() == expected["timeseries_sha256"]
