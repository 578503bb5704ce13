"""Every built-in's figures, as recorded in ``tests/data/builtin_figures.json``.

The file holds, per built-in (and per backend where a built-in runs on more
than one), the fingerprint of its run folder (:mod:`tests.figures`). A
refactor that changes any figure beyond the libraries' last bits fails here;
an issue that changes them on purpose records them anew
(``python -m tests.record_figures``) and says so.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from platoon import load_scenario, run
from platoon.results import write_run_folder
from tests.figures import differences, fingerprint

FIGURES = json.loads((Path(__file__).parents[1] / "data" / "builtin_figures.json").read_text())
SUMO = pytest.mark.sumo


@pytest.mark.parametrize(
    "key", [pytest.param(k, marks=SUMO) if v["metrics"]["backend"] == "sumo" else k for k, v in sorted(FIGURES.items())]
)
def test_builtin_figures_are_unchanged(builtin_run, key, tmp_path):
    name, _, backend = key.partition("@")
    write_run_folder(builtin_run(name, backend or None), tmp_path, plots=False)
    assert differences(FIGURES[key], fingerprint(tmp_path)) == []


def test_a_change_of_the_law_shows_in_the_figures(builtin_run, tmp_path):
    """The tolerance is loose enough for another CPU, not for another gain."""
    changed = run(load_scenario("hu2020-platoon-pf", {"controller.gamma": 100.5}))
    write_run_folder(changed, tmp_path, plots=False)
    found = differences(FIGURES["hu2020-platoon-pf"], fingerprint(tmp_path))
    assert any(".timeseries." in d for d in found) and any(".metrics." in d for d in found), found
