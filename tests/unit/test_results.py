"""The run folder's time series as text."""

import csv
import io

import numpy as np

from platoon.results import Trajectory


def test_instants_of_a_long_run_stay_apart_in_the_csv():
    # Six significant digits merged 10000.01 s and 10000.02 s (three hours at 0.01 s reach them).
    t = 10_000.0 + 0.01 * np.arange(4)
    traj = Trajectory(t=t, agents=["v0"], columns={"p": np.zeros((4, 1))})
    rows = list(csv.reader(io.StringIO(traj.to_csv())))[1:]
    assert [float(r[0]) for r in rows] == list(t)
