r"""The fully distributed two-layer formation-containment protocol, Eq. (4.6)-(4.8).

Leaders (set E) track the formation ``h_i(t)`` around the virtual leader,
followers (set F) converge into the leaders' convex hull:

.. math::
    u_i = K_1 x_i + (c_i + \rho_i) K_2 \xi_i - \mu f(\xi_i), \quad \dot c_i = \xi_i^T \Gamma \xi_i, \quad i \in E

    u_i = K_1 x_i + (\hat c_i + \hat\rho_i) K_2 \varsigma_i - \eta f(\varsigma_i), \quad
    \dot{\hat c}_i = \varsigma_i^T \Gamma \varsigma_i, \quad i \in F

with :math:`K_2 = -R^{-1} B^T P`, :math:`\Gamma = P B R^{-1} B^T P`,
:math:`\rho_i = \xi_i^T P \xi_i` and P from Eq. (4.19).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from platoon.core.adaptive import adaptive_feedback
from platoon.core.design import coupling_matrix, lqr_gain, refuse_residual
from platoon.core.graph import CommGraph, disagreement


@dataclass(frozen=True)
class ContainmentGains:
    """Theorem 4.3.1's design."""

    K1: np.ndarray
    K2: np.ndarray
    P: np.ndarray
    Gamma: np.ndarray

    def as_dict(self) -> dict:
        return {"K1": self.K1.tolist(), "K2": self.K2.tolist(), "P": self.P.tolist(), "Gamma": self.Gamma.tolist()}


def design(A: np.ndarray, B: np.ndarray, K1: np.ndarray, Q: np.ndarray, R: np.ndarray) -> ContainmentGains:
    """K_2, P and Gamma from the ARE (4.19) on ``A + B K_1``."""
    K2, P = lqr_gain(A + B @ K1, B, Q, R)
    return ContainmentGains(K1, K2, P, coupling_matrix(P, B, R))


def check_formation_feasible(
    A: np.ndarray,
    B: np.ndarray,
    K1: np.ndarray,
    l3: np.ndarray,
    h: np.ndarray,
    h_dot: np.ndarray,
    leaders: list[str],
    tol: float = 1e-8,
) -> None:
    r"""Refuse a leaders' formation that violates condition (4.18), in the form the proof uses, (4.32).

    .. math:: \sum_j (L_3)_{ij} \big((A + B K_1) h_j - \dot h_j\big) = 0

    Parameters
    ----------
    l3 : (E, E) ndarray
        The leaders' block of the Laplacian, pinning to the virtual leader included.
    h, h_dot : (S, E, n) ndarray
        The leaders' offsets and their derivatives at S sample times.
    """
    defect = h @ (A + B @ K1).T - h_dot
    residual = np.einsum("ij,sjn->isn", l3, defect)  # leaders first
    refuse_residual(
        residual,
        h,
        h_dot,
        leaders,
        "(4.18)",
        role="leader",
        hint="(A + B K1) h_i must equal dh_i/dt for the offsets given",
        tol=tol,
    )


def hull_weights(l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Theorem 4.3.2: followers converge to ``(-L1^{-1} L2) x_E``; rows are non-negative and sum to one."""
    return -np.linalg.solve(l1, l2)


@dataclass
class FccLaw:
    """Eq. (4.6)-(4.8) for all agents at once.

    Attributes
    ----------
    l1, l2 : followers' blocks of the Laplacian (F x F, F x E)
    l3, l4 : leaders' blocks (E x E, E x 1), pinning to the virtual leader included
    """

    A: np.ndarray
    B: np.ndarray
    gains: ContainmentGains
    mu: float
    eta: float
    width: float
    l1: sp.csr_array
    l2: sp.csr_array
    l3: sp.csr_array
    l4: sp.csr_array

    @classmethod
    def build(
        cls,
        A: np.ndarray,
        B: np.ndarray,
        gains: ContainmentGains,
        mu: float,
        eta: float,
        width: float,
        graph: CommGraph,
        followers: list[str],
        leaders: list[str],
        virtual: str,
    ) -> FccLaw:
        among = graph.subgraph([*leaders, virtual])
        l3, l4, _ = among.partition([virtual])
        if followers:
            l1, l2, _ = graph.subgraph([*followers, *leaders]).partition(leaders)
        else:
            l1, l2 = sp.csr_array((0, 0)), sp.csr_array((0, len(leaders)))
        return cls(A, B, gains, mu, eta, width, l1, l2, l3, l4)

    def _layer(self, x: np.ndarray, err: np.ndarray, c: np.ndarray, robust: float) -> tuple[np.ndarray, np.ndarray]:
        g = self.gains
        u, c_dot = adaptive_feedback(err, c, g.P, g.K2, g.Gamma, self.B, robust, self.width)
        return x @ g.K1.T + u, c_dot

    def leader_errors(self, x_e: np.ndarray, h_e: np.ndarray, x_v: np.ndarray) -> np.ndarray:
        """xi_i of Eq. (4.8), (E, n)."""
        return disagreement(self.l3, self.l4, x_e - h_e, x_v[None, :])

    def follower_errors(self, x_f: np.ndarray, x_e: np.ndarray) -> np.ndarray:
        """varsigma_i of Eq. (4.8), (F, n)."""
        return disagreement(self.l1, self.l2, x_f, x_e)

    def inputs(
        self, x_f: np.ndarray, x_e: np.ndarray, x_v: np.ndarray, h_e: np.ndarray, c_f: np.ndarray, c_e: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Inputs of followers and leaders, Eq. (4.6)-(4.7), and the rates of both coupling weights."""
        u_e, dc_e = self._layer(x_e, self.leader_errors(x_e, h_e, x_v), c_e, self.mu)
        if x_f.shape[0]:
            u_f, dc_f = self._layer(x_f, self.follower_errors(x_f, x_e), c_f, self.eta)
        else:
            u_f, dc_f = np.zeros((0, self.B.shape[1])), c_f
        return u_f, u_e, dc_f, dc_e

    def virtual_leader_rate(self, x_v: np.ndarray, u_v: np.ndarray) -> np.ndarray:
        """Eq. (4.2): ``x_{N+1}' = (A + B K_1) x_{N+1} + B u_{N+1}``."""
        return x_v @ (self.A + self.B @ self.gains.K1).T + self.B @ u_v
