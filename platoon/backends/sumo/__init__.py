"""The ``sumo`` backend: options, networks, the world (the one module owning SUMO), the bridge, the run loop."""
