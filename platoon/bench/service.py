"""``platoon bench service``: submission latency, /healthz latency under load and completed runs per
minute at 1, 10 and 50 clients.

The /healthz figures are the service's responsiveness goal (under 200 ms at
the 99th percentile while every worker runs): they are measured here, beside
the same probe on the idle service, and not asserted by any test.

A real ``platoon serve`` (:func:`services.launch.serving`) on a free loopback port with a fresh SQLite file;
the runs are short (``hu2020-platoon-pf`` for 1 s, no plots), so the figures
measure the service, not the simulation.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np

CLIENTS = (1, 10, 50)
RUNS_PER_CLIENT = 4
SHORT = {"builtin": "hu2020-platoon-pf", "set": {"duration": 1.0}, "plots": False}


def _submit(url: str, latencies: list[float], _client: int) -> list[str]:
    """One client's submissions; appends each POST's latency [s]."""
    import httpx

    ids = []
    with httpx.Client(base_url=url, timeout=30) as c:
        for _ in range(RUNS_PER_CLIENT):
            t0 = time.perf_counter()
            ids.append(c.post("/v1/runs", json=SHORT).json()["id"])
            latencies.append(time.perf_counter() - t0)
    return ids


HEALTH_EVERY_S = 0.05  # [s] between /healthz probes


def _probe(url: str, latencies: list[float], stop: threading.Event) -> None:
    """Time /healthz until ``stop``; appends each answer's latency [s]."""
    import httpx

    with httpx.Client(base_url=url, timeout=30) as c:
        while not stop.is_set():
            t0 = time.perf_counter()
            c.get("/healthz")
            latencies.append(time.perf_counter() - t0)
            stop.wait(HEALTH_EVERY_S)


def _probed(url: str, work, *args):
    """``work(*args)`` while /healthz is probed; its result and the probe's latencies [ms]."""
    health: list[float] = []
    stop = threading.Event()
    prober = threading.Thread(target=_probe, args=(url, health, stop))
    prober.start()
    try:
        out = work(*args)
    finally:
        stop.set()
        prober.join()
    return out, np.array(health) * 1e3


def run(as_json: bool = False) -> int:
    """Start the service, load it at each concurrency, print the table."""
    import httpx

    from services.launch import serving

    workers = os.cpu_count() or 1
    rows = []
    with tempfile.TemporaryDirectory(prefix="platoon-bench-") as data, serving(Path(data), workers) as url:
        _, idle = _probed(url, time.sleep, 2.0)
        for clients in CLIENTS:
            latencies: list[float] = []

            def load(clients: int = clients, latencies: list[float] = latencies) -> int:
                with ThreadPoolExecutor(clients) as pool:
                    batches = pool.map(partial(_submit, url, latencies), range(clients))
                    ids = [i for batch in batches for i in batch]
                with httpx.Client(base_url=url, timeout=30) as c:
                    pending = set(ids)
                    while pending:
                        done = {i for i in pending if c.get(f"/v1/runs/{i}").json()["status"] == "succeeded"}
                        pending -= done
                        if pending:
                            time.sleep(0.1)
                return len(ids)

            start = time.perf_counter()
            runs, health = _probed(url, load)
            elapsed = time.perf_counter() - start
            lat = np.array(latencies) * 1e3
            rows.append(
                {
                    "clients": clients,
                    "runs": runs,
                    "workers": workers,
                    "submit_p50_ms": float(np.percentile(lat, 50)),
                    "submit_p99_ms": float(np.percentile(lat, 99)),
                    "healthz_idle_p50_ms": float(np.percentile(idle, 50)),
                    "healthz_p99_ms": float(np.percentile(health, 99)),
                    "healthz_max_ms": float(health.max()),
                    "healthz_p99_over_idle": float(np.percentile(health, 99) / np.percentile(idle, 50)),
                    "runs_per_minute": runs / elapsed * 60,
                }
            )
    if as_json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"platoon serve, {workers} workers, runs of hu2020-platoon-pf for 1 s without plots")
    print(f"/healthz on the idle service: p50 {rows[0]['healthz_idle_p50_ms']:.1f} ms; goal under load: p99 < 200 ms")
    print(
        f"{'clients':>8} {'runs':>6} {'submit p50 [ms]':>16} {'submit p99 [ms]':>16} "
        f"{'healthz p99 [ms]':>17} {'max [ms]':>9} {'p99/idle':>9} {'runs/min':>9}"
    )
    for r in rows:
        print(
            f"{r['clients']:>8} {r['runs']:>6} {r['submit_p50_ms']:>16.1f} {r['submit_p99_ms']:>16.1f} "
            f"{r['healthz_p99_ms']:>17.1f} {r['healthz_max_ms']:>9.1f} {r['healthz_p99_over_idle']:>9.1f} "
            f"{r['runs_per_minute']:>9.0f}"
        )
    return 0
