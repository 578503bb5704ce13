"""The Gymnasium environment ``platoon/Platoon-v0`` (:class:`platoon.gym.env.PlatoonEnv`), registered on import."""

from __future__ import annotations

import gymnasium

ENV_ID = "platoon/Platoon-v0"


def register() -> None:
    """Register ``platoon/Platoon-v0`` with Gymnasium, once: a second call (a reload) leaves the first entry."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="platoon.gym.env:PlatoonEnv")


register()
