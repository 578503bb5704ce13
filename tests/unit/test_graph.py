"""Communication graphs: Laplacian blocks, reachability, timelines (hypothesis for the spectral facts)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from platoon.core.graph import CommGraph, GraphEvent, Timeline, disagreement
from platoon.errors import GraphError


@st.composite
def rooted_digraphs(draw, spanning: bool):
    """Random weighted digraphs over a leader "L" and 1-12 followers.

    With ``spanning``, every follower gets an in-edge from an earlier node
    (the leader or a previous follower), which guarantees a spanning tree;
    further random edges are added on top. Without, one follower and
    everything only it feeds is cut off.
    """
    n = draw(st.integers(1, 12))
    nodes = ["L"] + [f"f{k}" for k in range(n)]
    edges = {}
    for k in range(1, n + 1):
        parent = draw(st.integers(0, k - 1))
        edges[(nodes[parent], nodes[k])] = draw(st.floats(0.1, 5.0))
    extra = draw(st.lists(st.tuples(st.integers(0, n), st.integers(1, n), st.floats(0.1, 5.0)), max_size=3 * n))
    for s, r, w in extra:
        if s != r:
            edges[(nodes[s], nodes[r])] = w
    if not spanning:
        victim = nodes[draw(st.integers(1, n))]
        edges = {e: w for e, w in edges.items() if e[1] != victim}
    return CommGraph(tuple(nodes), edges)


def reachable_by_hand(g: CommGraph, root: str) -> set[str]:
    seen, frontier = {root}, [root]
    while frontier:
        node = frontier.pop()
        for s, r in g.weights:
            if s == node and r not in seen:
                seen.add(r)
                frontier.append(r)
    return seen


@settings(max_examples=150, deadline=None)
@given(rooted_digraphs(spanning=True))
def test_spanning_tree_gives_L1_eigenvalues_with_positive_real_part(g):
    assert g.has_spanning_tree("L")
    l1, l2, others = g.partition(["L"])
    assert others == list(g.nodes[1:])
    assert np.linalg.eigvals(l1.toarray()).real.min() > 1e-9
    # Rows of [L1 L2] sum to zero: the Laplacian annihilates consensus.
    np.testing.assert_allclose(l1.toarray().sum(1) + l2.toarray().sum(1), 0, atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(rooted_digraphs(spanning=False))
def test_without_spanning_tree_the_unreachable_agents_are_named(g):
    expected = [n for n in g.nodes if n not in reachable_by_hand(g, "L")]
    assert expected, "the strategy cuts at least one follower off"
    assert g.unreachable_from(["L"]) == expected
    assert not g.has_spanning_tree("L")
    l1, _, _ = g.partition(["L"])
    # Some eigenvalue of L1 is then zero (an uninformed closed class).
    assert np.abs(np.linalg.eigvals(l1.toarray())).min() < 1e-9


def test_disagreement_is_the_neighbourhood_sum():
    g = CommGraph.from_edges(["L", "a", "b"], [("L", "a", 2.0), ("a", "b", 1.0), ("L", "b", 0.5)])
    l1, l2, _ = g.partition(["L"])
    z = np.array([[1.0, 0.0], [3.0, 1.0]])
    x0 = np.array([[0.5, 2.0]])
    e = disagreement(l1, l2, z, x0)
    np.testing.assert_allclose(e[0], 2.0 * (z[0] - x0[0]))
    np.testing.assert_allclose(e[1], 1.0 * (z[1] - z[0]) + 0.5 * (z[1] - x0[0]))
    np.testing.assert_allclose(disagreement(l1, l2.toarray()[:, 0], z, x0), e)


def test_timeline_applies_failures_and_restores_at_their_times():
    g = CommGraph.from_edges(["L", "a", "b"], [("L", "a"), ("a", "b"), ("L", "b", 3.0)])
    tl = Timeline(g, [GraphEvent(5.0, "fail", (("L", "b"),)), GraphEvent(9.0, "restore", (("L", "b"),))])
    assert ("L", "b") in tl.graph_at(4.999).weights
    assert ("L", "b") not in tl.graph_at(5.0).weights
    assert tl.graph_at(9.0).weights[("L", "b")] == 3.0
    assert [(a, b) for a, b, _ in tl.segments(12.0)] == [(0.0, 5.0), (5.0, 9.0), (9.0, 12.0)]


def test_switch_replaces_the_graph():
    g1 = CommGraph.from_edges(["L", "a"], [("L", "a")])
    g2 = CommGraph.from_edges(["L", "a"], [("L", "a", 4.0)])
    tl = Timeline(g1, [GraphEvent(2.0, "switch", graph=g2)])
    assert tl.graph_at(3.0).weights[("L", "a")] == 4.0
    assert tl.breakpoints == [2.0]


@pytest.mark.parametrize(
    ("events", "message"),
    [
        ([GraphEvent(1.0, "fail", (("a", "L"),))], "link a -> L is not in the graph"),
        ([GraphEvent(1.0, "restore", (("a", "L"),))], "never existed"),
    ],
)
def test_timeline_refuses_impossible_events(events, message):
    g = CommGraph.from_edges(["L", "a"], [("L", "a")])
    with pytest.raises(GraphError, match=message):
        Timeline(g, events)


def test_graph_refuses_unknown_agents_and_self_loops():
    with pytest.raises(GraphError, match="unknown agent 'x'"):
        CommGraph.from_edges(["L"], [("x", "L")])
    with pytest.raises(GraphError, match="self-loops"):
        CommGraph.from_edges(["L", "a"], [("a", "a")])


def test_acyclic_detection():
    ids = ["L", "a", "b", "c"]
    assert CommGraph.from_edges(ids, [("L", "a"), ("a", "b"), ("b", "c")]).is_acyclic_among(ids[1:])
    assert not CommGraph.from_edges(ids, [("L", "a"), ("a", "b"), ("b", "a")]).is_acyclic_among(ids[1:])
