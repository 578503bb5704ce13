"""numba for the compiled kernels, with a cache folder that can be written wherever the package is installed.

numba caches compiled code beside the source (``__pycache__``) or, where
that is read-only, in the user's cache folder; where neither can be written
(a system-wide install run by a service account without a home, a read-only
container) it refuses to cache and every process compiles anew (seconds).
Before numba is imported, this module points ``NUMBA_CACHE_DIR`` at a
folder that can be written (the user's cache, else the temporary folder),
unless the environment already names one. Every process that runs a kernel
imports it first, the service's spawned workers included, so each finds the
others' cache.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

CACHE_ENV = "NUMBA_CACHE_DIR"
PACKAGE_DIR = Path(__file__).resolve().parent.parent


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def cache_dir() -> Path | None:
    """The folder numba should cache in, or None where its own choice (beside the source) can be written."""
    if os.environ.get(CACHE_ENV) or os.access(PACKAGE_DIR, os.W_OK):
        return None
    home = Path(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"))
    for folder in (home / "platoon" / "numba", Path(tempfile.gettempdir()) / f"platoon-numba-{os.getuid()}"):
        if _writable(folder):
            return folder
    return None


_folder = cache_dir()
if _folder is not None:
    os.environ[CACHE_ENV] = str(_folder)

from numba import njit  # noqa: E402  (after NUMBA_CACHE_DIR, which numba reads on import)

__all__ = ["njit"]
