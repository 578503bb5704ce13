"""Vehicle classes by SUMO's names: each class's default length and physical limits.

Acceleration, comfortable deceleration and the largest (emergency)
deceleration are SUMO's defaults for the class, its ``accel``, ``decel``
and ``emergencyDecel`` ("Vehicle Type Parameter Defaults",
https://sumo.dlr.de/docs/Vehicle_Type_Parameter_Defaults.html; the values
below were read from SUMO 1.28 with ``libsumo.vehicletype``), as are the
lengths, except a passenger car's: 4.0 m, the project's default since its
first release, where SUMO uses 5.0 m. SUMO gives no jerk limit; 10 m/s^3 for
light vehicles and 5 m/s^3 for heavy ones (whose air brakes build pressure
more slowly) are this project's documented choices, well above the 2.5 m/s^3
that ISO 15622 allows an ACC, so that they bound what is physical rather than
what is comfortable.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VehicleClass:
    """Defaults of one class.

    Attributes
    ----------
    length : float
        [m], bumper to bumper.
    max_accel : float
        Largest acceleration [m/s^2] (SUMO's ``accel``).
    comfort_decel : float
        Comfortable deceleration [m/s^2] (SUMO's ``decel``), used where a
        controller slows down on purpose (speed limits ahead).
    max_brake : float
        Largest deceleration [m/s^2] (SUMO's ``emergencyDecel``).
    max_jerk : float
        Largest rate of change of acceleration [m/s^3].
    """

    length: float
    max_accel: float
    comfort_decel: float
    max_brake: float
    max_jerk: float


VEHICLE_CLASSES: dict[str, VehicleClass] = {
    "passenger": VehicleClass(4.0, 2.6, 4.5, 9.0, 10.0),
    "evehicle": VehicleClass(5.0, 2.6, 4.5, 9.0, 10.0),
    "delivery": VehicleClass(6.5, 2.6, 4.5, 9.0, 10.0),
    "emergency": VehicleClass(6.5, 2.6, 4.5, 9.0, 10.0),
    "motorcycle": VehicleClass(2.2, 6.0, 10.0, 10.0, 10.0),
    "truck": VehicleClass(7.1, 1.3, 4.0, 7.0, 5.0),
    "trailer": VehicleClass(16.5, 1.1, 4.0, 7.0, 5.0),
    "bus": VehicleClass(12.0, 1.2, 4.0, 7.0, 5.0),
    "coach": VehicleClass(14.0, 2.0, 4.0, 7.0, 5.0),
}
"""SUMO's road-vehicle classes a platoon member can be, by SUMO's ``vClass`` names."""
