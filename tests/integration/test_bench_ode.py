"""The peer of ``platoon bench ode``: the same platoon built in python-control, one ``nlsys`` per vehicle."""

import warnings

import numpy as np

from platoon.apps.platoon.assembly import assemble
from platoon.bench.ode import bench_scenario, reference_positions, simulate_python_control, simulate_rk4


def test_python_controls_platoon_is_ours_within_its_tolerance_and_warns_of_nothing():
    problem = assemble(bench_scenario(10))
    _, t, y = simulate_rk4(problem)
    X, _ = problem.split(y)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        _, p = simulate_python_control(problem, t, 1e-6)
    assert not said, [str(w.message) for w in said]
    # RK45 at rtol 1e-6: micrometres (2.2e-6 m measured, against ours and against DOP853); a link taken
    # from the wrong vehicle or a missing feedback term is off by metres.
    assert np.abs(p - X[..., 0]).max() < 2e-5
    assert np.abs(p - reference_positions(problem, t)).max() < 2e-5
