"""Metrics and figures of each application, built on platoon.core.metrics and platoon.core.plots."""
