"""Record every built-in's figures into ``tests/data/builtin_figures.json``: ``python -m tests.record_figures``."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from platoon.results import write_run_folder
from platoon.run import run
from platoon.scenario.load import load_scenario
from tests.figures import fingerprint

TARGET = Path(__file__).parent / "data" / "builtin_figures.json"


def main() -> None:
    keys = sorted(json.loads(TARGET.read_text()))
    figures = {}
    for key in keys:
        name, _, backend = key.partition("@")
        with tempfile.TemporaryDirectory() as tmp:
            write_run_folder(run(load_scenario(name, backend=backend or None)), Path(tmp), plots=False)
            figures[key] = fingerprint(Path(tmp))
        print(key)
    TARGET.write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
