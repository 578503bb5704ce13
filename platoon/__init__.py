"""platoon: cooperative vehicle platoons and distributed formation control on one shared core.

Importing the package loads no simulator, web framework or database: the
registries of backends and controllers name their code lazily. Gymnasium is
imported, to register ``platoon/Platoon-v0`` (:mod:`platoon.gym`).
"""

import platoon.gym  # noqa: F401  (registers platoon/Platoon-v0)
from platoon.run import run
from platoon.scenario.limits import Limits
from platoon.scenario.load import load_scenario

__all__ = ["Limits", "load_scenario", "run"]
__version__ = "0.1.0"
