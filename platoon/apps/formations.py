"""Formation references of Chapters 3 and 4 built from their specs: each agent's h_i(t) with its exact derivative."""

from __future__ import annotations

import numpy as np

from platoon.core.signals import Constant, Harmonic
from platoon.scenario.specs import HarmonicShape, LineSpec, RingSpec, StaticShape


def group_shapes(spec: RingSpec | LineSpec, members: list[str]) -> dict[str, Harmonic | Constant]:
    """Each member's h_i for a ring (phases ``phase0 + 2 pi k / count``) or a line of agents."""
    if isinstance(spec, RingSpec):
        return {
            a: Harmonic(
                tuple(spec.amplitudes), spec.omega, spec.phase0 + 2 * np.pi * k / len(members), tuple(spec.offsets)
            )
            for k, a in enumerate(members)
        }
    origin, step = np.asarray(spec.origin, float), np.asarray(spec.step, float)
    return {a: Constant(tuple(origin + k * step)) for k, a in enumerate(members)}


def shape_of(spec: HarmonicShape | StaticShape) -> Harmonic | Constant:
    """One agent's h_i from its own shape."""
    if isinstance(spec, HarmonicShape):
        return Harmonic(tuple(spec.amplitudes), spec.omega, spec.phase, tuple(spec.offsets))
    return Constant(tuple(spec.value))
