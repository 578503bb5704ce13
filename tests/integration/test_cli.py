"""The command line, run as a user runs it: a subprocess, real files, exit codes."""

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.terminal import on_terminal, platoon_command

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def platoon(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*platoon_command(), *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def children_cpu_s() -> float:
    """The CPU time this process's finished children used [s]: unlike the wall clock, a loaded machine does not
    stretch it."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def test_list_names_every_builtin():
    out = platoon("list")
    assert out.returncode == 0
    names = [line.split("\t")[0] for line in out.stdout.splitlines()]
    assert {"hu2020-platoon-pf", "hu2020-platoon-tpf", "hu2020-platoon-linkfail"} <= set(names)
    assert all("\t" in line and line.split("\t")[1] for line in out.stdout.splitlines())


def test_list_shows_what_the_registries_hold():
    backends = [line.split("\t")[:2] for line in platoon("list", "backends").stdout.splitlines()]
    assert ["platoon", "ode"] in backends and ["platoon", "sumo"] in backends and ["swarm", "ode"] in backends
    laws = dict(line.split("\t") for line in platoon("list", "controllers").stdout.splitlines())
    assert list(laws) == ["acc", "consensus", "hu2020-adaptive", "path-cacc", "ploeg-cacc", "sumo-acc", "sumo-cacc"]
    assert laws["hu2020-adaptive"].startswith("the distributed adaptive protocol")
    kinds = [line.split("\t")[0] for line in platoon("list", "kinds").stdout.splitlines()]
    assert kinds == ["containment", "platoon", "swarm", "tracking"]
    nets = {line.split("\t")[0]: line.split("\t")[2] for line in platoon("list", "networks").stdout.splitlines()}
    assert nets["highway"] == "main" and nets["onramp"] == "main ramp"


def test_gains_reproduce_the_printed_design_with_tau0_071():
    out = platoon("gains", "hu2020-platoon-pf", "--set", "vehicles.0.tau=0.71")
    assert out.returncode == 0, out.stderr
    g = json.loads(out.stdout)
    np.testing.assert_allclose(
        g["P"], [[180.287, 112.517, 7.1], [112.517, 195.7535, 12.8004], [7.1, 12.8004, 7.2787]], atol=5e-5
    )
    np.testing.assert_allclose(g["K"], [-10, -18.0287, -10.2517], atol=5e-5)
    builtin = json.loads(platoon("gains", "hu2020-platoon-pf").stdout)
    np.testing.assert_allclose(builtin["K"], [-10, -17.8426, -9.9178], atol=5e-5)


def test_run_writes_the_run_folder(tmp_path):
    out = platoon("run", "hu2020-platoon-pf", "--out", str(tmp_path / "pf"))
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "pf"
    assert f"plots:      {folder / 'plots'}" in out.stdout
    assert "%|" not in out.stderr, "no progress bar when stderr is not a terminal"
    metrics = json.loads((folder / "metrics.json").read_text())
    for key in (
        "max_abs_spacing_error_m",
        "final_max_abs_spacing_error_m",
        "settling_time_s",
        "settle_tol_m",
        "string_stability_ratio",
        "min_gap_m",
        "collisions",
        "spanning_tree_lost_s",
        "per_vehicle",
        "kind",
        "backend",
        "status",
        "wall_time_s",
    ):
        assert key in metrics, key
    assert metrics["status"] == "succeeded" and metrics["backend"] == "ode" and metrics["kind"] == "platoon"
    assert set(metrics["per_vehicle"][0]) >= {"id", "max_abs_spacing_error_m", "final_coupling_weight"}
    scenario = json.loads((folder / "scenario.json").read_text())
    assert scenario["vehicles"][3]["drag_coefficient"] == 0.35  # resolved: defaults written out
    header, first = (folder / "timeseries.csv").read_text().splitlines()[:2]
    assert header == "t,agent,p,v,a,u,eps,gap_err,xi"
    assert first == "0,v0,200,8,0,0,,,"
    for name in ("positions", "velocities", "accelerations", "coupling_weights", "spacing_errors", "gaps", "overview"):
        png = (folder / "plots" / f"{name}.png").read_bytes()
        assert png.startswith(PNG_MAGIC) and len(png) > 10_000, name
    assert not list(folder.rglob(".*.tmp")), "no temporary files left behind"


def test_run_overrides_and_no_plots(tmp_path):
    out = platoon(
        "run",
        "hu2020-platoon-tpf",
        "--out",
        str(tmp_path),
        "--no-plots",
        "--set",
        "duration=12",
        "--set",
        "controller.phi=20",
        "--backend",
        "ode",
    )
    assert out.returncode == 0, out.stderr
    scenario = json.loads((tmp_path / "scenario.json").read_text())
    assert scenario["duration"] == 12 and scenario["controller"]["phi"] == 20
    assert not (tmp_path / "plots").exists()


def test_progress_bar_on_a_terminal(tmp_path):
    code, _, text = on_terminal(["run", "hu2020-platoon-pf", "--no-plots", "--out", str(tmp_path)])
    assert code == 0
    assert "hu2020-platoon-pf: 100%" in text and "40.0/40.0 s simulated" in text


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("run", "hu2020-platoon-pf", "--set", "vehicles.2.mass=-5"), "vehicles.2.mass: Input should be greater"),
        (("run", "hu2020-platoon-pf", "--set", "vehicles.2.tau=0"), "vehicles.2.tau: Input should be greater than 0"),
        (("run", "hu2020-platoon-pf", "--set", "spacing.d_r=4"), "spacing.d_r: 4 m leaves a bumper-to-bumper gap"),
        (("run", "hu2020-platoon-pf", "--set", "duration=-1"), "duration: Input should be greater than 0"),
        (("run", "hu2020-platoon-pf", "--set", "integrator.step=0"), "integrator.step: Input should be greater than 0"),
        (("run", "hu2020-platoon-pf", "--set", "integrator.step=0.01"), "largest safe step is 0.009"),
        (("run", "hu2020-platoon-pf", "--set", "controller.phi=0.5"), "below Theorem 6.3.1's bound"),
        (("run", "hu2020-platoon-pf", "--set", "controler.phi=1"), "no field 'controler' here"),
        (("run", "hu2020-platoon-pf", "--set", "duration"), "expected PATH=VALUE"),
        (
            ("run", "hu2020-platoon-pf", "--backend", "gazebo"),
            "backend: unknown backend 'gazebo' for platoon scenarios",
        ),
        (("run", "no-such-scenario"), "neither a built-in scenario"),
        (("gains", "hu2020-platoon-pf", "--set", "vehicles.0.mass=0"), "vehicles.0.mass: Input should be greater"),
    ],
)
def test_bad_input_exits_non_zero_with_a_message_and_no_traceback(tmp_path, args, message):
    out = platoon(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert message in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and "Traceback" not in out.stdout
    assert not (tmp_path / "runs").exists(), "a refused run writes nothing"


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("run", "hu2020-platoon-pf", "--set", "duration=1e12"), "duration"),
        (("run", "hu2020-platoon-pf", "--set", "integrator.record_interval=1e-9"), "integrator.record_interval"),
        (
            ("run", "hu2020-platoon-pf", "--set", "topology.random_failures={rate: 2000, mean_outage: 0.0001}"),
            "topology.random_failures",
        ),
        (("gains", "hu2020-trirotor-hexagon", "--set", "switch_period=1e-6"), "switch_period"),
    ],
)
def test_a_run_beyond_the_machine_budget_is_refused_in_one_line_before_it_starts(tmp_path, args, field):
    """Without the budget these ended in a numpy MemoryError traceback or minutes of drawing failures."""
    before = children_cpu_s()
    out = platoon(*args, cwd=tmp_path)
    assert children_cpu_s() - before < 60  # the interpreter's start-up; refusing is a linear pass
    assert out.returncode == 2
    [line] = out.stderr.splitlines()
    assert line.startswith(f"platoon: error: over the run's limits: {field}: ") and "--no-limits lifts" in line
    assert "Traceback" not in out.stdout and not (tmp_path / "runs").exists()


def test_no_limits_lifts_the_budget():
    refused = platoon("gains", "hu2020-platoon-pf", "--set", "duration=1e9")
    assert refused.returncode == 2 and "5e+11 integration steps" in refused.stderr
    lifted = platoon("gains", "hu2020-platoon-pf", "--set", "duration=1e9", "--no-limits")
    assert lifted.returncode == 0 and json.loads(lifted.stdout)["gamma"] == 100.0


def test_invalid_file_names_its_fields(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "duration: 10\nvehicles:\n  - {id: a, mass: 1000, tau: 0.5}\n  - {id: b, mass: 1000, tau: 0.5}\n"
        "spacing: {d_r: 6}\ntopology:\n  links: [{from: a, to: c}]\n"
    )
    out = platoon("run", str(bad))
    assert out.returncode == 2
    assert "topology.links.0.to: unknown vehicle 'c'" in out.stderr


def test_fail_on_makes_an_unsafe_run_exit_1(tmp_path):
    out = platoon("run", "hu2020-platoon-pf", "--out", str(tmp_path), "--no-plots", "--fail-on", "time_gap,ttc")
    assert out.returncode == 1
    assert "unsafe on backend ode" in out.stdout and "time_gap of v1 at t = 0 s" in out.stdout
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "unsafe"
    bad = platoon("run", "hu2020-platoon-pf", "--no-plots", "--fail-on", "wobble", cwd=tmp_path)
    assert bad.returncode == 2 and "metrics.fail_on: unknown conditions ['wobble']" in bad.stderr


def test_a_diverged_run_exits_1_and_keeps_its_folder(tmp_path):
    out = platoon(
        "run", "hu2020-platoon-pf", "--out", str(tmp_path), "--no-plots", "--set", "metrics.divergence_threshold=0.01"
    )
    assert out.returncode == 1
    assert "diverged" in out.stdout
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "diverged"


@pytest.mark.parametrize(
    "args",
    [
        ("run", "hu2020-platoon-pf", "--out", "{file}"),
        ("run", "hu2020-platoon-pf", "--out", "{file}/run"),
        ("batch", "hu2020-platoon-linkfail-montecarlo", "--out", "{file}"),
        ("analyse", "hu2020-platoon-pf", "--out", "{file}"),
    ],
)
def test_an_out_folder_that_cannot_be_written_is_refused_before_the_run(tmp_path, args):
    """Without the check the run simulated to its end and then lost everything to a traceback."""
    taken = tmp_path / "taken"
    taken.write_text("mine\n")
    before = children_cpu_s()
    out = platoon(*(a.format(file=taken) for a in args), cwd=tmp_path)
    assert children_cpu_s() - before < 60  # the interpreter's start-up, not a batch of simulations
    assert out.returncode == 2
    assert out.stderr.splitlines()[-1] == f"platoon: error: --out: {taken} is a file, not a folder"
    assert "Traceback" not in out.stderr and taken.read_text() == "mine\n"
    assert not (tmp_path / "runs").exists() and not (tmp_path / "batches").exists()


def test_run_on_sumo_from_the_command_line(tmp_path):
    out = platoon(
        "run",
        "hu2020-platoon-pf",
        "--backend",
        "sumo",
        "--no-plots",
        "--out",
        str(tmp_path),
        "--set",
        "duration=15",
        "--set",
        "sumo.fcd_output=true",
    )
    assert out.returncode == 0, out.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["backend"] == "sumo" and metrics["status"] == "succeeded"
    assert (tmp_path / "fcd.xml").is_file()
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0]
    assert header == "t,agent,p,v,a,u,eps,gap_err,xi,gap,fallback"


@pytest.mark.parametrize(
    ("name", "keys"),
    [
        ("hu2020-fcc-satellites", {"K2", "P", "Gamma"}),
        ("hu2020-tgft-surveillance", {"K", "P", "Gamma"}),
        ("hu2020-trirotor-hexagon", {"K", "c", "F"}),
        ("hu2020-platoon-twolane", {"platoons"}),
    ],
)
def test_gains_of_every_kind(name, keys):
    out = platoon("gains", name)
    assert out.returncode == 0, out.stderr
    assert keys <= set(json.loads(out.stdout))


def test_run_of_another_kind_from_the_command_line(tmp_path):
    out = platoon("run", "hu2020-fcc-robots", "--set", "duration=10", "--no-plots", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "final_max_formation_error" in out.stdout
    assert json.loads((tmp_path / "metrics.json").read_text())["kind"] == "containment"


def test_serve_refuses_bad_settings_naming_the_variable(tmp_path):
    env = {**os.environ, "PLATOON_DATA_DIR": str(tmp_path), "PLATOON_API_KEY": "kéy", "PLATOON_WORKERS": "0"}
    done = subprocess.run(
        [sys.executable, "-m", "platoon", "serve", "--port", "1"], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "PLATOON_WORKERS: Input should be greater than or equal to 1" in done.stderr
    assert "PLATOON_API_KEY: must be printable ASCII" in done.stderr


def test_a_run_off_a_terminal_prints_its_progress_as_lines(tmp_path, monkeypatch, capsys):
    import re

    from platoon import cli

    monkeypatch.setattr(cli, "PROGRESS_LINE_EVERY_S", 0.0)  # every sample, instead of every 30 s of the run
    args = ["run", "hu2020-platoon-pf", "--set", "duration=2", "--no-plots", "--out", str(tmp_path / "r")]
    assert cli.main(args) == 0
    err = capsys.readouterr().err
    found = re.findall(r"^hu2020-platoon-pf: ([0-9.e+-]+)/2 s simulated in \d+ s(, ETA \d+ s)?$", err, re.M)
    times = [float(t) for t, _ in found]
    # pf records every 0.01 s: a line per sample from the first, and an ETA once time has moved.
    assert len(times) == 201 and times == sorted(times) and times[0] == 0.0 and times[-1] == 2.0
    assert all(eta for t, (_, eta) in zip(times, found, strict=True) if t > 0)
