"""Batch runs: sweeps of scenarios over grids, paired and random values and seeds, on a local process
pool or Dask, resumable, into one results table (:mod:`platoon.batch.sweep`, :mod:`platoon.batch.runner`)."""

from platoon.batch.runner import BatchOutcome, run_batch
from platoon.batch.sweep import Plan, SweepSpec, Task, load_sweep

__all__ = ["BatchOutcome", "Plan", "SweepSpec", "Task", "load_sweep", "run_batch"]
