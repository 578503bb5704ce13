"""The one module that owns SUMO: start, step, read, command, close.

libsumo runs SUMO inside this process (one simulation per process). Ids
stay strings at this boundary; reads are batched per call over the vehicles
asked for, one libsumo call per vehicle and quantity, with
no Python work per vehicle beyond that call. Who left the simulation comes
from SUMO's own lists of the last step, never from comparing every id.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import importlib
import itertools
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType, SimpleNamespace

import numpy as np
import sumo

from platoon.errors import SimulatorError

# libsumo's Python methods that only pass their arguments on to the compiled call of the same name;
# the bridge calls those directly, one Python frame less per member and call (0.72 to 0.51 ms for a
# thousand odometer reads and speed commands here). ``getLeader`` post-processes its answer: not one.
DIRECT_VEHICLE_CALLS = (
    "getDistance",
    "setSpeed",
    "getSpeed",
    "getAcceleration",
    "getCO2Emission",
    "getFuelConsumption",
)
SPEED_MODE_UNCHECKED = 0  # every bit clear: no safe-speed, acceleration, deceleration or right-of-way checks
LANE_CHANGE_MODE_NONE = 0  # no lane changes of any kind


def sumo_binary() -> str:
    """The ``sumo`` executable of the eclipse-sumo wheel."""
    return str(Path(sumo.SUMO_HOME) / "bin" / "sumo")


def netconvert_binary() -> Path:
    """``netconvert`` of the eclipse-sumo wheel."""
    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


@functools.cache
def emission_class_problem(name: str) -> str | None:
    """SUMO's complaint about an emission class name, or None when SUMO knows it (asked once per name)."""
    from platoon.backends.sumo.networks import network  # the built-in highway: any network will do

    with tempfile.TemporaryDirectory(prefix="platoon-emission-") as tmp:
        routes = Path(tmp) / "probe.rou.xml"
        root = ET.Element("routes")
        ET.SubElement(root, "vType", id="probe", emissionClass=name)
        ET.ElementTree(root).write(routes)
        cmd = [sumo_binary(), "-n", str(network("highway").net_file), "-r", str(routes), "--end", "0"]
        proc = subprocess.run([*cmd, "--no-step-log", "true"], capture_output=True, text=True, check=False, timeout=60)
    if proc.returncode == 0:
        return None
    said = [ln.removeprefix("Error: ") for ln in proc.stderr.splitlines() if ln.startswith("Error")]
    return said[0] if said else f"SUMO does not take emission class {name!r}"


class SumoWorld:
    """A running SUMO simulation.

    Parameters
    ----------
    api
        The ``libsumo`` module.
    error_log
        File SUMO writes its errors to, quoted in :class:`SimulatorError`.

    Attributes
    ----------
    calls
        The per-vehicle calls of :data:`DIRECT_VEHICLE_CALLS`, compiled where libsumo has them.
    """

    def __init__(self, api: ModuleType, error_log: Path) -> None:
        self.api = api
        self.error_log = error_log
        self.calls = _vehicle_calls(api)
        self._errors = tuple(
            e for e in (getattr(api, "TraCIException", None), getattr(api, "FatalTraCIError", None)) if e
        )

    @classmethod
    def start(
        cls,
        *,
        net_file: Path,
        route_files: Sequence[Path],
        step_length: float,
        seed: int,
        work_dir: Path,
        fcd_file: Path | None = None,
        warnings: bool = True,
    ) -> SumoWorld:
        """Start SUMO headless on a network with route files.

        Teleporting is off (a stuck member must be seen, not moved), collisions
        are reported and left in place, and SUMO's errors go to a log file in
        ``work_dir``; ``warnings=False`` drops SUMO's warnings, from that log and
        from stderr alike.
        """
        module = importlib.import_module("libsumo")  # SUMO in this process; imported only when a run starts
        error_log = work_dir / "sumo-errors.log"
        args = [
            sumo_binary(),
            "-n",
            str(net_file),
            "-r",
            ",".join(str(r) for r in route_files),
            "--step-length",
            f"{step_length:.12g}",
            "--seed",
            str(seed),
            "--begin",
            "0",
            "--time-to-teleport",
            "-1",
            "--collision.action",
            "warn",
            "--collision.check-junctions",
            "true",
            "--no-step-log",
            "true",
            "--error-log",
            str(error_log),
            # Euler position updates (SUMO's default): x += v dt with the commanded v, which lets the
            # bridge place a member exactly. Setting an action step length switches to a ballistic
            # update and breaks that.
            "--step-method.ballistic",
            "false",
        ]
        if fcd_file is not None:
            args += ["--fcd-output", str(fcd_file)]
        if not warnings:
            args += ["--no-warnings", "true"]
        world = cls(module, error_log)
        # While loading, SUMO reports to the process's stderr rather than to --error-log:
        # catch file descriptor 2 so that its words reach the error message.
        captured = work_dir / "sumo-start.log"
        with captured.open("w+b") as sink:
            saved = os.dup(2)
            os.dup2(sink.fileno(), 2)
            try:
                # Nothing SUMO prints may reach stdout, which carries --json output.
                with contextlib.redirect_stdout(sys.stderr):
                    module.start(args)
            except world._errors as exc:
                os.dup2(saved, 2)
                sink.seek(0)
                said = " ".join(sink.read().decode(errors="replace").split())
                detail = "; ".join(x for x in (str(exc).strip(), said, world.sumo_said()) if x and x != "Process Error")
                raise SimulatorError(f"SUMO could not start: {detail or 'no message from SUMO'}") from None
            finally:
                os.dup2(saved, 2)
                os.close(saved)
        return world

    def sumo_said(self) -> str:
        """The last lines SUMO wrote to its error log."""
        try:
            lines = [ln for ln in self.error_log.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            return ""
        return " | ".join(lines[-5:])

    @property
    def time(self) -> float:
        """SUMO's clock [s]."""
        return float(self.api.simulation.getTime())

    def step(self) -> None:
        """Advance SUMO by one step; SUMO's failure as a :class:`SimulatorError`, with what SUMO logged."""
        t = self.time
        try:
            self.api.simulationStep()
        except self._errors as exc:
            detail = "; ".join(s for s in (str(exc).strip(), self.sumo_said()) if s and s != "Process Error")
            raise SimulatorError(f"SUMO failed at t = {t:.6g} s: {detail or 'no message from SUMO'}") from None

    def present(self) -> set[str]:
        """Ids of the vehicles in the simulation now."""
        return set(self.api.vehicle.getIDList())

    def left(self) -> list[str]:
        """Vehicles that left the road during the last step: arrived (route end, or removed) or teleporting.

        A vehicle SUMO starts to teleport is off the road as much as one that
        arrived, so both are listed. One removed between two steps (by another
        client of the simulation) is not: reading it raises :attr:`errors`, and
        :meth:`missing` names it.
        """
        sim = self.api.simulation
        return [*sim.getArrivedIDList(), *sim.getStartingTeleportIDList()]

    def missing(self, ids: Sequence[str]) -> list[str]:
        """Those of ``ids`` that are not in the simulation now, in their order (one id-list read)."""
        present = self.present()
        return [v for v in ids if v not in present]

    @property
    def errors(self) -> tuple[type[Exception], ...]:
        """The exceptions the API raises, for a vehicle it does not know among them."""
        return self._errors

    def configure_members(self, ids: Sequence[str]) -> None:
        """Hand the members to the bridge: no SUMO safety checks, no lane changes."""
        v = self.api.vehicle
        for vid in ids:
            v.setSpeedMode(vid, SPEED_MODE_UNCHECKED)
        self.hold_lanes(ids)

    def hold_lanes(self, ids: Sequence[str]) -> None:
        """Keep the vehicles ``ids`` in their lanes: no lane changes of any kind (their speed stays SUMO's)."""
        v = self.api.vehicle
        for vid in ids:
            v.setLaneChangeMode(vid, LANE_CHANGE_MODE_NONE)

    def odometers(self, ids: Sequence[str]) -> np.ndarray:
        """Distance driven since departure [m]."""
        return np.fromiter(map(self.calls.getDistance, ids), float, len(ids))

    def speeds(self, ids: Sequence[str]) -> np.ndarray:
        """Speeds [m/s]."""
        return np.fromiter(map(self.calls.getSpeed, ids), float, len(ids))

    def accelerations(self, ids: Sequence[str]) -> np.ndarray:
        """Accelerations over the last step [m/s^2], as SUMO's models produced them."""
        return np.fromiter(map(self.calls.getAcceleration, ids), float, len(ids))

    def speed(self, vid: str) -> float:
        """One vehicle's speed [m/s] (a non-member seen by a member's radar)."""
        return float(self.api.vehicle.getSpeed(vid))

    def leaders(self, ids: Sequence[str], lookahead: float) -> tuple[np.ndarray, np.ndarray]:
        """Bumper-to-bumper gap [m] to the vehicle ahead in the lane within ``lookahead`` [m], and its id.

        Returns
        -------
        gaps : (len(ids),) ndarray
            The gaps [m]; NaN where nothing is ahead.
        ahead : (len(ids),) ndarray of object
            The ids of the vehicles ahead; ``""`` where nothing is.
        """
        # libsumo answers ("", -1) when nothing is ahead, the socket client None.
        hits = [h or ("", -1.0) for h in map(self.api.vehicle.getLeader, ids, itertools.repeat(lookahead))]
        ahead = np.empty(len(hits), dtype=object)
        ahead[:] = [h[0] for h in hits]
        gaps = np.fromiter((h[1] for h in hits), float, len(hits))
        gaps[ahead == ""] = np.nan
        return gaps, ahead

    def set_speeds(self, ids: Sequence[str], speeds: np.ndarray) -> None:
        """Command each member's speed for the next step [m/s]."""
        # Consumed by a zero-length deque: the calls run in C, with no Python frame per member.
        collections.deque(map(self.calls.setSpeed, ids, speeds.tolist()), maxlen=0)

    def colliding(self) -> list[str]:
        """Vehicles SUMO reports in a collision during the last step."""
        return list(self.api.simulation.getCollidingVehiclesIDList())

    def emergency_braking(self) -> list[str]:
        """Vehicles SUMO reports braking harder than their decel during the last step."""
        return list(self.api.simulation.getEmergencyStoppingVehiclesIDList())

    def teleporting(self) -> list[str]:
        """Vehicles SUMO started to teleport during the last step."""
        return list(self.api.simulation.getStartingTeleportIDList())

    def emission_rates(self, ids: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """SUMO's CO2 [mg/s] and fuel [mg/s] of each vehicle in the last step."""
        co2 = np.fromiter(map(self.calls.getCO2Emission, ids), float, len(ids))
        fuel = np.fromiter(map(self.calls.getFuelConsumption, ids), float, len(ids))
        return co2, fuel

    def close(self) -> None:
        """Stop SUMO; safe to call twice."""
        with contextlib.suppress(Exception):
            self.api.close()


def _vehicle_calls(api: ModuleType) -> SimpleNamespace:
    """:data:`DIRECT_VEHICLE_CALLS` as the compiled functions where ``api`` is libsumo, else its methods."""
    compiled = getattr(api, "_libsumo", None)
    return SimpleNamespace(
        **{
            name: getattr(compiled, f"vehicle_{name}", None) or getattr(api.vehicle, name)
            for name in DIRECT_VEHICLE_CALLS
        }
    )


def scratch_dir() -> tempfile.TemporaryDirectory:
    """A temporary folder for the generated route file and SUMO's logs."""
    return tempfile.TemporaryDirectory(prefix="platoon-sumo-")
