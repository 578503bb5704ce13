"""Ragged arrays laid out for compiled loops (platoon.core.packing)."""

import numpy as np

from platoon.core.packing import joined, padded


def test_joined_parts_come_back_from_their_bounds():
    parts = [np.array([3, 1]), np.array([], dtype=int), np.array([7, 8, 9])]
    flat, bounds = joined(parts)
    np.testing.assert_array_equal(bounds, [0, 2, 2, 5])
    for g, part in enumerate(parts):
        np.testing.assert_array_equal(flat[bounds[g] : bounds[g + 1]], part)
    assert joined([])[0].size == 0 and joined([])[1].tolist() == [0]


def test_padded_parts_come_back_from_their_shapes_and_the_rest_is_zero():
    parts = [np.ones((2, 3)), 2.0 * np.ones((1, 5))]
    out, shapes = padded(parts, 2)
    assert out.shape == (2, 2, 5) and shapes.tolist() == [[2, 3], [1, 5]]
    for g, part in enumerate(parts):
        np.testing.assert_array_equal(out[g, : shapes[g, 0], : shapes[g, 1]], part)
    assert out.sum() == 6.0 + 10.0
    empty, none = padded([], 1)
    assert empty.shape == (0, 0) and none.shape == (0, 1)
