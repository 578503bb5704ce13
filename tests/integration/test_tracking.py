"""Group formation tracking (Ch. 3): the surveillance built-in and Remark 3.3.4's special cases."""

import numpy as np
import pytest

from platoon import load_scenario, run
from platoon.apps.tracking.problem import TrackingProblem
from platoon.errors import ScenarioError

HALF, PI = np.pi / 2, np.pi
DI = {"A": [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], "B": [[0, 0], [1, 0], [0, 0], [0, 1]]}


def ring(r, w):
    return {"kind": "ring", "amplitudes": [r, w * r, r, w * r], "omega": w, "offsets": [0, HALF, HALF, PI]}


@pytest.fixture(scope="module")
def surveillance(builtin_run):
    return builtin_run("hu2020-tgft-surveillance")


def test_surveillance_reproduces_the_printed_gains():
    pr = TrackingProblem(load_scenario("hu2020-tgft-surveillance"))
    np.testing.assert_allclose(pr.K, [[-0.2236, -0.6762, 0, 0], [0, 0, -0.4472, -0.9510]], atol=5e-5)
    assert np.linalg.eigvalsh(pr.Gamma).min() >= -1e-12


def test_surveillance_forms_before_the_split_and_again_after(surveillance):
    r = surveillance
    assert r.status == "succeeded", r.message
    t, err = r.trajectory.t, r.trajectory.columns["error_norm"][:, :12]
    assert err[np.searchsorted(t, 59.9)].max() < 0.05
    assert err[-1].max() < 0.05
    assert err[np.searchsorted(t, 62.0)].max() > 1.0, "the split and the targets' kick disturb the formation"


def test_each_subgroup_circles_its_own_targets(surveillance):
    r = surveillance
    cols, ids, t = r.trajectory.columns, r.trajectory.agents, r.trajectory.t
    pos = np.stack([cols["x0"][-1], cols["x2"][-1]], axis=1)
    p = {a: pos[k] for k, a in enumerate(ids)}
    centres = {"r1": (p["t13"] + p["t14"]) / 2, "r5": p["t15"], "r9": p["t16"]}  # Eq. (3.42)
    for head, radius, omega in (("r1", 20.0, 0.1), ("r5", 15.0, 0.2), ("r9", 10.0, 0.3)):
        k0 = int(head[1:]) - 1
        for k in range(4):
            phase = omega * t[-1] + 2 * np.pi * k / 4
            h = radius * np.array([np.sin(phase), np.cos(phase)])
            assert np.linalg.norm(p[f"r{k0 + k + 1}"] - centres[head] - h) < 0.1


def test_surveillance_coupling_weights_are_bounded_and_settle(surveillance):
    c, t = surveillance.trajectory.columns["coupling"][:, :12], surveillance.trajectory.t
    assert np.isfinite(c).all() and np.all(np.diff(c, axis=0) >= -1e-9), "c_i never decreases"
    np.testing.assert_allclose(c[-1], c[np.searchsorted(t, 90.0)], rtol=1e-3)


def small(**over) -> dict:
    """Four double integrators and one or two targets: the special cases of Remark 3.3.4."""
    base = {
        "kind": "tracking",
        "name": "special",
        "duration": 40.0,
        "dynamics": DI,
        "design": {"Q": np.eye(4).tolist(), "R": np.eye(2).tolist(), "mu": 0.2, "boundary_layer": 0.01},
        "followers": ["a", "b", "c", "d"],
        "leaders": [{"id": "L"}],
        "leader_initial": {"L": [1.0, 0.3, -1.0, 0.2]},
        "phases": [
            {
                "start": 0.0,
                "links": [
                    {"from": "L", "to": "a"},
                    {"from": "a", "to": "b"},
                    {"from": "b", "to": "c"},
                    {"from": "c", "to": "d"},
                ],
                "subgroups": [{"followers": ["a", "b", "c", "d"], "leaders": ["L"], "formation": ring(0.0, 0.1)}],
            }
        ],
        "initial": {"mode": "uniform", "low": -5, "high": 5, "seed": 1},
    }
    base.update(over)
    return base


def test_consensus_special_case():
    r = run(load_scenario(small()))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3
    x = np.stack([r.trajectory.columns[f"x{j}"][-1] for j in range(4)], axis=1)
    np.testing.assert_allclose(x[:4], np.broadcast_to(x[4], (4, 4)), atol=1e-3)  # everyone on the leader


def test_formation_tracking_special_case():
    data = small()
    data["phases"][0]["subgroups"][0]["formation"] = ring(3.0, 0.2)
    r = run(load_scenario(data))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3


def test_cluster_special_case():
    data = small(leaders=[{"id": "L"}, {"id": "M"}], leader_initial={"L": [0, 0.2, 0, 0], "M": [5, 0, 5, -0.2]})
    data["phases"][0]["links"] = [
        {"from": "L", "to": "a"},
        {"from": "a", "to": "b"},
        {"from": "M", "to": "c"},
        {"from": "c", "to": "d"},
    ]
    data["phases"][0]["subgroups"] = [
        {"followers": ["a", "b"], "leaders": ["L"], "formation": ring(1.0, 0.1)},
        {"followers": ["c", "d"], "leaders": ["M"], "formation": ring(2.0, 0.1)},
    ]
    r = run(load_scenario(data))
    assert r.status == "succeeded" and r.metrics["final_max_formation_error"] < 1e-3


def test_position_only_circle_is_infeasible():
    data = small()
    data["phases"][0]["subgroups"][0]["formation"] = {
        "kind": "ring",
        "amplitudes": [3, 0, 3, 0],
        "omega": 0.2,
        "offsets": [0, 0, HALF, 0],
    }
    r = run(load_scenario(data))
    assert r.status == "refused" and "condition (3.14) fails for agent 'a'" in r.message


def test_assumption_331_is_checked_by_name():
    data = small(leaders=[{"id": "L"}, {"id": "M"}])
    data["phases"][0]["subgroups"][0]["leaders"] = ["L", "M"]
    with pytest.raises(ScenarioError, match=r"Assumption 3\.3\.1 fails: 'a' hears some but not all"):
        load_scenario(data)
    data = small()
    data["phases"][0]["links"] = data["phases"][0]["links"][:2]
    with pytest.raises(ScenarioError, match=r"uninformed 'c' has no path from a well-informed follower"):
        load_scenario(data)
