"""Scenarios: validated, data-only descriptions of one run, one schema per kind (:mod:`platoon.scenario.kinds`)."""
