"""``platoon batch``: one table on the local pool and on Dask; killed, it resumes; a bad sweep costs nothing."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from platoon.batch import load_sweep, run_batch
from platoon.batch.task import run_task
from platoon.cli import main
from platoon.errors import ScenarioError

pytestmark = pytest.mark.slow

PHI, TAU = [10, 20], [0.4, 0.5, 0.6]
SWEEP = {
    "name": "phi-tau",
    "base": "hu2020-platoon-pf",
    # The leader's input ends at 12 s; 14 s leaves the errors decaying, so the metrics depend on phi and tau.
    "set": {"duration": 14.0},
    "grid": {"controller.phi": PHI, "vehicles.1.tau": TAU},
    "seeds": 2,
    "metrics": ["final_max_abs_spacing_error_m", "max_abs_spacing_error_m"],
}
METRICS = SWEEP["metrics"]


def rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open() as f:
        return list(csv.DictReader(f))


def without_wall_time(table: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in table]


@pytest.fixture(scope="module")
def pooled(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pool")
    outcome = run_batch(load_sweep(SWEEP), out, workers=2)
    assert outcome.ran == 12 and outcome.skipped == 0 and not outcome.interrupted
    return out


def test_a_grid_gives_a_row_per_point_and_seed_with_its_axis_values(pooled):
    table = rows(pooled)
    axes = ["controller.phi", "vehicles.1.tau"]
    assert list(table[0]) == ["task", "point", "key", *axes, "seed", "status", "reason", *METRICS, "wall_time_s"]
    assert len(table) == 12
    expected = [(phi, tau, seed) for phi in PHI for tau in TAU for seed in (0, 1)]
    assert [(int(r["controller.phi"]), float(r["vehicles.1.tau"]), int(r["seed"])) for r in table] == expected
    assert {r["status"] for r in table} == {"succeeded"}
    # Theorem 6.3.1: a larger phi couples harder, so the peak spacing error of each tau is smaller.
    peak = {(int(r["controller.phi"]), float(r["vehicles.1.tau"])): float(r["max_abs_spacing_error_m"]) for r in table}
    assert all(peak[(20, tau)] < peak[(10, tau)] for tau in TAU)
    assert len({peak[(10, tau)] for tau in TAU}) == 3, "the tau axis must reach the vehicle"
    parquet = pq.read_table(pooled / "results.parquet").to_pylist()
    assert [r["max_abs_spacing_error_m"] for r in parquet] == [float(r["max_abs_spacing_error_m"]) for r in table]
    summary = list(csv.DictReader((pooled / "summary.csv").open()))
    assert len(summary) == 6 and all(float(s["succeeded_fraction"]) == 1.0 for s in summary)
    plots = {p.name for p in (pooled / "plots").glob("*.png")}
    assert {"max_abs_spacing_error_m_heatmap.png", "max_abs_spacing_error_m_by_controller_phi.png"} <= plots


def test_the_local_pool_dask_and_one_process_give_identical_metrics(pooled, tmp_path):
    pytest.importorskip("distributed")
    outcome = run_batch(load_sweep(SWEEP), tmp_path, workers=2, scheduler="local", plots=False)
    assert outcome.ran == 12
    assert without_wall_time(rows(tmp_path)) == without_wall_time(rows(pooled))
    plan = load_sweep(SWEEP)
    for task, line in zip(plan.tasks[:2], outcome.lines, strict=False):
        here = run_task(task.scenario)
        assert all(here["metrics"][m] == line[m] for m in METRICS)


def test_running_into_the_same_folder_again_runs_nothing(pooled):
    before = without_wall_time(rows(pooled))
    outcome = run_batch(load_sweep(SWEEP), pooled, workers=2, plots=False)
    assert (outcome.ran, outcome.skipped) == (0, 12)
    assert without_wall_time(rows(pooled)) == before


def test_a_batch_killed_midway_completes_only_the_missing_tasks(pooled, tmp_path):
    sweep = tmp_path / "phi-tau.yaml"
    sweep.write_text(yaml.safe_dump(SWEEP))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "platoon", "batch", str(sweep), "--out", str(out), "--workers", "1", "--no-plots"]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while len(list((out / "tasks").glob("*.json"))) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode()
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(1.5)  # the orphaned worker notices within its parent check and exits without storing anything
    done = len(list((out / "tasks").glob("*.json")))
    assert 2 <= done < 12
    outcome = run_batch(load_sweep(sweep), out, workers=2, plots=False)
    assert (outcome.skipped, outcome.ran) == (done, 12 - done)
    assert without_wall_time(rows(out)) == without_wall_time(rows(pooled))


def test_a_path_that_does_not_exist_or_a_refused_value_is_rejected_before_any_task(tmp_path, capsys):
    bad_path = {**SWEEP, "grid": {"controller.phi": PHI, "vehicles.1.tauu": TAU}}
    with pytest.raises(ScenarioError, match=r"grid\.vehicles\.1\.tauu: point 0 \(.*\): vehicles\.1\.tauu: no field"):
        load_sweep(bad_path)
    bad_value = {**SWEEP, "grid": {"controller.phi": [10, -1]}}
    with pytest.raises(ScenarioError, match=r"grid\.controller\.phi: point 1 \(controller\.phi=-1\): controller\.phi"):
        load_sweep(bad_value)
    sweep = tmp_path / "bad.yaml"
    sweep.write_text(yaml.safe_dump(bad_value))
    assert main(["batch", str(sweep), "--out", str(tmp_path / "out")]) == 2
    assert "grid.controller.phi" in capsys.readouterr().err
    assert not (tmp_path / "out").exists(), "nothing starts for a refused sweep"


def test_a_point_the_design_refuses_is_a_refused_row_and_the_rest_complete(tmp_path):
    sweep = tmp_path / "steps.yaml"
    sweep.write_text(
        yaml.safe_dump(
            {"base": "hu2020-platoon-tpf", "set": {"duration": 2.0}, "grid": {"integrator.step": [0.002, 0.05]}}
        )
    )
    command = [sys.executable, "-m", "platoon", "batch", str(sweep), "--out", str(tmp_path / "out"), "--no-plots"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    # Standard error is no terminal here: the progress comes as lines, the last one at the end.
    assert "batch: 2/2 done, 1 not succeeded, 0 left" in done.stderr
    assert "tasks: 1 refused, 1 succeeded" in done.stdout
    ok, refused = rows(tmp_path / "out")
    assert ok["status"] == "succeeded" and refused["status"] == "refused"
    assert "largest safe step" in refused["reason"] and refused["max_abs_spacing_error_m"] == ""


def dies_at_phi_20(scenario: dict, folder: str | None, plots: bool, marker: str) -> dict:
    """A task function whose worker process dies at ``controller.phi = 20`` (a simulator's crash, say)."""
    Path(marker).write_text(str(os.getpid()))
    if scenario["controller"]["phi"] == 20:
        os._exit(3)
    return run_task(scenario, folder, plots, marker)


def test_a_task_that_kills_its_worker_is_retried_then_failed_and_the_others_complete():
    from platoon.batch.runner import _local

    plan = load_sweep({"base": "hu2020-platoon-pf", "set": {"duration": 1.0}, "grid": {"controller.phi": [10, 20, 30]}})
    got = {key: (row, stored) for key, row, stored in _local(plan.tasks, 2, 1, lambda t: None, False, dies_at_phi_20)}
    phi = {t.key: t.values["controller.phi"] for t in plan.tasks}
    died = [key for key, (row, _) in got.items() if row["status"] != "succeeded"]
    assert [phi[k] for k in died] == [20] and len(got) == 3
    row, stored = got[died[0]]
    assert row["status"] == "failed" and "died 2 times (--retries 1)" in row["reason"] and not stored
    assert all(stored for key, (_, stored) in got.items() if key not in died)


def test_ctrl_c_keeps_what_is_done_and_says_the_rest_is_pending(tmp_path):
    sweep = tmp_path / "phi-tau.yaml"
    sweep.write_text(yaml.safe_dump(SWEEP))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "platoon", "batch", str(sweep), "--out", str(out), "--workers", "1", "--no-plots"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(list((out / "tasks").glob("*.json"))) < 1:
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "run the same command again" in err
    table = rows(out)
    done = len(list((out / "tasks").glob("*.json")))
    assert len(table) == 12 and sum(r["status"] == "succeeded" for r in table) == done < 12
    assert {r["status"] for r in table} == {"succeeded", "pending"}
    assert yaml.safe_load((out / "batch.json").read_text())["state"] == "interrupted"


def test_a_stored_scenario_id_is_a_base_and_kept_runs_have_their_folders(tmp_path, monkeypatch):
    from platoon.cli import _stored_scenario
    from platoon.scenario.load import read_source
    from services import crud
    from services.core.config import Settings
    from services.core.db import make_engine

    monkeypatch.setenv("PLATOON_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("PLATOON_DATABASE_URL", raising=False)
    (tmp_path / "data").mkdir()
    body = read_source("hu2020-platoon-pf") | {"duration": 1.0}
    stored = crud.create_scenario(engine=make_engine(Settings().url), name="pf", kind="platoon", body=body)
    plan = load_sweep({"base": stored.id, "grid": {"controller.phi": [10, 20]}}, stored=_stored_scenario)
    assert [t.scenario["duration"] for t in plan.tasks] == [1.0, 1.0]
    outcome = run_batch(plan, tmp_path / "out", workers=1, keep_runs=True, plots=False)
    for task in plan.tasks:
        kept = yaml.safe_load((tmp_path / "out" / "runs" / task.key / "metrics.json").read_text())
        line = outcome.lines[task.index]
        assert kept["status"] == line["status"] == "succeeded"
        assert kept["max_abs_spacing_error_m"] == line["max_abs_spacing_error_m"]


def test_a_run_folder_that_cannot_be_written_keeps_the_row_and_a_rerun_writes_it(tmp_path, capsys):
    sweep = tmp_path / "phi.yaml"
    sweep.write_text(
        yaml.safe_dump({"base": "hu2020-platoon-pf", "set": {"duration": 1.0}, "grid": {"controller.phi": [10, 20]}})
    )
    out = tmp_path / "out"
    plan = load_sweep(str(sweep))
    blocked = plan.tasks[0].key
    (out / "runs").mkdir(parents=True)
    (out / "runs" / blocked).write_text("a file where the run folder goes")
    command = ["batch", str(sweep), "--out", str(out), "--workers", "1", "--keep-runs", "--no-plots"]
    assert main(command) == 1
    assert "1 run folders not written (run_folder_error): run again" in capsys.readouterr().out
    first = {r["key"]: r for r in rows(out)}
    assert {r["status"] for r in first.values()} == {"succeeded"}  # the runs did succeed
    stored = yaml.safe_load((out / "tasks" / f"{blocked}.json").read_text())
    assert stored["metrics"]["run_folder_error"].startswith(("FileExistsError", "NotADirectoryError"))
    assert yaml.safe_load((out / "batch.json").read_text())["unwritten_run_folders"] == 1

    (out / "runs" / blocked).unlink()
    assert main(command) == 0
    assert "ran 1, found 1 done" in capsys.readouterr().out
    kept = yaml.safe_load((out / "runs" / blocked / "metrics.json").read_text())
    again = {r["key"]: r for r in rows(out)}
    assert kept["status"] == again[blocked]["status"] == "succeeded"
    assert again[blocked]["max_abs_spacing_error_m"] == first[blocked]["max_abs_spacing_error_m"]
    assert float(again[blocked]["max_abs_spacing_error_m"]) == pytest.approx(kept["max_abs_spacing_error_m"])


def test_a_summary_plot_that_cannot_be_drawn_leaves_the_tables_and_a_finished_state(tmp_path, monkeypatch):
    import platoon.batch.plots

    def broken(*args, **kwargs):
        raise OverflowError("Exceeded cell block limit")

    monkeypatch.setattr(platoon.batch.plots, "summary_plots", broken)
    plan = load_sweep({"base": "hu2020-platoon-pf", "set": {"duration": 1.0}, "grid": {"controller.phi": [10, 20]}})
    outcome = run_batch(plan, tmp_path / "out", workers=1)
    state = yaml.safe_load((tmp_path / "out" / "batch.json").read_text())
    assert state["state"] == "done" and state["plot_error"] == "OverflowError: Exceeded cell block limit"
    assert outcome.plot_error == state["plot_error"] and outcome.counts() == {"succeeded": 2}
    assert [r["status"] for r in rows(tmp_path / "out")] == ["succeeded", "succeeded"]
