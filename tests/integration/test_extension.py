"""A backend and a control law from outside the package, one file and one registration each, through every door.

``tests/plugins/toy_platoon.py`` registers an explicit-Euler backend and a
constant-gain predecessor-following law. In this process the test calls its
``register()``; the command line and the service find it as an installed
plugin does, through a ``platoon.plugins`` entry point on ``PYTHONPATH``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
import yaml

from platoon import load_scenario, run
from platoon.scenario.load import read_source
from services.launch import serving

PLUGINS = Path(__file__).parents[1] / "plugins"
WALL_CLOCK = {"wall_time_s"}
TOY_LAW = {"law": "toy-pf", "k_gap": 1.0, "k_speed": 2.0}
# Constant-gain predecessor following amplifies errors along the string (0.8 m to 4.5 m here):
# 10 m front to front keeps the 4 m cars apart.
TOY = {"controller": TOY_LAW, "spacing.d_r": 10.0}


@pytest.fixture(scope="module")
def toy():
    from tests.plugins import toy_platoon

    toy_platoon.register()
    yield toy_platoon
    toy_platoon.unregister()


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    """A ``PYTHONPATH`` on which the toy is an installed plugin: its module and a dist-info naming its entry point."""
    site = tmp_path_factory.mktemp("site")
    info = site / "toy_platoon-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-platoon\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[platoon.plugins]\ntoy = toy_platoon:register\n")
    return {"PYTHONPATH": os.pathsep.join([str(PLUGINS), str(site)])}


def toy_scenario() -> dict:
    """The PF built-in on the toy backend under the toy law, 20 s."""
    data = read_source("hu2020-platoon-pf")
    # 5 ms Euler steps: the three doors must agree with each other, not with RK4.
    data.update(name="toy", duration=20.0, backend="euler", euler={"step": 0.005}, controller=TOY_LAW)
    data["spacing"]["d_r"] = 10.0
    return data


def folder_shape(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def toy_on_ode(toy):
    return run(load_scenario("hu2020-platoon-pf", TOY))


def test_the_toy_law_converges_on_the_ode_backend(toy_on_ode):
    r = toy_on_ode
    assert r.status == "succeeded", r.message
    t, eps = r.trajectory.t, r.trajectory.columns["eps"][:, 1:]
    # From the desired places the errors stay zero until the leader's input at 10 s ...
    assert np.abs(eps[t < 10.0]).max() < 1e-9
    assert np.abs(eps[(t >= 10) & (t < 20)]).max() > 0.1
    # ... and decay after it: k_speed = 2 > max tau * k_gap = 0.62 makes every gap loop stable.
    assert r.metrics["final_max_abs_spacing_error_m"] < 1e-3
    assert r.metrics["collisions"] == 0
    assert set(r.trajectory.columns) == {"p", "v", "a", "u", "eps", "gap_err"}, "a law without states adds no column"
    assert r.metrics["design"] == {"k_gap": 1.0, "k_speed": 2.0}
    assert r.metrics["rk4_max_stable_step_s"] is None, "a law that knows no poles leaves the step unchecked"


def test_the_toy_backend_runs_the_thesis_law_as_the_ode_backend_does(toy, builtin_run):
    euler = run(load_scenario("hu2020-platoon-pf", backend="euler"))
    ode = builtin_run("hu2020-platoon-pf")
    assert euler.status == "succeeded" and euler.metrics["backend"] == "euler"
    np.testing.assert_array_equal(euler.trajectory.t, ode.trajectory.t)
    # Explicit Euler at 0.5 ms against RK4 at 2 ms: first-order error, far below the 25 mm peak.
    diff = np.abs(euler.trajectory.columns["eps"] - ode.trajectory.columns["eps"])[:, 1:]
    assert 0 < diff.max() < 1e-3
    assert euler.metrics.keys() - {"euler_step_s"} == ode.metrics.keys() - {"rk4_max_stable_step_s"}


@pytest.mark.sumo
def test_the_toy_law_reads_v2v_packets_on_sumo(toy_on_ode):
    over = {**TOY, "communication.loss.model": "none", "communication.delay": 0.0}
    r = run(load_scenario("platoon-v2v-pf", over))
    m = r.metrics
    assert r.status == "succeeded", r.message
    assert m["communication"] == "v2v" and m["packets_delivered"] > 0
    assert m["collisions"] == 0 and m["sumo_collisions"] == [] and m["max_sumo_position_mismatch_m"] < 1e-6
    # Fresh 10 Hz packets extrapolated by their age: the law behaves as it does on exact states.
    assert m["final_max_abs_spacing_error_m"] < 1e-3
    peak = toy_on_ode.metrics["max_abs_spacing_error_m"]
    assert m["max_abs_spacing_error_m"] == pytest.approx(peak, rel=0.02)


@pytest.mark.service
def test_the_command_line_and_the_service_run_a_plugin_into_the_same_run_folder(toy, plugin_env, tmp_path):
    file = tmp_path / "toy.yaml"
    file.write_text(yaml.safe_dump(toy_scenario()))
    local = run(load_scenario(file), out=tmp_path / "local")
    assert local.status == "succeeded", local.message
    shape = folder_shape(tmp_path / "local")
    assert shape == {
        "scenario.json",
        "metrics.json",
        "timeseries.csv",
        "plots/positions.png",
        "plots/velocities.png",
        "plots/accelerations.png",
        "plots/spacing_errors.png",
        "plots/gaps.png",
        "plots/overview.png",
    }
    expected = {k: v for k, v in json.loads((tmp_path / "local" / "metrics.json").read_text()).items()}

    script = Path(sys.executable).with_name("platoon")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "platoon"]
    cli = subprocess.run(
        [*cmd, "run", str(file), "--out", str(tmp_path / "cli")],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **plugin_env},
    )
    assert cli.returncode == 0, cli.stderr
    assert folder_shape(tmp_path / "cli") == shape
    listed = subprocess.run(
        [*cmd, "list", "backends"], capture_output=True, text=True, env={**os.environ, **plugin_env}
    )
    assert "platoon\teuler\texplicit Euler" in listed.stdout.splitlines()
    from_cli = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert {k: v for k, v in from_cli.items() if k not in WALL_CLOCK | {"plots"}} == {
        k: v for k, v in expected.items() if k not in WALL_CLOCK | {"plots"}
    }

    with serving(tmp_path / "svc", 1, env=plugin_env) as url, httpx.Client(base_url=url, timeout=10) as c:
        rid = c.post("/v1/runs", json={"scenario": toy_scenario()}).json()["id"]
        deadline = time.monotonic() + 120
        while (status := c.get(f"/v1/runs/{rid}").json()["status"]) in ("queued", "running"):
            assert time.monotonic() < deadline
            time.sleep(0.2)
        assert status == "succeeded"
        remote = c.get(f"/v1/runs/{rid}/metrics").json()
        plots = c.get(f"/v1/runs/{rid}/plots").json()
        header = c.get(f"/v1/runs/{rid}/timeseries").text.splitlines()[0]
    assert {k: v for k, v in remote.items() if k not in WALL_CLOCK} == {
        k: v for k, v in expected.items() if k not in WALL_CLOCK
    }
    assert sorted(plots) == sorted(p.removeprefix("plots/") for p in shape if p.startswith("plots/"))
    assert header == "t,agent,p,v,a,u,eps,gap_err"


def test_a_broken_plugin_is_named_and_the_rest_still_works(tmp_path):
    info = tmp_path / "broken_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[platoon.plugins]\nbroken = no_such_module_anywhere:register\n")
    script = Path(sys.executable).with_name("platoon")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "platoon"]
    out = subprocess.run(
        [*cmd, "list", "backends"], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(tmp_path)}
    )
    assert out.returncode == 0
    assert "platoon plugin 'broken' (no_such_module_anywhere:register) failed to load" in out.stderr
    assert "platoon\tsumo" in out.stdout
