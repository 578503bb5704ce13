"""Scenarios: validated, data-only descriptions of one run."""

from platoon.scenario.containment import ContainmentScenario
from platoon.scenario.kinds import Scenario
from platoon.scenario.load import apply_overrides, load_scenario, resolve
from platoon.scenario.schema import PlatoonScenario

__all__ = ["ContainmentScenario", "PlatoonScenario", "Scenario", "apply_overrides", "load_scenario", "resolve"]
