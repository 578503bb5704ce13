"""The ACC fallback: its headway keeps a string of such vehicles stable for every engine lag."""

from __future__ import annotations

import numpy as np
import pytest

from platoon.controllers.acc import HEADWAY_MARGIN, string_stable_headway
from platoon.scenario.platoon import FallbackSpec

OMEGA = np.logspace(-3, 2, 20_000)  # [rad/s]


def peak_gain(tau: float, k_gap: float, k_speed: float, h: float) -> float:
    """sup |G(j w)| of the speed of an ACC vehicle to the speed ahead, with engine lag tau."""
    s = 1j * OMEGA
    return float(np.abs((k_speed * s + k_gap) / (tau * s**3 + s**2 + (k_speed + k_gap * h) * s + k_gap)).max())


@pytest.mark.parametrize("tau", [0.1, 0.2, 0.33, 0.5, 0.62, 0.7, 0.85, 0.9, 1.0, 1.5])
def test_the_default_fallback_is_string_stable_for_every_lag(tau):
    fb = FallbackSpec()
    h = float(string_stable_headway(np.array([tau]), fb.k_gap, fb.k_speed, fb.headway)[0])
    assert h >= fb.headway
    assert peak_gain(tau, fb.k_gap, fb.k_speed, h) <= 1 + 1e-9
    if h > fb.headway:
        # The raise is no larger than it must be: just below the edge the string amplifies.
        assert peak_gain(tau, fb.k_gap, fb.k_speed, h - HEADWAY_MARGIN - 0.05) > 1.0


def test_light_vehicles_keep_the_asked_headway_and_heavy_ones_get_more():
    fb = FallbackSpec()
    h = string_stable_headway(np.array([0.2, 0.5, 0.9]), fb.k_gap, fb.k_speed, fb.headway)
    assert h[0] == h[1] == fb.headway
    # 2 tau + (1 - 2 tau k_v)^2 / (4 tau k_s) + margin for tau = 0.9 s.
    assert h[2] == pytest.approx(1.8 + (1 - 1.44) ** 2 / 0.72 + HEADWAY_MARGIN)
