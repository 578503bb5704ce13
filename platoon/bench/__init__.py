"""Benchmarks run as commands (``platoon bench NAME``); never timed inside tests."""

from __future__ import annotations

from collections.abc import Callable

BENCHMARKS: dict[str, Callable[..., int]] = {}


def register_benchmark(name: str, bench: Callable[..., int]) -> None:
    """Add a benchmark ``bench(as_json=...) -> exit code``; a name can be registered once."""
    if name in BENCHMARKS:
        raise ValueError(f"benchmark {name!r} is already registered")
    BENCHMARKS[name] = bench


def _register_builtin_benchmarks() -> None:
    from platoon.bench import ode, service, sumo

    register_benchmark("ode", ode.run)
    register_benchmark("sumo", sumo.run)
    register_benchmark("service", service.run)


_register_builtin_benchmarks()
