"""Scenarios: validated, data-only descriptions of one run."""

from platoon.scenario.load import apply_overrides, load_scenario, resolve
from platoon.scenario.schema import PlatoonScenario, Scenario

__all__ = ["PlatoonScenario", "Scenario", "apply_overrides", "load_scenario", "resolve"]
