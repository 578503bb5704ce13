"""platoon: cooperative vehicle platoons and distributed formation control on one shared core."""

from platoon.run import run
from platoon.scenario import load_scenario

__all__ = ["load_scenario", "run"]
__version__ = "0.1.0"
