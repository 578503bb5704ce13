"""Fingerprints of a run folder's figures, and their comparison up to the linear-algebra libraries' noise.

A run's ``metrics.json`` (without wall-clock figures) and a per-column summary
of its ``timeseries.csv`` (first, last, min, max, mean and a weighted mean
that changes with any single sample) stand for the run. Two fingerprints
agree when every number agrees within a relative 1e-6 and an absolute 1e-6
(in the figure's own unit; for a column, 1e-6 times its largest magnitude,
at least one): tight enough that any change of a model, a law or an
integrator shows, loose enough for what different CPUs and numpy, scipy and
LAPACK builds legitimately move. The loosest case measured: the residuals of
``hu2020-fcc-satellites`` (exact sign functions, chattering at 1e-4) came out
1.0e-7 apart on two machines running the same code.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from pathlib import Path

import numpy as np

WALL_CLOCK = {"wall_time_s", "bridge_loop_s", "onboard_loop_s"}
REL, ABS = 1e-6, 1e-6


def fingerprint(folder: Path) -> dict:
    """The figures of one run folder."""
    metrics = json.loads((folder / "metrics.json").read_text())
    with (folder / "timeseries.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    weights = np.sin(1.0 + np.arange(len(body)))
    columns = {}
    for k, name in enumerate(header):
        text = [r[k] for r in body]
        try:
            # A blank cell is a quantity that does not apply to that agent (the leader's spacing error).
            x = np.array([cell if cell else "nan" for cell in text], dtype=float)
        except ValueError:
            columns[name] = {"sha256": hashlib.sha256("\n".join(text).encode()).hexdigest()}
            continue
        finite = np.isfinite(x)
        xs = x[finite] if finite.any() else np.zeros(1)
        columns[name] = {
            "rows": int(x.size),
            "nan": int((~finite).sum()),
            "first": float(x[0]) if x.size else 0.0,
            "last": float(x[-1]) if x.size else 0.0,
            "min": float(xs.min()),
            "max": float(xs.max()),
            "mean": float(xs.mean()),
            "weighted": float(np.mean(np.where(finite, x, 0.0) * weights)) if x.size else 0.0,
        }
    return {"metrics": {k: v for k, v in metrics.items() if k not in WALL_CLOCK}, "timeseries": columns}


def differences(expected, got, path: str = "", scale: float = 1.0) -> list[str]:
    """Where ``got`` departs from ``expected``, as ``path: expected != got`` lines."""
    if isinstance(expected, dict) and isinstance(got, dict):
        out = [f"{path}.{k}: missing" for k in expected.keys() - got.keys()]
        out += [f"{path}.{k}: unexpected" for k in got.keys() - expected.keys()]
        for k in expected.keys() & got.keys():
            sub = scale
            if path == ".timeseries":
                col = expected[k]
                sub = max(1.0, abs(col.get("min", 0.0)), abs(col.get("max", 0.0)))
            out += differences(expected[k], got[k], f"{path}.{k}", sub)
        return out
    if isinstance(expected, list) and isinstance(got, list):
        if len(expected) != len(got):
            return [f"{path}: {len(expected)} items != {len(got)}"]
        return [
            d
            for k, (e, g) in enumerate(zip(expected, got, strict=True))
            for d in differences(e, g, f"{path}.{k}", scale)
        ]
    numbers = (int, float)
    if isinstance(expected, numbers) and isinstance(got, numbers) and not isinstance(expected, bool):
        if math.isclose(expected, got, rel_tol=REL, abs_tol=ABS * scale) or (math.isnan(expected) and math.isnan(got)):
            return []
        return [f"{path}: {expected!r} != {got!r}"]
    return [] if expected == got else [f"{path}: {expected!r} != {got!r}"]
