"""API-key checks, in constant time."""

from __future__ import annotations

import hashlib
import hmac


def key_matches(given: str | None, expected: str | None) -> bool:
    """Whether ``given`` is the configured key (always true when none is configured)."""
    if expected is None:
        return True
    if given is None:
        return False
    return hmac.compare_digest(given.encode(), expected.encode())


def key_id(given: str | None) -> str:
    """A stable, non-reversible id of a key, for per-key limits."""
    return hashlib.sha256((given or "").encode()).hexdigest()[:16]
