"""``platoon bench batch``: tasks per minute of one fixed sweep of short SUMO runs, side by side.

The same sweep (24 runs of ``platoon-v2v-pf`` for 10 s, no plots) runs into a
fresh folder on the local pool with 1 and 2 workers and on a Dask
``LocalCluster`` of 2 workers. The goals (2 workers at least 1.8x one; Dask
within 10 % of the local pool) are ratios of these figures. The per-task
overhead is measured apart: a fresh interpreter importing what a worker
imports, and SUMO's start and close on the network with no vehicles, beside
the mean time a task spends in its run.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = {
    "name": "bench-batch",
    "base": "platoon-v2v-pf",
    "set": {"duration": 10.0},
    "grid": {"communication.loss.p": [0.0, 0.1, 0.2, 0.3], "controller.phi": [10.0, 15.0, 20.0]},
    "seeds": 2,
    "metrics": ["max_abs_spacing_error_m"],
}
TASKS = 24
REPEATS = 3  # of the interpreter start, for a median


def _import_s() -> float:
    """A fresh interpreter importing the task's modules and libsumo [s], median of :data:`REPEATS`."""
    code = "import platoon.batch.task, platoon.run, libsumo"
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _sumo_start_s() -> float:
    """SUMO's start and close on the sweep's network with no vehicles, in a fresh process [s]."""
    code = (
        "import time, libsumo\n"
        "from platoon.backends.sumo.networks import network\n"
        "net = network('highway').net_file\n"
        "t0 = time.perf_counter()\n"
        "libsumo.start(['sumo', '-n', str(net), '--no-step-log', '--no-warnings'])\n"
        "libsumo.simulationStep()\n"
        "libsumo.close()\n"
        "print(time.perf_counter() - t0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def _measure(workers: int, scheduler: str | None) -> dict[str, float]:
    from platoon.batch import load_sweep, run_batch

    plan = load_sweep(SWEEP)
    with tempfile.TemporaryDirectory(prefix="platoon-bench-batch-") as tmp:
        t0 = time.perf_counter()
        outcome = run_batch(plan, Path(tmp), workers=workers, scheduler=scheduler, plots=False)
        wall = time.perf_counter() - t0
    bad = [line for line in outcome.lines if line["status"] != "succeeded"]
    if bad:
        raise RuntimeError(f"bench sweep task ended {bad[0]['status']}: {bad[0]['reason']}")
    run_s = statistics.mean(line["wall_time_s"] for line in outcome.lines)
    return {"wall_s": wall, "tasks_per_min": 60.0 * len(outcome.lines) / wall, "mean_run_s": run_s}


def run(as_json: bool = False) -> int:
    """Measure and print; returns the exit code."""
    one = _measure(1, None)
    two = _measure(2, None)
    try:
        dask = _measure(2, "local")
    except ImportError:
        dask = None
    doc = {
        "tasks": TASKS,
        "local_1_worker": one,
        "local_2_workers": two,
        "dask_local_2_workers": dask,
        "speedup_2_over_1": two["tasks_per_min"] / one["tasks_per_min"],
        "dask_over_local": None if dask is None else dask["tasks_per_min"] / two["tasks_per_min"],
        "overhead": {"interpreter_and_imports_s": _import_s(), "sumo_start_close_s": _sumo_start_s()},
    }
    if as_json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{TASKS} SUMO runs of 10 s: one worker {one['tasks_per_min']:.1f} tasks/min, two {two['tasks_per_min']:.1f}")
    print(f"  2 workers / 1 worker: {doc['speedup_2_over_1']:.2f}x (goal >= 1.8x)")
    if dask is not None:
        print(
            f"  Dask LocalCluster, 2 workers: {dask['tasks_per_min']:.1f} tasks/min, {doc['dask_over_local']:.2f}x "
            "the local pool (goal within 10 %)"
        )
    o = doc["overhead"]
    print(
        f"  per-task overhead: a worker's start and imports {o['interpreter_and_imports_s']:.2f} s (once per "
        f"worker), SUMO start+close {o['sumo_start_close_s']:.3f} s (every task); a run {one['mean_run_s']:.2f} s"
    )
    return 0
