"""Ragged per-group arrays laid out for compiled loops: joined end to end, or padded into one array.

A compiled call over every group at once (every lane of a route, say)
costs one dispatch instead of one a group; numba takes arrays, not lists of
them, so the groups' arrays travel joined with their bounds or padded with
their shapes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def joined(parts: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The 1-D ``parts`` end to end, and their bounds (G + 1,) int64: part ``g`` is ``out[bounds[g]:bounds[g + 1]]``."""
    bounds = np.cumsum([0] + [p.size for p in parts]).astype(np.int64)
    return (np.concatenate(parts) if parts else np.zeros(0)), bounds


def padded(parts: Sequence[np.ndarray], ndim: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``ndim``-dimensional ``parts`` stacked, each zero-padded to the largest extent on every axis, and
    their shapes (G, ndim) int64: part ``g`` is ``out[g, :shapes[g, 0], :shapes[g, 1], ...]``."""
    shapes = np.array([p.shape for p in parts], dtype=np.int64).reshape(len(parts), ndim)
    out = np.zeros((len(parts), *shapes.max(axis=0, initial=0)))
    for g, p in enumerate(parts):
        out[(g, *(slice(s) for s in p.shape))] = p
    return out, shapes
