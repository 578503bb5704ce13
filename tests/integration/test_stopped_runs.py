"""A run stopped on request (Ctrl-C in ``platoon run``, :class:`RunStopped` from ``progress``) ends
``cancelled`` and keeps, sample for sample, what it computed up to the stop."""

import json
import re
import signal

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.errors import RunStopped
from tests.terminal import on_terminal

STOP_S = 5.0


def stop_at(t_stop: float):
    def progress(t: float) -> None:
        if t >= t_stop:
            raise RunStopped(f"stopped at t = {t:g} s")

    return progress


@pytest.mark.parametrize(
    ("name", "backend"),
    [
        ("hu2020-platoon-linkfail", None),
        ("hu2020-platoon-pf", "sumo"),
        ("hu2020-platoon-pf", "highway"),
        ("hu2020-trirotor-hexagon", None),
        ("hu2020-fcc-robots", None),
        ("hu2020-tgft-surveillance", None),
    ],
)
def test_a_stopped_run_keeps_the_samples_of_the_whole_run_up_to_the_stop(builtin_run, tmp_path, name, backend):
    stopped = run(load_scenario(name, backend=backend), out=tmp_path, progress=stop_at(STOP_S))
    assert stopped.status == "cancelled"
    t = stopped.trajectory.t
    assert t[-1] >= STOP_S > t[-2] and stopped.message == f"stopped at t = {t[-1]:g} s"
    whole = builtin_run(name, backend)
    assert whole.status == "succeeded" and whole.trajectory.t.size > t.size
    np.testing.assert_array_equal(t, whole.trajectory.t[: t.size])
    for column, values in stopped.trajectory.columns.items():
        np.testing.assert_array_equal(values, whole.trajectory.columns[column][: t.size], err_msg=column)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["status"] == "cancelled" and saved["message"] == stopped.message
    assert len(saved["plots"]) >= 3


def test_a_stopped_comparison_keeps_the_law_it_was_running_and_names_those_not_run(tmp_path):
    changes = {"duration": 10, "compare": [{"law": "acc"}, {"law": "hu2020-adaptive"}]}
    # The comparison's progress covers both laws in turn: 2 s of it is 4 s into the first.
    r = run(load_scenario("hu2020-platoon-pf", changes), out=tmp_path, progress=stop_at(2.0))
    assert r.status == "cancelled"
    assert r.message == "acc: cancelled; not run: hu2020-adaptive"
    [row] = r.metrics["comparison"]
    assert row["label"] == "acc" and row["status"] == "cancelled" and row["t_end_s"] == pytest.approx(4.0)
    assert (tmp_path / "runs" / "acc" / "metrics.json").is_file()
    assert not (tmp_path / "runs" / "hu2020-adaptive").exists()


def test_ctrl_c_ends_platoon_run_with_its_folder_and_exit_130(tmp_path):
    """The first Ctrl-C stops at the next sample; the folder holds the run up to there, as a shorter run
    of the same scenario computes it."""
    out = tmp_path / "run"
    sent = []

    def ctrl_c_once_past_20_s(text: str, proc) -> None:
        reached = [float(x) for x in re.findall(r"([\d.]+)/4000\.0 s simulated", text)]
        if not sent and reached and max(reached) >= 20.0:
            proc.send_signal(signal.SIGINT)  # the bar is drawn: the run, and its handler, have started
            sent.append(True)

    args = ["run", "hu2020-platoon-pf", "--set", "duration=4000", "--no-plots", "--out", str(out)]
    code, stdout, text = on_terminal(args, ctrl_c_once_past_20_s)
    assert sent, text
    assert code == 130, (stdout, text)
    assert "stopping at the next sample" in text and "Traceback" not in text
    saved = json.loads((out / "metrics.json").read_text())
    t_end = saved["t_end_s"]
    assert saved["status"] == "cancelled" and saved["message"] == f"stopped by Ctrl-C at t = {t_end:.6g} s"
    assert 20.0 <= t_end < 4000.0 and "cancelled on backend ode" in stdout
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == pytest.approx(t_end)
    short = run(load_scenario("hu2020-platoon-pf", {"duration": 20.0}))
    kept = [r.split(",") for r in rows[1 : 1 + 6 * short.trajectory.t.size]]
    header = rows[0].split(",")
    p = np.array([float(r[header.index("p")]) for r in kept]).reshape(short.trajectory.t.size, 6)
    np.testing.assert_allclose(p, short.trajectory.columns["p"], rtol=1e-9)  # the CSV's ten digits
