"""The ``highway`` backend: the platoon on a highway-env road, among highway-env's IDM/MOBIL traffic."""
