"""The baseline controllers on a 10-vehicle heterogeneous platoon, side by side with the thesis's law.

Each law keeps its own gap target (Plexe's): ACC ``2 + 1.5 v``, PATH CACC 5 m,
Ploeg ``2 + 0.5 v``, consensus ``15 + 0.8 v`` [m], so after the Chapter 6
disturbance (the leader gains 2 m/s) every gap settles where its law puts it
at the leader's final speed.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.errors import ScenarioError

TAUS = (0.51, 0.55, 0.62, 0.52, 0.33, 0.48, 0.40, 0.58, 0.36, 0.45)  # [s] Table 6.1's, then four more
MASSES = (1753, 1837, 1942, 1764, 1029, 1688, 1500, 1900, 1200, 1600)  # [kg]
LAWS = ("hu2020-adaptive", "acc", "path-cacc", "ploeg-cacc", "consensus")
# [m], [s]: the bumper gap each baseline keeps at standstill and its time headway (module docstring).
TARGETS = {"acc": (2.0, 1.5), "path-cacc": (5.0, 0.0), "ploeg-cacc": (2.0, 0.5), "consensus": (15.0, 0.8)}


def ten(pf_data: dict, **more) -> dict:
    data = dict(pf_data)
    # Consensus keeps 15 m + 0.8 v: nine such gaps need the leader well down the route.
    data["initial"] = {**data["initial"], "leader": {"position": 400.0, "speed": 8.0, "acceleration": 0.0}}
    data["vehicles"] = [{"id": f"v{k}", "mass": m, "tau": t} for k, (m, t) in enumerate(zip(MASSES, TAUS, strict=True))]
    data.update(
        duration=30.0,
        topology={"preset": "plf"},
        compare=[{"law": law} for law in LAWS],
        # The thesis's law sub-steps to 2 ms where its poles ask for it; the baselines' are slow.
        integrator={"method": "rk4", "step": 0.004, "record_interval": 0.1},
        **more,
    )
    return data


@pytest.fixture(scope="module")
def compared() -> dict:
    import copy

    from platoon.scenario.load import read_source

    out = {}
    for backend in ("ode", "sumo"):
        out[backend] = run(load_scenario(ten(copy.deepcopy(read_source("hu2020-platoon-pf"))), backend=backend))
    return out


def final_gaps(result, label: str) -> np.ndarray:
    tr = result.trajectory
    ids = [f"{label}/v{k}" for k in range(10)]
    p = tr.columns["p"][:, [tr.agents.index(i) for i in ids]]
    done = ~np.isnan(p[:, 0])
    lengths = np.array([v.length for v in result.scenario.vehicles])
    return p[done][-1, :-1] - p[done][-1, 1:] - lengths[:-1]


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("backend", ["ode", "sumo"])
def test_every_baseline_keeps_ten_heterogeneous_vehicles_apart(compared, backend):
    result = compared[backend]
    rows = {r["label"]: r for r in result.metrics["comparison"]}
    assert list(rows) == list(LAWS)
    assert result.status == "succeeded", result.message
    for label, row in rows.items():
        assert row["status"] == "succeeded", (label, row["message"])
        assert row["collisions"] == 0 and row["min_gap_m"] > 0.5, label
        # The table carries the safety and comfort figures too.
        assert {"min_time_gap_s", "min_ttc_s", "peak_abs_accel_mps2", "gap_string_stability_ratio"} <= row.keys()
    v0, v_end = 8.0, 8.0 + 2.0  # [m/s] the leader's 1 m/s^2 for 2 s
    for label, (s0, h) in TARGETS.items():
        gaps = final_gaps(result, label)
        if label == "consensus":
            # Plexe's consensus gains (K / 1000) are slow: every gap on its way to the new one, none past it.
            assert np.all(gaps > s0 + h * v0 + 0.2) and np.all(gaps < s0 + h * v_end + 0.3), gaps
        else:
            assert gaps == pytest.approx(np.full(9, s0 + h * v_end), abs=0.3), label
    assert rows["hu2020-adaptive"]["max_abs_spacing_error_m"] < 0.05


@pytest.mark.slow
@pytest.mark.sumo
def test_sumo_and_ode_agree_on_every_baseline(compared):
    ode = {r["label"]: r for r in compared["ode"].metrics["comparison"]}
    sumo = {r["label"]: r for r in compared["sumo"].metrics["comparison"]}
    for label in LAWS:
        assert sumo[label]["max_abs_spacing_error_m"] == pytest.approx(ode[label]["max_abs_spacing_error_m"], rel=0.01)
        assert sumo[label]["min_gap_m"] == pytest.approx(ode[label]["min_gap_m"], abs=0.05)


def test_comparison_folder_holds_table_sub_runs_and_overlays(pf_data, tmp_path):
    pf_data.update(duration=14.0, compare=[{"law": "acc"}, {"law": "acc", "headway": 1.0}, {"law": "path-cacc"}])
    result = run(load_scenario(pf_data), out=tmp_path)
    rows = result.metrics["comparison"]
    assert [r["label"] for r in rows] == ["acc-1", "acc-2", "path-cacc"]
    # PATH CACC needs every follower to hear the leader: on PF it is refused, the others still run.
    assert [r["status"] for r in rows] == ["succeeded", "succeeded", "refused"]
    assert "v0->v2" in rows[2]["message"] and result.status == "refused"
    header = (tmp_path / "comparison.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["label", "law", "status", "message"] and "min_ttc_s" in header
    assert {p.name for p in (tmp_path / "runs").iterdir()} == {"acc-1", "acc-2", "path-cacc"}
    assert (tmp_path / "runs" / "acc-1" / "metrics.json").is_file()
    # The refused law's folder says why, and holds no samples.
    refused = json.loads((tmp_path / "runs" / "path-cacc" / "metrics.json").read_text())
    assert refused["status"] == "refused" and refused["refused_by"] == "DesignError"
    assert {"compare_gap_errors.png", "compare_gaps.png"} <= {p.name for p in (tmp_path / "plots").iterdir()}
    # One time axis, agents LABEL/VEHICLE; the shorter headway keeps the shorter gaps.
    assert result.trajectory.agents[:2] == ["acc-1/v0", "acc-1/v1"]
    assert rows[1]["min_gap_m"] < rows[0]["min_gap_m"]
    assert rows[0]["min_gap_m"] == pytest.approx(2.0 + 1.5 * 8.0, abs=1e-6)


def test_a_bad_compared_law_is_refused_by_its_place(pf_data):
    pf_data["compare"] = [{"law": "acc"}, {"law": "ploeg-cacc", "headway": -1}]
    with pytest.raises(ScenarioError, match=r"compare\.1\.headway"):
        load_scenario(pf_data)


def test_path_cacc_without_the_leader_links_is_refused_naming_the_topology(pf_data):
    pf_data["controller"] = {"law": "path-cacc"}
    r = run(load_scenario(pf_data))
    assert r.status == "refused" and r.metrics["refused_by"] == "DesignError"
    assert re.search(r"topology.*v0->v2", r.message)
    pf_data["controller"] = {"law": "path-cacc", "c1": 0.0}
    assert run(load_scenario(pf_data | {"duration": 1.0})).status == "succeeded"


@pytest.mark.sumo
def test_ploeg_over_v2v_feeds_the_sent_commands_forward(pf_data):
    pf_data.update(duration=20.0, controller={"law": "ploeg-cacc"}, integrator={"step": 0.005, "record_interval": 0.05})
    ideal = run(load_scenario(pf_data, backend="sumo"))
    pf_data["communication"] = {"mode": "v2v", "beacon_period": 0.01}
    v2v = run(load_scenario(pf_data, backend="sumo"))
    pf_data["controller"]["feedforward"] = "acceleration"
    measured = run(load_scenario(pf_data, backend="sumo"))
    peak = {k: r.metrics["max_abs_spacing_error_m"] for k, r in (("ideal", ideal), ("v2v", v2v), ("a", measured))}
    # Packets every 10 ms carry the commands: within 3 % of ideal communication (measured 1.54 m against
    # 1.51 m); the measured acceleration, which the engine lags filter, is not the command (4.28 m).
    assert peak["v2v"] == pytest.approx(peak["ideal"], rel=0.03)
    assert peak["a"] > 2 * peak["ideal"]


def test_a_law_that_raises_is_a_failed_row_and_the_other_laws_keep_their_runs(pf_data):
    from platoon.apps.platoon.compare import compare

    pf_data.update(duration=5.0, compare=[{"law": "acc"}, {"law": "hu2020-adaptive"}, {"law": "consensus"}])
    scenario = load_scenario(pf_data)

    def simulate(sub, folder, each):
        if sub.controller.law == "hu2020-adaptive":
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs")  # a bug, not a refusal
        return run(sub, out=folder, plots=False, progress=each)

    result = compare(scenario, simulate, None, False, None)
    rows = result.metrics["comparison"]
    assert [r["status"] for r in rows] == ["succeeded", "failed", "succeeded"]
    assert rows[1]["message"] == "LinAlgError: Array must not contain infs or NaNs"
    assert result.status == "failed" and "hu2020-adaptive: failed" in result.message
    alone = run(load_scenario({**pf_data, "compare": [], "controller": {"law": "consensus"}}))
    assert rows[2]["max_abs_spacing_error_m"] == alone.metrics["max_abs_spacing_error_m"]
