"""A batch folder: what a batch has done, kept so that running it again skips it.

Layout: ``batch.json`` (the plan and the last run's counts), ``tasks/KEY.json``
(one finished simulation's row, written by the batch's own process once the
task has ended, to a temporary name and renamed), ``results.csv`` and
``results.parquet``, ``summary.csv``, ``plots/*.png`` and, with
``--keep-runs``, ``runs/KEY/`` (each task's run folder: a task whose folder is
missing is not done for a batch that keeps them); ``workers.log`` holds
what the local pool's workers printed (SUMO's own warnings). A row is stored
only for a task that reached an outcome; a task whose worker died past its
retries is in the table as ``failed`` but runs again next time.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


class BatchFolder:
    """The files of one batch folder."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.tasks = self.root / "tasks"
        self.runs = self.root / "runs"
        self.plots = self.root / "plots"

    def prepare(self) -> None:
        self.tasks.mkdir(parents=True, exist_ok=True)

    def done(self, keys: set[str]) -> dict[str, dict[str, Any]]:
        """The stored rows of ``keys`` (a row that does not parse is a task to run again)."""
        out = {}
        for key in keys:
            path = self.tasks / f"{key}.json"
            try:
                out[key] = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
        return out

    def store(self, key: str, row: dict[str, Any]) -> None:
        path = self.tasks / f"{key}.json"
        tmp = path.with_name(f".{key}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(row, allow_nan=False), encoding="utf-8")
        tmp.replace(path)

    def run_folder(self, key: str) -> Path:
        return self.runs / key

    def write_json(self, name: str, document: dict[str, Any]) -> Path:
        path = self.root / name
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        tmp.replace(path)
        return path
