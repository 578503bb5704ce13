"""Weighted directed communication graphs and their timelines of events.

Conventions (ERRATA): an edge ``j -> i`` with weight ``a_ij > 0`` means that
agent ``i`` receives agent ``j``'s state. The Laplacian is ``L = D - A`` with
``D`` the diagonal of in-degrees. For a set of roots (leaders, a virtual
leader) the rows of the other agents split as ``[L1, L2]`` (Eq. (3.6),
(4.4)); for a single root, ``L1 = L_f + G`` is the follower Laplacian plus
the pinning matrix of Chapter 6.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp

from platoon.errors import GraphError

Edge = tuple[str, str]
"""``(sender, receiver)``: the receiver hears the sender."""


@dataclass(frozen=True)
class CommGraph:
    """A weighted digraph over agent ids.

    Parameters
    ----------
    nodes
        Agent ids, in the order used by every matrix.
    weights
        ``{(sender, receiver): weight}``; weights are positive unless a
        chapter allows signed (competitive) edges, Eq. (3.1).
    """

    nodes: tuple[str, ...]
    weights: Mapping[Edge, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(set(self.nodes)) != len(self.nodes):
            raise GraphError(f"duplicate agent ids in {self.nodes}")
        known = set(self.nodes)
        for (sender, receiver), w in self.weights.items():
            if sender not in known or receiver not in known:
                bad = sender if sender not in known else receiver
                raise GraphError(f"edge {sender} -> {receiver}: unknown agent {bad!r}")
            if sender == receiver:
                raise GraphError(f"edge {sender} -> {receiver}: self-loops are not allowed")
            if not np.isfinite(w) or w == 0:
                raise GraphError(f"edge {sender} -> {receiver}: weight must be finite and non-zero")

    @classmethod
    def from_edges(cls, nodes: Sequence[str], edges: Iterable[tuple[str, str] | tuple[str, str, float]]) -> CommGraph:
        """Build a graph from ``(sender, receiver[, weight])`` tuples (weight 1 by default)."""
        weights: dict[Edge, float] = {}
        for edge in edges:
            sender, receiver = edge[0], edge[1]
            weights[(sender, receiver)] = float(edge[2]) if len(edge) > 2 else 1.0
        return cls(tuple(nodes), weights)

    @property
    def index(self) -> dict[str, int]:
        """Position of each agent id in the matrices."""
        return {node: k for k, node in enumerate(self.nodes)}

    def adjacency(self) -> sp.csr_array:
        """Adjacency matrix ``A`` with ``A[i, j] = a_ij`` (i hears j), shape (N, N)."""
        idx = self.index
        n = len(self.nodes)
        if not self.weights:
            return sp.csr_array((n, n))
        rows = [idx[r] for (_, r) in self.weights]
        cols = [idx[s] for (s, _) in self.weights]
        return sp.csr_array((list(self.weights.values()), (rows, cols)), shape=(n, n))

    def laplacian(self) -> sp.csr_array:
        """Graph Laplacian ``L = D - A`` (Sec. 2.4), shape (N, N)."""
        adj = self.adjacency()
        degree = np.asarray(adj.sum(axis=1)).ravel()
        return sp.csr_array(sp.diags_array(degree) - adj)

    def partition(self, roots: Sequence[str]) -> tuple[sp.csr_array, sp.csr_array, list[str]]:
        """Split the non-root rows of ``L`` into ``[L1, L2]``, Eq. (3.6) / (4.4).

        Returns
        -------
        L1 : (M, M) sparse
            Interaction among the non-roots, degrees (and so pinning) included.
        L2 : (M, R) sparse
            Interaction of each non-root with each root (non-positive entries).
        others : list of str
            The non-root ids, in row order.
        """
        idx = self.index
        root_set = set(roots)
        missing = root_set - set(self.nodes)
        if missing:
            raise GraphError(f"unknown root(s): {sorted(missing)}")
        others = [n for n in self.nodes if n not in root_set]
        lap = self.laplacian()
        rows = [idx[n] for n in others]
        cols_r = [idx[n] for n in roots]
        l1 = sp.csr_array(lap[rows][:, rows])
        l2 = sp.csr_array(lap[rows][:, cols_r])
        return l1, l2, others

    def reachable_from(self, roots: Sequence[str]) -> set[str]:
        """Agents with a directed path from at least one root (roots included).

        One breadth-first search from every root at once: O(N + E), however many roots.
        """
        heard_by: dict[str, list[str]] = {}
        for s, r in self.weights:
            heard_by.setdefault(s, []).append(r)
        seen = set(roots)
        frontier = list(seen)
        while frontier:
            node = frontier.pop()
            for r in heard_by.get(node, ()):
                if r not in seen:
                    seen.add(r)
                    frontier.append(r)
        return seen

    def unreachable_from(self, roots: Sequence[str]) -> list[str]:
        """Agents with no directed path from any root, in node order."""
        seen = self.reachable_from(roots)
        return [n for n in self.nodes if n not in seen]

    def has_spanning_tree(self, root: str) -> bool:
        """Whether a directed spanning tree rooted at ``root`` exists."""
        return not self.unreachable_from([root])

    def is_acyclic_among(self, agents: Sequence[str]) -> bool:
        """Whether the edges among ``agents`` form no directed cycle (Kahn's algorithm, O(N + E))."""
        among = set(agents)
        heard_by: dict[str, list[str]] = {a: [] for a in among}
        indeg = dict.fromkeys(among, 0)
        for s, r in self.weights:
            if s in among and r in among:
                heard_by[s].append(r)
                indeg[r] += 1
        ready = [a for a, d in indeg.items() if d == 0]
        visited = 0
        while ready:
            node = ready.pop()
            visited += 1
            for r in heard_by[node]:
                indeg[r] -= 1
                if indeg[r] == 0:
                    ready.append(r)
        return visited == len(among)

    def subgraph(self, nodes: Sequence[str]) -> CommGraph:
        """The graph induced on ``nodes`` (in that order)."""
        keep = set(nodes)
        return CommGraph(tuple(nodes), {(s, r): w for (s, r), w in self.weights.items() if s in keep and r in keep})


def disagreement(
    l1: sp.csr_array, l2: sp.csr_array | np.ndarray, z_others: np.ndarray, x_roots: np.ndarray
) -> np.ndarray:
    r"""Neighbourhood error of every non-root, Eq. (3.19), (6.11).

    .. math:: \xi_i = \sum_j a_{ij} (z_i - z_j) + \sum_k a_{ik} (z_i - x_k),

    stacked as :math:`\xi = (L_1 \otimes I) z + (L_2 \otimes I) x_E`.

    Parameters
    ----------
    l1
        (M, M) block of :meth:`CommGraph.partition`.
    l2
        (M, R) block, or for a single root its column as an (M,) array
        (the pinning gains, negated), which avoids a matrix product.
    z_others
        (M, n) or (M,) offset-corrected states of the non-roots (``x_i - h_i``).
    x_roots
        (R, n) or (R,) states of the roots.

    Returns
    -------
    ndarray, shaped like ``z_others``
    """
    if isinstance(l2, np.ndarray) and l2.ndim == 1:
        return l1 @ z_others + np.multiply.outer(l2, x_roots[0])
    return l1 @ z_others + l2 @ x_roots


EventKind = Literal["fail", "restore", "switch"]


@dataclass(frozen=True)
class GraphEvent:
    """A change of topology at time ``t_s`` [s].

    ``fail`` removes ``edges``; ``restore`` puts them back with the weight
    they had; ``switch`` replaces the whole graph by ``graph``.
    """

    t_s: float
    kind: EventKind
    edges: tuple[Edge, ...] = ()
    graph: CommGraph | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.t_s) or self.t_s < 0:
            raise GraphError(f"event time must be finite and >= 0, got {self.t_s}")
        if self.kind == "switch" and self.graph is None:
            raise GraphError("a 'switch' event needs a graph")
        if self.kind in ("fail", "restore") and not self.edges:
            raise GraphError(f"a {self.kind!r} event needs at least one edge")


def _apply(ev: GraphEvent, current: dict[Edge, float], known: dict[Edge, float]) -> None:
    """Change ``current`` in place to the links in force after ``ev``; the one place the rules of fail,
    restore and switch live (in place, so that checking E events costs O(E), not O(E x links))."""
    if ev.kind == "switch":
        assert ev.graph is not None
        known.update(ev.graph.weights)
        current.clear()
        current.update(ev.graph.weights)
        return
    if ev.kind == "fail":
        absent = [e for e in ev.edges if e not in current]
        if absent:
            raise GraphError(f"failure at t={ev.t_s:g} s: link {absent[0][0]} -> {absent[0][1]} is not in the graph")
        for e in set(ev.edges):
            del current[e]
        return
    unknown = [e for e in ev.edges if e not in known]
    if unknown:
        raise GraphError(f"restore at t={ev.t_s:g} s: link {unknown[0][0]} -> {unknown[0][1]} never existed")
    current.update((e, known[e]) for e in ev.edges)


def check_events(initial: Mapping[Edge, float], events: Iterable[GraphEvent]) -> None:
    """Refuse events that fail a link not in force or restore one that never existed.

    The check :class:`Timeline` makes, without building a graph per event,
    for validating a scenario before anything is assembled: O(E log E) for
    E events.

    Raises
    ------
    GraphError
        Naming the event's time and the link.
    """
    current, known = dict(initial), dict(initial)
    for ev in sorted(events, key=lambda e: e.t_s):
        _apply(ev, current, known)


class Timeline:
    """The graph in force over time: an initial graph and ordered events.

    Events at the same time apply in the order given. The graph in force at
    ``t`` includes every event with ``t_s <= t`` (events take effect at their
    time, right-continuously).

    Parameters
    ----------
    initial
        The graph at t = 0.
    events
        Topology events, any order (they are sorted by time, stably).
    """

    def __init__(self, initial: CommGraph, events: Iterable[GraphEvent] = ()) -> None:
        self.initial = initial
        self.events = sorted(events, key=lambda e: e.t_s)
        self._graphs = [initial]
        known = dict(initial.weights)
        current = initial
        for ev in self.events:
            if ev.kind == "switch":
                assert ev.graph is not None
                if ev.graph.nodes != initial.nodes:
                    raise GraphError(f"switch at t={ev.t_s:g} s: the agents differ from the initial graph")
            weights = dict(current.weights)
            _apply(ev, weights, known)
            current = CommGraph(initial.nodes, weights)
            self._graphs.append(current)
        self._times = np.array([ev.t_s for ev in self.events])
        # Searched in Python: graph_at runs several times per SUMO step; a bisect takes a tenth of a searchsorted.
        self._time_list = self._times.tolist()

    @property
    def breakpoints(self) -> list[float]:
        """Distinct event times [s], ascending."""
        return sorted(set(self._times.tolist()))

    @property
    def graphs(self) -> list[CommGraph]:
        """Every graph the timeline passes through, the initial one first."""
        return list(self._graphs)

    def graph_at(self, t: float) -> CommGraph:
        """The graph in force at time ``t`` [s]."""
        return self._graphs[bisect.bisect_right(self._time_list, t)]

    def segments(self, t_end: float) -> list[tuple[float, float, CommGraph]]:
        """``(start, end, graph)`` pieces covering [0, t_end] with a constant graph."""
        cuts = [0.0] + [t for t in self.breakpoints if 0.0 < t < t_end] + [t_end]
        return [(a, b, self.graph_at(a)) for a, b in itertools.pairwise(cuts)]
