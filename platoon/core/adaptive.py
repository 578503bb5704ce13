"""Adaptive coupling laws and the unit-vector sign function, shared by Chapters 3, 4 and 6.

Every function works on all agents at once: row ``i`` of an input is agent
``i``.
"""

from __future__ import annotations

import numpy as np


def unit_sign(z: np.ndarray, width: float = 0.0) -> np.ndarray:
    r"""Vector sign function f(.), Eq. (3.16) / (4.20), with an optional boundary layer.

    .. math::
        f(z) = \frac{z}{\|z\|} \ (\|z\| > \kappa), \qquad
        f(z) = \frac{z}{\kappa} \ (\|z\| \le \kappa)

    with :math:`z = B^T P \xi_i` and boundary-layer width :math:`\kappa`
    (Remark 4.3.2). ``width = 0`` is the exact, discontinuous function
    (``f(0) = 0``), kept for checks of the theory; a positive width makes
    the protocol continuous so that adaptive solvers do not chatter.

    Parameters
    ----------
    z : (M, m) ndarray
        One row per agent, in units of ``B^T P xi``.
    width : float
        Boundary-layer width :math:`\kappa \ge 0`, same units as ``z``.

    Returns
    -------
    (M, m) ndarray
        Rows of norm at most one.
    """
    if width < 0:
        raise ValueError(f"boundary-layer width must be >= 0, got {width}")
    norm = np.linalg.norm(z, axis=-1, keepdims=True)
    if width > 0:
        return z / np.maximum(norm, width)
    out = np.zeros_like(z)
    nz = norm[..., 0] > 0
    out[nz] = z[nz] / norm[nz]
    return out


def quadratic_form(xi: np.ndarray, M: np.ndarray) -> np.ndarray:
    r"""Per-agent quadratic form :math:`\xi_i^T M \xi_i` for (M_agents, n) rows.

    With ``M = P`` this is :math:`\rho_i` of Theorem 3.3.1 / 4.3.1; with
    ``M = Gamma`` it is the coupling-weight rate :math:`\dot c_i`,
    Eq. (3.4), (4.6), (4.7).
    """
    return np.einsum("ij,jk,ik->i", xi, M, xi)


def coupling_weight_rate(xi: np.ndarray, Gamma: np.ndarray) -> np.ndarray:
    r"""Rate of the coupling weights, :math:`\dot c_i = \xi_i^T \Gamma \xi_i`, Eq. (3.4), (4.6)-(4.7)."""
    return quadratic_form(xi, Gamma)


def heterogeneity_weight_rate(x_b0: np.ndarray, k_e: np.ndarray, rate: float) -> np.ndarray:
    r"""Rate of the heterogeneity-compensating weights, Eq. (6.6).

    .. math:: \dot\xi_i = \rho\, (x_i^T B_0) \Big(K \sum_j \alpha_{ij}\big((x_i - d_i) - (x_j - d_j)\big)\Big)

    Parameters
    ----------
    x_b0 : (N,) or (N, m) ndarray
        :math:`B_0^T x_i` of each follower.
    k_e : (N,) or (N, m) ndarray
        :math:`K e_i`, the feedback of each follower's neighbourhood error.
    rate : float
        Adaptation rate :math:`\rho = \tau_0 / \min_i \tau_i`.

    Returns
    -------
    (N,) ndarray
    """
    prod = x_b0 * k_e
    return rate * (prod if prod.ndim == 1 else prod.sum(axis=1))


def adaptive_feedback(
    err: np.ndarray,
    c: np.ndarray,
    P: np.ndarray,
    K: np.ndarray,
    Gamma: np.ndarray,
    B: np.ndarray,
    robust: float,
    width: float,
) -> tuple[np.ndarray, np.ndarray]:
    r"""The adaptive, robust part of the Chapter 3 and 4 protocols for every agent at once.

    .. math::
        u_i = (c_i + \rho_i) K e_i - \mu f(e_i), \qquad \rho_i = e_i^T P e_i, \qquad
        \dot c_i = e_i^T \Gamma e_i

    Eq. (3.4) (add :math:`\gamma_i`), Eq. (4.6) and (4.7) (add :math:`K_1 x_i`).

    Parameters
    ----------
    err : (M, n) ndarray
        Neighbourhood errors e_i (xi_i or varsigma_i).
    c : (M,) ndarray
        Coupling weights.
    P, K, Gamma, B
        The design: ARE solution, gain, adaptation matrix and input matrix.
    robust : float
        mu or eta.
    width : float
        Boundary layer of f(.) in ``B^T P e`` units (0: exact).

    Returns
    -------
    u : (M, m) ndarray
    c_dot : (M,) ndarray
    """
    rho = quadratic_form(err, P)
    u = (c + rho)[:, None] * (err @ K.T) - robust * unit_sign(err @ (P @ B), width)
    return u, coupling_weight_rate(err, Gamma)
