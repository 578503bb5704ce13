"""Episodes: a platoon run advanced from outside, one control period at a time (the Gymnasium environment).

A backend that can be driven this way registers ``open_episode(problem,
seed) -> Episode`` beside its ``simulate`` (``register_backend(...,
episode="pkg.mod:open_episode")``). An episode holds the same assembled
problem and the same models as the backend's ``simulate``: advanced with no
extra input to the scenario's end, it records what ``simulate`` records, so
that an agent that does nothing reproduces the controller's own run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from platoon.results import RunResult


@dataclass(frozen=True)
class EpisodeState:
    """Where every vehicle of the platoon is, in the scenario's vehicle order.

    Attributes
    ----------
    t : float
        Simulated time reached [s].
    p, v, a : (n,) ndarray
        Position along the route [m], speed [m/s] and acceleration [m/s^2].
    gap : (n,) ndarray
        Bumper-to-bumper gap to whatever is ahead on the radar [m]: the
        predecessor, or a vehicle that cut in; NaN where nothing is seen.
    collided : bool
        Whether any member has collided by ``t``.
    """

    t: float
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    gap: np.ndarray
    collided: bool


class Episode(Protocol):
    """One run of an assembled platoon problem, advanced by its caller."""

    def state(self) -> EpisodeState:
        """The state reached."""
        ...

    def advance(self, t_to: float, extra: np.ndarray) -> EpisodeState:
        """Simulate up to ``t_to`` [s] with ``extra`` (n,) [m/s^2] added to every vehicle's input, held
        over the interval: on a leader on top of its exogenous input w_0(t), on a follower on top of its
        control law, before the vehicle's limits apply."""
        ...

    def frame(self) -> np.ndarray | None:
        """An RGB picture of the road now, (H, W, 3) uint8; None where the backend draws nothing."""
        ...

    def result(self) -> RunResult:
        """What the run recorded so far, packed as ``simulate`` packs it."""
        ...

    def close(self) -> None:
        """Release the simulator (safe to call twice)."""
        ...
