"""The highway backend: the platoon on a highway-env road, the members' longitudinal motion the model's."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from platoon import load_scenario, run
from platoon.apps.platoon.assembly import assemble
from platoon.errors import ScenarioError
from platoon.results import write_run_folder
from platoon.scenario.load import validate
from tests.conftest import BUILTIN_PLATOONS

pytest.importorskip("highway_env")


@pytest.mark.parametrize("name", BUILTIN_PLATOONS)
def test_highway_and_ode_agree_on_the_spacing_errors(builtin_runs, builtin_run, name, tmp_path):
    ode, hw = builtin_runs[name], builtin_run(name, "highway")
    assert hw.status == "succeeded", hw.message
    np.testing.assert_array_equal(ode.trajectory.t, hw.trajectory.t)
    diff = np.abs(ode.trajectory.columns["eps"][:, 1:] - hw.trajectory.columns["eps"][:, 1:])
    assert diff.max() <= 1e-9  # the model is authoritative: the same steps on the same grid (asked: 0.05 m)
    assert hw.metrics["collisions"] == 0 and hw.metrics["background_vehicles"] == 0
    out = write_run_folder(hw, tmp_path / "hw")
    files = {p.name for p in out.iterdir()} | {f"plots/{p.name}" for p in (out / "plots").iterdir()}
    assert {"scenario.json", "metrics.json", "timeseries.csv"} <= files and any(f.endswith(".png") for f in files)


def on_highway(highway: dict, **changes):
    """The PF built-in on backend highway with its ``highway`` section and top-level fields replaced."""
    data = load_scenario("hu2020-platoon-pf", backend="highway").resolved()
    data.update(highway=highway, **changes)
    return validate(data)


@pytest.fixture(scope="module")
def cut_in_run():
    integrator = {"method": "rk4", "step": 0.002, "record_interval": 0.1}
    traffic = {"count": 4, "seed": 3, "speed": 20.0}
    sc = on_highway(
        {"lanes": 3, "traffic": traffic, "cut_ins": [{"t": 5.0, "ahead_of": "v3"}]},
        controller={"law": "acc", "headway": 2.0},
        duration=20.0,
        integrator=integrator,
    )
    return sc, run(sc), run(sc)


def test_a_cut_in_shows_in_the_radar_gap_and_acc_keeps_clear(cut_in_run):
    sc, res, again = cut_in_run
    assert res.status == "succeeded", res.message
    t, gap, p = res.trajectory.t, res.trajectory.columns["gap"], res.trajectory.columns["p"]
    v3 = sc.ids.index("v3")
    model = p[:, v3 - 1] - p[:, v3] - 4.0
    # Before the cut-in v3's radar sees v2; some seconds after, the vehicle in the gap, much closer.
    np.testing.assert_allclose(gap[t < 5, v3], model[t < 5], atol=1e-9)
    assert np.nanmin(gap[t > 8, v3] - model[t > 8]) < -5.0
    assert res.metrics["collisions"] == 0 and res.metrics["highway_collisions"] == []
    assert res.metrics["cut_ins"][0]["ahead_of"] == "v3"
    # Seeded: the same scenario gives the same trajectory.
    np.testing.assert_array_equal(res.trajectory.columns["p"], again.trajectory.columns["p"])
    np.testing.assert_array_equal(gap, again.trajectory.columns["gap"])


def test_the_animation_is_written_with_the_frames_it_claims(tmp_path):
    # A fresh interpreter with no display and nothing set for SDL: the backend sets what pygame needs.
    code = (
        "import sys, pathlib\n"
        "from platoon import run\n"
        "from platoon.results import write_run_folder\n"
        "from tests.integration.test_highway import on_highway\n"
        "sc = on_highway({'animation': {'enabled': True, 'every': 4}}, duration=4.0)\n"
        "write_run_folder(run(sc), pathlib.Path(sys.argv[1]), plots=False)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")}
    subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=True, env=env)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == metrics["animation_frames"] == 1 + 40 // 4


@pytest.mark.parametrize(
    ("highway", "field"),
    [
        ({"lanes": -1}, "highway.lanes"),
        ({"lanes": 3, "lane": 3}, "highway.lane"),
        ({"cut_ins": [{"t": 1.0, "ahead_of": "v0"}]}, "highway.cut_ins.0.ahead_of"),
        ({"lanes": 1, "traffic": {"count": 3}}, "highway.traffic"),
    ],
)
def test_a_highway_option_it_cannot_do_is_refused_naming_the_field(highway, field):
    with pytest.raises(ScenarioError) as err:
        on_highway(highway)
    assert field in str(err.value)


def test_the_episode_reproduces_simulate_and_draws_frames(builtin_run):
    from platoon.backends.highway.simulate import open_episode

    scenario = load_scenario("hu2020-platoon-pf", backend="highway")
    episode = open_episode(assemble(scenario), seed=0)
    try:
        frame = episode.frame()
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        zero = np.zeros(len(scenario.ids))
        for t in np.arange(1, 41) * 1.0:
            state = episode.advance(float(t), zero)
        assert state.t == pytest.approx(40.0) and not state.collided
        mine = episode.result().trajectory.columns["eps"]
    finally:
        episode.close()
    ref = builtin_run("hu2020-platoon-pf", "highway").trajectory.columns["eps"]
    np.testing.assert_allclose(mine[:, 1:], ref[:, 1:], atol=1e-9)


def test_on_a_curved_road_the_members_keep_their_lane_and_the_model(builtin_runs):
    from platoon.backends.highway.simulate import open_episode

    sc = on_highway({"lanes": 2, "lane": 1, "length": 300.0, "curve_radius": 150.0}, duration=15.0)
    episode = open_episode(assemble(sc))
    worst = 0.0
    try:
        for t in np.arange(1, 16) * 1.0:
            episode.advance(float(t), np.zeros(len(sc.ids)))
            hw = episode.run
            worst = max(worst, *(abs(hw.route.along(m, m.hw_lane)[1]) for m in hw.road.members))
        assert hw.road.members[0].lane_index[:2] == ("b", "c")  # the leader is in the bend
        eps = episode.result().trajectory.columns["eps"]
    finally:
        episode.close()
    assert worst < 0.1  # [m] highway-env's steering holds each member on its lane's centre line
    ode = builtin_runs["hu2020-platoon-pf"].trajectory.columns["eps"][: eps.shape[0]]
    np.testing.assert_allclose(eps[:, 1:], ode[:, 1:], atol=1e-9)


def test_validating_a_highway_scenario_imports_neither_highway_env_nor_pygame():
    probe = (
        "import sys\nfrom platoon import load_scenario\nload_scenario('hu2020-platoon-pf', backend='highway')\n"
        # gymnasium is platoon's own import (it registers Platoon-v0); highway-env and pygame are the backend's.
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'highway_env', 'pygame'}))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines()[-1] == "[]"
