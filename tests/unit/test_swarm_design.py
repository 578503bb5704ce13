"""Chapter 5's protocol design on the tri-rotor's linear model: condition (5.56) over a switching set."""

import numpy as np
import pytest

from platoon.apps.swarm.design import closed_loop_spectra, design_swarm, topology_eigenvalues
from platoon.core.graph import CommGraph
from platoon.errors import DesignError
from platoon.vehicles.trirotor import TriRotor

IDS = ["0", "1", "2", "3", "4", "5", "6"]
TOPOLOGIES = [  # three directed graphs with a spanning tree rooted at the leader 0, switched every 5 s
    [("0", "1"), ("1", "2"), ("2", "3"), ("3", "4"), ("4", "5"), ("5", "6")],
    [("0", "1"), ("0", "4"), ("1", "2"), ("2", "3"), ("4", "5"), ("5", "6")],
    [("0", "3"), ("3", "2"), ("2", "1"), ("3", "4"), ("4", "5"), ("5", "6"), ("6", "1")],
]


@pytest.fixture(scope="module")
def model():
    d = TriRotor().design
    return d["A_r"], d["B_r"], d["C_r"]


def graphs():
    return [CommGraph.from_edges(IDS, edges) for edges in TOPOLOGIES]


def design(model, c=None):
    A, B, C = model
    return design_swarm(A, B, C, np.eye(12), 1e-9 * np.eye(6), graphs(), "0", 1e-2 * np.eye(12), 1e-4 * np.eye(6), c)


def test_every_topology_and_the_observer_are_stable(model):
    A, B, C = model
    g = design(model, c=5.0)
    lam = topology_eigenvalues(graphs(), "0")
    tracking, observer = closed_loop_spectra(A, B, C, g, lam)
    assert tracking.max() < 0 and observer.max() < 0
    assert g.c_min == pytest.approx(1 / (2 * lam.real.min()))


def test_coupling_gain_below_the_bound_is_refused(model):
    with pytest.raises(DesignError, match=r"below 1/\(2 lambda_R\).*\(5\.70\)"):
        design(model, c=0.1)


def test_a_topology_without_spanning_tree_is_refused(model):
    A, B, C = model
    broken = [CommGraph.from_edges(IDS, TOPOLOGIES[0][:3])]
    with pytest.raises(DesignError, match=r"Assumption 5\.3\.1 fails"):
        design_swarm(A, B, C, np.eye(12), np.eye(6), broken, "0", np.eye(12), np.eye(6))


def test_the_disturbance_observer_keeps_k_and_c_and_its_augmented_observer_is_stable(model):
    A, B, C = model
    thesis = design(model, c=5.0)
    E = B @ TriRotor().design["R"]
    ours = design_swarm(
        A, B, C, np.eye(12), 1e-9 * np.eye(6), graphs(), "0", 1e-2 * np.eye(12), 1e-4 * np.eye(6), 5.0, np.eye(6), E
    )
    np.testing.assert_array_equal(ours.K, thesis.K)
    assert ours.c == thesis.c and thesis.F_d is None and ours.F_d.shape == (6, 6)
    np.testing.assert_allclose(E, np.linalg.inv(TriRotor().design["U"])[:, 6:], rtol=1e-9, atol=1e-12)  # U^-1 B_c
    tracking, observer = closed_loop_spectra(A, B, C, ours, topology_eigenvalues(graphs(), "0"))
    assert tracking.max() < 0 and observer.max() < 0
    assert "F_d" in ours.as_dict() and "F_d" not in thesis.as_dict()
