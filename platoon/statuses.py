"""Run statuses: how a run stands in a queue and how it ends, in one place.

A run ends ``succeeded``, ``failed``, ``diverged``, ``unsafe``, ``refused`` or
``cancelled``; ``queued`` and ``running`` exist only in the service's queue.
The members are strings, so they compare, print and serialise as their values.
"""

from __future__ import annotations

from enum import StrEnum


class RunStatus(StrEnum):
    """Where a run stands."""

    QUEUED = "queued"
    """Waiting for a worker (service only)."""
    RUNNING = "running"
    """A worker is running it (service only)."""
    SUCCEEDED = "succeeded"
    """Ran to its end with finite states and nothing unsafe."""
    FAILED = "failed"
    """Stopped by an error of the simulator or the input; what was computed is kept."""
    DIVERGED = "diverged"
    """A state went non-finite or grew past the scenario's divergence threshold."""
    UNSAFE = "unsafe"
    """Ran to its end, but broke a safety condition (a collision, for instance)."""
    REFUSED = "refused"
    """Never started: its design or integration step was refused (a gain bound, RK4's stability
    region); the message says which and why."""
    CANCELLED = "cancelled"
    """Stopped on request."""


OUTCOMES: tuple[RunStatus, ...] = (
    RunStatus.SUCCEEDED,
    RunStatus.FAILED,
    RunStatus.DIVERGED,
    RunStatus.UNSAFE,
    RunStatus.REFUSED,
    RunStatus.CANCELLED,
)
"""The statuses a run can end with."""
