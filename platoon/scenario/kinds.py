"""Every scenario kind the package knows, told apart by the ``kind`` field."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Discriminator, Tag, TypeAdapter

from platoon.scenario.containment import ContainmentScenario
from platoon.scenario.schema import PlatoonScenario
from platoon.scenario.swarm import SwarmScenario
from platoon.scenario.tracking import TrackingScenario


def _kind(value: Any) -> str:
    kind = value.get("kind", "platoon") if isinstance(value, dict) else getattr(value, "kind", "platoon")
    return kind if kind in KINDS else "platoon"


KINDS = {
    "platoon": PlatoonScenario,
    "containment": ContainmentScenario,
    "tracking": TrackingScenario,
    "swarm": SwarmScenario,
}

Scenario = Annotated[
    Annotated[PlatoonScenario, Tag("platoon")]
    | Annotated[ContainmentScenario, Tag("containment")]
    | Annotated[TrackingScenario, Tag("tracking")]
    | Annotated[SwarmScenario, Tag("swarm")],
    Discriminator(_kind),
]
"""A scenario of any kind; a missing ``kind`` means a platoon (Chapter 6)."""

SCENARIO = TypeAdapter(Scenario)
SCENARIO_TYPES = tuple(KINDS.values())
