"""Gain design against closed forms and the thesis's printed values (ERRATA)."""

import numpy as np
import pytest

from platoon.core.design import (
    check_feasible,
    compensation_input,
    coupling_matrix,
    feasibility_residual,
    input_complements,
    lqr_gain,
)
from platoon.errors import DesignError, FeasibilityError

CH3_A = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
CH3_B = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], dtype=float)
CH3_Q = np.diag([0.05, 0.01, 0.2, 0.01])


def test_scalar_riccati_has_closed_form():
    # A = 0, B = 1: 2 P A - P^2 / R + Q = 0 gives P = sqrt(Q R), K = -sqrt(Q / R).
    K, P = lqr_gain([[0.0]], [[1.0]], [[4.0]], [[9.0]])
    assert P[0, 0] == pytest.approx(6.0)
    assert K[0, 0] == pytest.approx(-6.0 / 9.0)


def test_chapter3_gains_reproduce_the_thesis():
    K, P = lqr_gain(CH3_A, CH3_B, CH3_Q, np.eye(2))
    P_printed = [[0.1512, 0.2236, 0, 0], [0.2236, 0.6762, 0, 0], [0, 0, 0.4253, 0.4472], [0, 0, 0.4472, 0.9510]]
    K_printed = [[-0.2236, -0.6762, 0, 0], [0, 0, -0.4472, -0.9510]]
    Gamma_printed = [[0.05, 0.1512, 0, 0], [0.1512, 0.4572, 0, 0], [0, 0, 0.2, 0.4253], [0, 0, 0.4253, 0.9044]]
    np.testing.assert_allclose(P, P_printed, atol=5e-5)
    np.testing.assert_allclose(K, K_printed, atol=5e-5)
    Gamma = coupling_matrix(P, CH3_B, np.eye(2))
    np.testing.assert_allclose(Gamma, Gamma_printed, atol=5e-5)
    assert np.linalg.eigvalsh(Gamma).min() >= -1e-12


def test_chapter4_K2_reproduces_and_Gamma_is_the_sign_flipped_print():
    A = np.array([[0, 1, 0], [0, 0, 1], [-4, -1, -4]], dtype=float)
    B = np.array([[0, 1], [0, -1], [1, 0]], dtype=float)
    K2, P = lqr_gain(A, B, 0.05 * np.eye(3), np.eye(2))
    np.testing.assert_allclose(K2, [[-0.0022, -0.0812, -0.0257], [-0.1804, 0.2749, 0.0790]], atol=5e-5)
    Gamma = coupling_matrix(P, B, np.eye(2))
    printed = np.array([[-0.0325, 0.0494, 0.0142], [0.0494, -0.0822, -0.0238], [0.0142, -0.0238, -0.0069]])
    np.testing.assert_allclose(Gamma, -printed, atol=5e-5)
    assert np.linalg.eigvalsh(Gamma).min() >= -1e-12


def test_input_complements_of_chapter3_B():
    B_tilde, B_bar = input_complements(CH3_B)
    np.testing.assert_allclose(B_tilde @ CH3_B, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(B_bar @ CH3_B, 0, atol=1e-12)
    assert np.linalg.matrix_rank(np.vstack([B_tilde, B_bar])) == 4


def _circle(r: float, w: float, t: np.ndarray, phase: float, velocities: bool = True):
    arg = w * t + phase
    h = np.stack(
        [r * np.sin(arg), w * r * np.cos(arg) * velocities, r * np.cos(arg), -w * r * np.sin(arg) * velocities], axis=-1
    )
    h_dot = np.stack(
        [
            w * r * np.cos(arg),
            -w * w * r * np.sin(arg) * velocities,
            -w * r * np.sin(arg),
            -w * w * r * np.cos(arg) * velocities,
        ],
        axis=-1,
    )
    return h, h_dot


def test_chapter3_circle_is_feasible_and_gamma_matches_the_print():
    t = np.linspace(0, 60, 7)
    _, B_bar = input_complements(CH3_B)
    B_tilde = np.array([[0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)  # the thesis's choice
    for i in range(1, 13):
        phase = 2 * (i - 1) * np.pi / 12
        h, h_dot = _circle(20.0, 0.1, t, phase)
        np.testing.assert_allclose(feasibility_residual(CH3_A, B_bar, h, h_dot), 0, atol=1e-12)
        gamma = compensation_input(CH3_A, B_tilde, h, h_dot)
        arg = 0.1 * t + phase
        np.testing.assert_allclose(gamma, np.stack([-0.2 * np.sin(arg), -0.2 * np.cos(arg)], axis=-1), atol=1e-12)


def test_position_only_circle_is_refused_naming_the_condition_and_agent():
    t = np.linspace(0, 10, 5)
    _, B_bar = input_complements(CH3_B)
    h1, hd1 = _circle(20.0, 0.1, t, 0.0)
    h2, hd2 = _circle(20.0, 0.1, t, 1.0, velocities=False)
    with pytest.raises(FeasibilityError, match=r"\(3\.14\) fails for agent 'r2'"):
        check_feasible(CH3_A, B_bar, np.stack([h1, h2]), np.stack([hd1, hd2]), ["r1", "r2"], "(3.14)")


def test_bad_shapes_are_a_design_error():
    with pytest.raises(DesignError, match="shapes disagree"):
        lqr_gain(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1))
