"""Benchmarks run as commands (``platoon bench NAME``); never timed inside tests.

Each prints ratios measured side by side in one invocation. Entries are lazy:
listing them imports no simulator.
"""

from __future__ import annotations

from collections.abc import Callable

from platoon.registry import Ref, Registry, ref

BENCHMARKS: Registry[Ref[Callable[..., int]]] = Registry("benchmark")


def register_benchmark(name: str, bench: str | Callable[..., int]) -> None:
    """Add a benchmark ``bench(as_json=...) -> exit code``; a name can be registered once."""
    BENCHMARKS.register(name, ref(bench))


register_benchmark("ode", "platoon.bench.ode:run")
register_benchmark("sumo", "platoon.bench.sumo:run")
register_benchmark("highway", "platoon.bench.highway:run")
register_benchmark("service", "platoon.bench.service:run")
register_benchmark("batch", "platoon.bench.batch:run")
register_benchmark("gym", "platoon.bench.gym:run")
