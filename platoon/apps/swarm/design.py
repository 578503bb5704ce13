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

Our extension (not the thesis), selected by ``design.disturbance_observer``:
each Kalman-Bucy observer also estimates a constant disturbance :math:`d_i` of
the outputs' accelerations [rad/s^2, m/s^2]
(:math:`\dot x_{ri} = A_r x_{ri} + B_r v_i + E d_i`, :math:`E = B_r M_0^{-1} = U^{-1} B_c`,
:math:`\dot d_i = w_d`), from the ARE (5.78) of the augmented model
:math:`A_o = [[A_r, E], [0, 0]]`, :math:`C_o = [C_r, 0]` with the process-noise
intensity ``diag(Q_obs, Q_d)``, and the UAV applies :math:`v_i - M_0^{-1} \hat d_i`.
The protocol (5.51), K, c and the observer's own equation (5.52) on
:math:`\hat x_{ri}` are the thesis's; a constant force or torque, or a model
error that acts like one, is estimated and cancelled, so the outputs reach the
formation without offset (the estimation error obeys the stable
:math:`A_o + c F_o C_o`; the tracking is the thesis's, on the estimates).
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
    F_d : (m, p) ndarray or None
        Gain of the disturbance estimate d_hat, same convention: d(d_hat)/dt = -c F_d (y - C_r x_hat);
        none: the thesis's observer.
    E : (n, p) ndarray or None
        Where the disturbance enters the model.
    """

    K: np.ndarray
    P: np.ndarray
    c: float
    c_min: float
    lambda_r: float
    F: np.ndarray
    F_d: np.ndarray | None = None
    E: np.ndarray | None = None

    def as_dict(self) -> dict:
        extra = {} if self.F_d is None else {"F_d": self.F_d.tolist()}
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
    Q_d: np.ndarray | None = None,
    E: np.ndarray | None = None,
) -> SwarmGains:
    """K from (5.68)-(5.69), c from (5.70) (or checked against it), F from (5.77)-(5.78).

    With ``Q_d`` ((p, p), the intensity of the disturbance's random walk) and ``E`` ((n, p),
    where the disturbance enters) the observer is the augmented one of our extension
    (module docstring), its gain split into F and F_d.
    """
    K_thesis, P = lqr_gain(A_r, B_r, Q, R)
    lam = topology_eigenvalues(graphs, leader)
    lambda_r = float(lam.real.min())
    c_min = 1.0 / (2.0 * lambda_r)
    if c is None:
        c = c_min
    elif c < c_min:
        raise DesignError(f"coupling gain c = {c:g} is below 1/(2 lambda_R) = {c_min:.4g}, condition (5.70)")
    A_o, C_o = (A_r, C_r) if Q_d is None else augment(A_r, E, C_r)
    try:
        P_obs = sla.solve_continuous_are(A_o.T, C_o.T, Q_obs if Q_d is None else sla.block_diag(Q_obs, Q_d), R_obs)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the observer Riccati equation (5.78) has no stabilising solution: {exc}") from exc
    F = -(P_obs @ C_o.T @ np.linalg.inv(R_obs)) / c
    n = A_r.shape[0]
    return SwarmGains(-K_thesis, P, float(c), c_min, lambda_r, F[:n], None if Q_d is None else F[n:], E)


def augment(A_r: np.ndarray, E: np.ndarray, C_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_o = [[A_r, E], [0, 0]] and C_o = [C_r, 0]: the model with a constant disturbance entering through E."""
    n, m = E.shape
    A_o = np.block([[A_r, E], [np.zeros((m, n + m))]])
    return A_o, np.hstack([C_r, np.zeros((C_r.shape[0], m))])


def closed_loop_spectra(
    A_r: np.ndarray, B_r: np.ndarray, C_r: np.ndarray, gains: SwarmGains, eigenvalues: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Largest real parts of A_r - c lambda_i B_r K (one per lambda_i) and of A_r + c F C_r, Eq. (5.56).

    With the disturbance observer, the second are those of the augmented A_o + c [F; F_d] C_o.
    """
    tracking = np.array([np.linalg.eigvals(A_r - gains.c * lam * B_r @ gains.K).real.max() for lam in eigenvalues])
    if gains.F_d is None:
        observer = np.linalg.eigvals(A_r + gains.c * gains.F @ C_r).real
    else:
        A_o, C_o = augment(A_r, gains.E, C_r)
        observer = np.linalg.eigvals(A_o + gains.c * np.vstack([gains.F, gains.F_d]) @ C_o).real
    return tracking, observer
