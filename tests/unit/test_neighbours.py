"""Neighbour views: exact states and fresh V2V packets deliver the same neighbourhood to a control law."""

from __future__ import annotations

import numpy as np
import pytest

from platoon import load_scenario
from platoon.apps.platoon.assembly import assemble
from platoon.apps.platoon.v2v import LossModel, V2VChannel
from platoon.controllers.neighbours import ReceivedNeighbours


@pytest.fixture
def views():
    problem = assemble(load_scenario("hu2020-platoon-tpf"))
    graph = problem.timeline.initial
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(0, 300, 6), rng.uniform(5, 20, 6), rng.uniform(-1, 1, 6)])
    loss = LossModel("none", 0.0, 0.0, 0.0, 0.0, 0.0, rng)
    channel = V2VChannel(problem.ids, sorted(graph.weights), 0.1, 0.0, loss, extrapolate=False)
    channel.prime(X)
    fol = problem.roles["followers"]
    pos = np.full(problem.n_vehicles, -1)
    pos[fol] = np.arange(fol.size)
    received = ReceivedNeighbours(channel, *channel.active(graph), pos, fol)
    return problem, problem.exact_view(graph), received, X


def test_fresh_packets_give_the_exact_disagreement(views):
    problem, exact, received, X = views
    proj = problem.controller.projection
    p, v, a = X.T
    np.testing.assert_allclose(received.disagreement(0.0, proj, p, v, a), exact.disagreement(0.0, proj, p, v, a))
    # By hand for follower v2 (hears v0 and v1 with unit weights): sum_j (s_2 - s_j).
    s = proj.per_vehicle[0] * p + proj.per_vehicle[1] * v + proj.per_vehicle[2] * a + proj.per_vehicle[3]
    assert exact.disagreement(0.0, proj, p, v, a)[1] == pytest.approx(2 * s[2] - s[0] - s[1], rel=1e-12)


def test_a_neighbour_no_link_carries_is_unknown(views):
    problem, exact, received, X = views
    p, v, a = X.T
    ahead = problem.roles["ahead"]
    for view in (exact, received):
        np.testing.assert_array_equal(view.states(0.0, ahead, p, v, a), X[ahead])
    # Two-predecessor following: v3 hears v1 and v2, not v0.
    leader = np.zeros_like(ahead)
    for view in (exact, received):
        seen = view.states(0.0, leader, p, v, a)
        np.testing.assert_array_equal(seen[:2], X[[0, 0]])
        assert np.isnan(seen[2:]).all()
