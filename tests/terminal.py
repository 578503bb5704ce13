"""``platoon`` on a pseudo-terminal, as a user's shell runs it: what it draws on standard error."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path


def platoon_command() -> list[str]:
    """The installed ``platoon`` script beside this interpreter, else ``python -m platoon``."""
    script = Path(sys.executable).with_name("platoon")
    return [str(script)] if script.exists() else [sys.executable, "-m", "platoon"]


def on_terminal(
    args: list[str], watch: Callable[[str, subprocess.Popen], None] | None = None, timeout_s: float = 280.0
) -> tuple[int, str, str]:
    """Run ``platoon ARGS`` with standard error on a terminal 100 columns wide.

    ``watch(text, proc)`` is called with everything drawn so far each time more comes (to send a signal
    once the run has started, say). Returns the exit code, standard output and what standard error drew.
    """
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*platoon_command(), *args],
        stdout=subprocess.PIPE,
        stderr=slave,
        text=True,
        env={**os.environ, "COLUMNS": "100"},
    )
    os.close(slave)
    text = ""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 1.0)
        if not ready:
            continue
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        text += data.decode(errors="replace")
        if watch is not None:
            watch(text, proc)
    stdout, _ = proc.communicate(timeout=300)
    os.close(master)
    return proc.returncode, stdout, text
