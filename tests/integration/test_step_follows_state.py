"""The RK4 step that follows the state: runs whose coupling weights carry the poles out of the step's region."""

from pathlib import Path

import numpy as np
import pytest

from platoon import load_scenario, run

REJOIN = Path(__file__).parents[1] / "data" / "scenarios" / "random-failure-rejoin.yaml"


def substep_warnings(result) -> list[str]:
    return [w for w in result.metrics["warnings"] if "RK4 sub-steps at" in w]


def test_the_ode_backend_substeps_where_the_weights_leave_the_region():
    # xi(0) = -100 passes the check before the run (exact poles within 2.785 / 2 ms), not the margin the bound
    # keeps: the first steps are sub-stepped, until the weights adapt back.
    r = run(load_scenario("hu2020-platoon-tpf", {"initial.xi": -100.0, "duration": 5.0}))
    assert r.status == "succeeded", r.message
    said = substep_warnings(r)
    assert said and said[0].startswith("t = 0 s: the coupling weight of v4, xi = -100")
    assert np.isfinite(r.trajectory.columns["p"]).all()


@pytest.mark.sumo
@pytest.mark.slow
def test_a_follower_handed_back_with_a_large_error_substeps_instead_of_going_non_finite():
    r = run(load_scenario(REJOIN))
    m = r.metrics
    # Handed back metres from their slots, the followers' weights wind up and they collide (the law's
    # outcome, reported as unsafe); from 39.8 s v5's weight near -192 asks for more than 2 ms can follow.
    assert r.status not in ("diverged", "failed"), r.message
    assert "non-finite" not in r.message
    # The leader has no weight (its column is NaN).
    assert np.isfinite(r.trajectory.columns["p"]).all() and np.isfinite(r.trajectory.columns["xi"][:, 1:]).all()
    # The seeded failures cut v4 off for about 6 s; it and the two behind it fell back and were handed back.
    assert m["fallback_s"]["v4"] == pytest.approx(6.0, abs=1.0)
    assert {(e["vehicle"], e["mode"]) for e in m["fallback_events"]} >= {("v4", "fallback"), ("v4", "cooperative")}
    said = substep_warnings(r)
    assert said, m["warnings"]
    assert all(" s: the coupling weight of v" in w and "passes 0.9 x RK4's reach" in w for w in said)
