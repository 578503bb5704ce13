"""The nonholonomic unicycle robot of Sec. 3.4.1 and its feedback linearisation to a double integrator.

Robot state ``[x, y, theta, v]`` with inputs ``q = v'`` and ``omega = theta'``;
its linear image is ``[x, v_x, y, v_y]`` with ``v_x = v cos theta``,
``v_y = v sin theta``, the double integrator of Eq. (3.2) in Sec. 3.4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

V_MAX = 10.0  # [m/s] the velocity limit of Sec. 3.4.1
V_EPS = 0.05  # [m/s] regularisation of the v = 0 singularity (robots start at rest)
V_BAND = 0.05  # [m/s] band below the speed limit over which the acceleration along the heading tapers off

DOUBLE_INTEGRATOR_A = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
DOUBLE_INTEGRATOR_B = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], dtype=float)


@dataclass(frozen=True)
class Unicycles:
    r"""Any number of identical unicycles.

    The linearising input inverts :math:`[\dot v_x, \dot v_y]^T = M(\theta, v) [q, \omega]^T`:

    .. math::
        q = \cos\theta\, u_x + \sin\theta\, u_y, \qquad
        \omega = (-\sin\theta\, u_x + \cos\theta\, u_y) / v

    (Sec. 3.4.1 prints :math:`-\cos\theta / v` in the second row; the inverse of
    M has :math:`+\cos\theta / v`.) At :math:`|v| < v_\epsilon` the division uses
    :math:`\pm v_\epsilon`: a robot at rest first turns towards the commanded
    acceleration while it speeds up along its heading, and the linearisation is
    exact once :math:`|v| \ge v_\epsilon`. The speed is held within
    :math:`\pm v_{max}` by tapering q linearly to zero over the last
    :data:`V_BAND` below the limit.

    Attributes
    ----------
    v_max : float
        [m/s].
    v_eps : float
        [m/s].
    """

    v_max: float = V_MAX
    v_eps: float = V_EPS

    @staticmethod
    def to_linear(s: np.ndarray) -> np.ndarray:
        """``[x, v_x, y, v_y]`` of robot states ``[x, y, theta, v]`` (..., M, 4)."""
        # Written column by column: the solvers call this on a few robots tens of thousands of times, where
        # numpy's cost is its calls (moveaxis and stack cost more than the arithmetic).
        out = np.empty_like(s, dtype=float)
        th, v = s[..., 2], s[..., 3]
        out[..., 0] = s[..., 0]
        out[..., 1] = v * np.cos(th)
        out[..., 2] = s[..., 1]
        out[..., 3] = v * np.sin(th)
        return out

    @staticmethod
    def from_linear(z: np.ndarray) -> np.ndarray:
        """Robot states for linear states (M, 4); a robot at rest faces along +x."""
        x, vx, y, vy = z.T
        return np.stack([x, y, np.arctan2(vy, vx), np.hypot(vx, vy)], axis=-1)

    def rates(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``d/dt [x, y, theta, v]`` (M, 4) under the linearising input for accelerations ``u`` (M, 2)."""
        th, v = s[:, 2], s[:, 3]
        c, sn = np.cos(th), np.sin(th)
        ux, uy = u[:, 0], u[:, 1]
        q = c * ux + sn * uy
        v_div = np.where(v >= 0, np.maximum(v, self.v_eps), np.minimum(v, -self.v_eps))
        out = np.empty((s.shape[0], 4))
        out[:, 0] = v * c
        out[:, 1] = v * sn
        out[:, 2] = (-sn * ux + c * uy) / v_div
        # The speed limit tapers q to zero over the last V_BAND below it instead of cutting it at the
        # limit: a cut makes the limit a sliding surface on which an implicit solver (LSODA) can stall,
        # since the commanded accelerations at the start reach thousands of m/s^2. (np.clip's own call
        # costs more than these two.)
        room = np.where(q > 0, self.v_max - v, self.v_max + v)
        out[:, 3] = q * np.minimum(np.maximum(room / V_BAND, 0.0), 1.0)
        return out
