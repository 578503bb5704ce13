r"""Design of the distributed optimal formation protocol and its observer, Eq. (5.51)-(5.78).

.. math::
    v_i = -c K \xi_i + \gamma_i, \qquad
    \dot{\hat x}_{ri} = A_r \hat x_{ri} + B_r v_i - c F (y_i - C_r \hat x_{ri})

with :math:`\xi_i` the neighbourhood error of the estimates (Eq. 5.51 with the
signs gathered), :math:`K = R^{-1} B_r^T P` from the ARE (5.68), the coupling
gain c of (5.70) over every topology of the switching set, and the Kalman-Bucy
gain of (5.77)-(5.78). The thesis writes the observer correction as
:math:`-cF\tilde y` and asks :math:`A_r + cFC_r` to be Hurwitz, so here
:math:`F = -\bar P C_r^T \bar R^{-1} / c`: then :math:`cF` is minus the
Kalman-Bucy gain and :math:`A_r + cFC_r = A_r - \bar P C_r^T \bar R^{-1} C_r`.

Our extension (not the thesis), selected by ``design.integral``: integral
action on the outputs. Each UAV integrates its neighbourhood error of the
measured outputs, :math:`\dot\zeta_i = \sum_j a_{ij}(\tilde y_i - \tilde y_j) + g_i \tilde y_i`
with :math:`\tilde y_i = y_i - C_r(h_i + x_0)`, and the protocol becomes
:math:`v_i = -cK\xi_i - cK_I\zeta_i + \gamma_i` with :math:`[K, K_I] = R^{-1}B_a^T P_a`
from the ARE (5.68) of the augmented model :math:`A_a = [[A_r, 0], [C_r, 0]]`,
:math:`B_a = [B_r; 0]`. Since :math:`\zeta = ((L+G) \otimes I)\int \tilde y`, this is the
thesis's protocol on the augmented agent, so (5.70) still gives the coupling
gain; a constant force or model error is then removed (:math:`\dot\zeta = 0` forces
:math:`\tilde y = 0` as L + G is nonsingular). The observer (5.77)-(5.78) is unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from platoon.core.design import lqr_gain
from platoon.core.graph import CommGraph
from platoon.errors import DesignError


@dataclass(frozen=True)
class SwarmGains:
    """The protocol's design.

    Attributes
    ----------
    K : (m, n) ndarray
        ``R^{-1} B_r^T P``, Eq. (5.69) (positive sign: the protocol subtracts it).
    P : (n, n) ndarray
    c : float
        Coupling gain.
    c_min : float
        1 / (2 lambda_r), Eq. (5.70).
    lambda_r : float
        Smallest real part of an eigenvalue of L + G over the switching set.
    F : (n, p) ndarray
        Observer gain in the thesis's sign convention (module docstring).
    K_I : (m, p) ndarray or None
        Gain on the output integrals of our extension; none: the thesis's design.
    """

    K: np.ndarray
    P: np.ndarray
    c: float
    c_min: float
    lambda_r: float
    F: np.ndarray
    K_I: np.ndarray | None = None

    def augmented(self, A_r: np.ndarray, B_r: np.ndarray, C_r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The model and gain the tracking runs on: (A_r, B_r, K), or the augmented ones with integral action."""
        if self.K_I is None:
            return A_r, B_r, self.K
        return (*augment(A_r, B_r, C_r), np.hstack([self.K, self.K_I]))

    def as_dict(self) -> dict:
        extra = {} if self.K_I is None else {"K_I": self.K_I.tolist()}
        return {
            "K": self.K.tolist(),
            "P": self.P.tolist(),
            "c": self.c,
            "c_min": self.c_min,
            "lambda_r": self.lambda_r,
            "F": self.F.tolist(),
            **extra,
        }


def topology_eigenvalues(graphs: Sequence[CommGraph], leader: str) -> np.ndarray:
    """Eigenvalues of L + G of every topology (Assumption 5.3.1 checked for each)."""
    out = []
    for k, g in enumerate(graphs):
        lost = g.unreachable_from([leader])
        if lost:
            raise DesignError(f"topology {k}: Assumption 5.3.1 fails, no path from the leader to {lost}")
        l1, _, _ = g.partition([leader])
        out.append(np.linalg.eigvals(l1.toarray()))
    return np.concatenate(out)


def design_swarm(
    A_r: np.ndarray,
    B_r: np.ndarray,
    C_r: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    graphs: Sequence[CommGraph],
    leader: str,
    Q_obs: np.ndarray,
    R_obs: np.ndarray,
    c: float | None = None,
    Q_int: np.ndarray | None = None,
) -> SwarmGains:
    """K from (5.68)-(5.69), c from (5.70) (or checked against it), F from (5.77)-(5.78).

    With ``Q_int`` (the weights of the output integrals, (p, p)), K and K_I come from the
    ARE of the augmented model instead (our extension, module docstring).
    """
    if Q_int is None:
        K_thesis, P = lqr_gain(A_r, B_r, Q, R)
        K_I = None
    else:
        A_a, B_a = augment(A_r, B_r, C_r)
        K_a, P = lqr_gain(A_a, B_a, sla.block_diag(Q, Q_int), R)
        K_thesis, K_I = K_a[:, : A_r.shape[0]], -K_a[:, A_r.shape[0] :]
    lam = topology_eigenvalues(graphs, leader)
    lambda_r = float(lam.real.min())
    c_min = 1.0 / (2.0 * lambda_r)
    if c is None:
        c = c_min
    elif c < c_min:
        raise DesignError(f"coupling gain c = {c:g} is below 1/(2 lambda_R) = {c_min:.4g}, condition (5.70)")
    try:
        P_obs = sla.solve_continuous_are(A_r.T, C_r.T, Q_obs, R_obs)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the observer Riccati equation (5.78) has no stabilising solution: {exc}") from exc
    F = -(P_obs @ C_r.T @ np.linalg.inv(R_obs)) / c
    return SwarmGains(-K_thesis, P, float(c), c_min, lambda_r, F, K_I)


def augment(A_r: np.ndarray, B_r: np.ndarray, C_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_a = [[A_r, 0], [C_r, 0]] and B_a = [B_r; 0]: the model with the integrals of its outputs."""
    n, p = A_r.shape[0], C_r.shape[0]
    A_a = np.block([[A_r, np.zeros((n, p))], [C_r, np.zeros((p, p))]])
    return A_a, np.vstack([B_r, np.zeros((p, B_r.shape[1]))])


def closed_loop_spectra(
    A_r: np.ndarray, B_r: np.ndarray, C_r: np.ndarray, gains: SwarmGains, eigenvalues: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Largest real parts of A_r - c lambda_i B_r K (one per lambda_i) and of A_r + c F C_r, Eq. (5.56).

    With integral action the first are those of the augmented A_a - c lambda_i B_a [K, K_I].
    """
    A_t, B_t, K_t = gains.augmented(A_r, B_r, C_r)
    tracking = np.array([np.linalg.eigvals(A_t - gains.c * lam * B_t @ K_t).real.max() for lam in eigenvalues])
    observer = np.linalg.eigvals(A_r + gains.c * gains.F @ C_r).real
    return tracking, observer
