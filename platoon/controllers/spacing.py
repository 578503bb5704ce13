"""Spacing policies: where each follower should be relative to the leader.

Follower ``k`` (platoon rank, 1 behind the leader) aims at the position
``p_0 + d_k`` with ``d_k < 0`` (ERRATA: followers behind the leader), the
position component of the formation vector d_i of Sec. 6.2.3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class SpacingPolicy(Protocol):
    """Position offsets of the followers, affine in each follower's own speed.

    ``offsets(rank, v) = offsets(rank, 0) + speed_sensitivity(rank) * v``;
    the controller relies on this form (:func:`platoon.control.platoon.projection`).
    """

    def offsets(self, rank: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Desired position relative to the leader [m] for followers of ``rank`` at speed ``v`` [m/s]."""
        ...

    def speed_sensitivity(self, rank: np.ndarray) -> np.ndarray:
        """d(offset)/d(v) [s], zero for a constant spacing."""
        ...


@dataclass(frozen=True)
class ConstantSpacing:
    """The thesis's policy: ``d_k = -k d_r`` (Sec. 6.2.3).

    Attributes
    ----------
    d_r : float
        Front-to-front distance between consecutive vehicles [m].
    """

    d_r: float

    def offsets(self, rank: np.ndarray, v: np.ndarray) -> np.ndarray:
        return -rank * self.d_r

    def speed_sensitivity(self, rank: np.ndarray) -> np.ndarray:
        return np.zeros_like(rank, dtype=float)


@dataclass(frozen=True)
class TimeHeadway:
    """Constant time headway: ``d_k = -k (d_r + h v_k)``, with the follower's own speed.

    In steady state every vehicle drives at the leader's speed ``v`` and
    consecutive vehicles are ``d_r + h v`` apart (front to front). Only the
    follower's own, locally measured speed enters its offset.

    Attributes
    ----------
    d_r : float
        Standstill front-to-front distance [m].
    headway : float
        Time headway h [s].
    """

    d_r: float
    headway: float

    def offsets(self, rank: np.ndarray, v: np.ndarray) -> np.ndarray:
        return -rank * (self.d_r + self.headway * v)

    def speed_sensitivity(self, rank: np.ndarray) -> np.ndarray:
        return -rank * self.headway


SPACING_POLICIES: dict[str, Callable[..., SpacingPolicy]] = {}


def register_spacing_policy(name: str, factory: Callable[..., SpacingPolicy]) -> None:
    """Add a spacing policy; a name can be registered once."""
    if name in SPACING_POLICIES:
        raise ValueError(f"spacing policy {name!r} is already registered")
    SPACING_POLICIES[name] = factory


register_spacing_policy("constant", ConstantSpacing)
register_spacing_policy("headway", TimeHeadway)
