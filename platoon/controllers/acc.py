"""Local fallback: constant-time-headway adaptive cruise control on the vehicle's own sensors.

A follower that has lost every communication path to the leader cannot run
Eq. (6.6) meaningfully; it drives on its own radar gap and speed until a path
comes back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HeadwayACC:
    r"""Constant-time-headway ACC.

    .. math:: u = k_s (s - s_0 - h v) + k_v (v_{ahead} - v), \quad
              u \in [-b_{max}, a_{max}]

    With the engine lag of Eq. (6.3) the gap error obeys
    :math:`\tau e''' + e'' + (k_v + k_s h) e' + k_s e = 0`, stable whenever
    :math:`k_v + k_s h > \tau k_s` (the defaults leave a wide margin for
    tau up to 1 s).

    Attributes
    ----------
    headway : float
        h [s].
    standstill : float
        s_0 [m], bumper to bumper.
    k_gap : float
        k_s [1/s^2].
    k_speed : float
        k_v [1/s].
    max_accel, max_brake : float
        Limits of the command [m/s^2].
    """

    headway: float
    standstill: float
    k_gap: float
    k_speed: float
    max_accel: float
    max_brake: float

    def command(self, gap: np.ndarray, v: np.ndarray, v_ahead: np.ndarray) -> np.ndarray:
        """Commanded acceleration [m/s^2] for radar gaps [m], own speeds and speeds ahead [m/s]."""
        u = self.k_gap * (gap - self.standstill - self.headway * v) + self.k_speed * (v_ahead - v)
        return np.clip(u, -self.max_brake, self.max_accel)
