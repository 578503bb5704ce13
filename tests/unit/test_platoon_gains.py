"""Theorem 6.3.1's design for Table 6.1 (ERRATA: the print uses tau0 = 0.71 s)."""

import re

import numpy as np
import pytest

from platoon.controllers.hu2020 import FollowerGains, closed_loop_poles, design_gains
from platoon.core.graph import CommGraph
from platoon.errors import DesignError, DesignWarning
from platoon.scenario.topologies import TOPOLOGIES

IDS = ["v0", "v1", "v2", "v3", "v4", "v5"]
TAUS = [0.55, 0.62, 0.52, 0.33, 0.48]


def graph(name: str) -> CommGraph:
    return CommGraph.from_edges(IDS, TOPOLOGIES[name](IDS))


def test_printed_P_and_K_come_from_tau0_071():
    g = design_gains(0.71, TAUS, 100.0, 10.0, [graph("pf")], "v0")
    P_printed = [[180.287, 112.517, 7.1], [112.517, 195.7535, 12.8004], [7.1, 12.8004, 7.2787]]
    np.testing.assert_allclose(g.P, P_printed, atol=5e-5)
    np.testing.assert_allclose(g.K, [-10, -18.0287, -10.2517], atol=5e-5)


def test_table_61_design_with_tau0_051():
    g = design_gains(0.51, TAUS, 100.0, 10.0, [graph("pf")], "v0")
    np.testing.assert_allclose(g.K, [-10, -17.8426, -9.9178], atol=5e-5)
    assert g.rho == pytest.approx(1.545, abs=5e-4)
    assert g.delta == pytest.approx(0.823, abs=5e-4)
    assert g.lambda_min == pytest.approx(1.0)
    assert g.phi_min == pytest.approx(1 / (2 * g.delta))


def test_phi_below_the_bound_is_refused_or_warned():
    with pytest.raises(Exception, match=r"below Theorem 6.3.1's bound"):
        design_gains(0.51, TAUS, 100.0, 0.3, [graph("pf")], "v0")
    with pytest.warns(DesignWarning, match="below Theorem 6.3.1's bound"):
        g = design_gains(0.51, TAUS, 100.0, 0.3, [graph("pf")], "v0", on_phi_below_bound="warn")
    assert g.phi == 0.3


def dense_closed_loop(g_design, topology: str, xi: np.ndarray) -> np.ndarray:
    """The follower closed loop of Eq. (6.8), assembled block by block."""
    l1, _, _ = graph(topology).partition(["v0"])
    L = l1.toarray()
    A = np.zeros((15, 15))
    for i in range(5):
        for j in range(5):
            blk = np.zeros((3, 3))
            if i == j:
                blk[0, 1] = blk[1, 2] = 1.0
                blk[2, 2] = -1 / TAUS[i] + xi[i] / (0.51 * TAUS[i])
            blk[2, :] += g_design.phi * L[i, j] * g_design.K / TAUS[i]
            A[3 * i : 3 * i + 3, 3 * j : 3 * j + 3] = blk
    return np.linalg.eigvals(A)


@pytest.mark.parametrize("topology", ["tpf", "bd"])
def test_closed_loop_poles_equal_the_dense_spectrum(topology):
    # tpf is acyclic (block-triangular fast path), bd has cycles (sparse assembly).
    g = design_gains(0.51, TAUS, 100.0, 10.0, [graph(topology)], "v0")
    xi = np.linspace(0.0, 0.3, 5)
    per_follower = FollowerGains.stack([g], np.zeros(5, int), -5.0 * np.arange(1, 6), np.zeros(5))
    poles = closed_loop_poles(np.array(TAUS), np.array([0.51]), per_follower, graph(topology), ["v0"], xi, np.zeros(5))
    np.testing.assert_allclose(
        np.sort_complex(poles[3:]), np.sort_complex(dense_closed_loop(g, topology, xi)), atol=1e-8
    )
    # The leader's A_0 contributes 0, 0 and -1/tau0.
    np.testing.assert_allclose(np.sort(poles[:3].real), [-1 / 0.51, 0, 0], atol=1e-12)


@pytest.mark.parametrize(("tau0", "gamma"), [(0.71, 1e300), (1e300, 100.0)])
def test_an_are_without_a_solution_names_the_fields_it_is_made_of(tau0, gamma):
    with pytest.raises(DesignError, match=r"the Riccati equation has no stabilising solution: .*\(Eq\. \(6\.7\) with "):
        design_gains(tau0, TAUS, gamma, 10.0, [graph("pf")], "v0")
    with pytest.raises(DesignError, match=re.escape(f"controller.gamma = {gamma:g}, the leader's tau0 = {tau0:g} s")):
        design_gains(tau0, TAUS, gamma, 10.0, [graph("pf")], "v0")
