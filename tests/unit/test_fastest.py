"""The compiled check before every ETDRK4 step (platoon.apps.platoon.kernel.fastest) against numpy's argmax."""

import numpy as np
import pytest

from platoon.apps.platoon.kernel import fastest, too_fast


@pytest.mark.parametrize("seed", range(5))
def test_it_picks_what_argmax_picks_ties_and_nans_included(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=40)
    scale = rng.random(40)
    scale[::7] = 0.0  # members off the law: their weights do not count
    assert fastest(x, scale) == np.argmax(np.abs(x) * scale)
    x[[5, 30]] = 9.0
    scale[[5, 30]] = 1.0
    assert fastest(x, scale) == 5  # the first of two equal rates
    x[17] = np.nan
    assert fastest(x, scale) == 17 == np.argmax(np.abs(x) * scale)
    x[17], x[3], scale[3] = 1.0, np.inf, 0.0  # inf times zero is NaN: a weight gone non-finite is reported
    assert fastest(x, scale) == 3 == np.argmax(np.abs(x) * scale)


def test_too_fast_names_the_fastest_weight_only_past_the_bound():
    x, scale = np.array([0.5, -4.0, 2.0]), np.array([1.0, 1.0, 3.0])
    # The rates are 0.5, 4 and 6 /s: at 0.1 s the largest, 0.6, is within 1; at 0.2 s, 1.2, it is not.
    assert too_fast(x, scale, 0.1, 1.0) == -1
    assert too_fast(x, scale, 0.2, 1.0) == 2
    assert too_fast(x, scale, 1.0 / 6.0, 1.0) == -1  # at the bound exactly, within it
    x[0] = np.nan
    assert too_fast(x, scale, 0.1, 1.0) == 0  # a weight gone non-finite is too fast for any step
    assert too_fast(np.zeros(0), np.zeros(0), 0.1, 1.0) == -1
