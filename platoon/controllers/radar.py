"""A follower's own radar: the bumper gap to the vehicle ahead in its platoon and that vehicle's speed.

The radar is an on-board sensor, not communication: a law reads it without
delay, loss or a link of the graph. On the ``ode`` backend it measures the
true states; on ``sumo`` the bridge sets every member's model position to
SUMO's at each step and checks SUMO's own radar gaps against the model's
(:mod:`platoon.backends.sumo.bridge`), so the reading is SUMO's gap within
``metrics.mismatch_tol``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RADAR_RANGE = 250.0
"""How far ahead a member's radar sees on a road backend [m] (``sumo``, ``highway``)."""


@dataclass(frozen=True)
class Radar:
    """Radar readings of every follower.

    Attributes
    ----------
    followers, ahead : (N,) ndarray of int
        Vehicle indices of the followers and of the vehicle ahead of each.
    ahead_length : (N,) ndarray
        Length of the vehicle ahead [m].
    """

    followers: np.ndarray
    ahead: np.ndarray
    ahead_length: np.ndarray

    def read(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bumper gap [m] and speed of the vehicle ahead [m/s] of every follower, (N,) each, from every vehicle's
        position [m] and speed [m/s] (n,)."""
        return p[self.ahead] - p[self.followers] - self.ahead_length, v[self.ahead]
