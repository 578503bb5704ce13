"""The highway-env side of a run: the road, the members' vehicles, the background traffic, the picture.

Only this module (and :mod:`platoon.backends.highway.simulate`, through it)
imports highway-env and pygame; it sets what pygame needs to draw offscreen
before importing it, so that a run needs no display.
"""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # surfaces only: no window, no display server
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np
import pygame
from highway_env.road.graphics import RoadGraphics, WorldSurface
from highway_env.road.lane import CircularLane, LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle

from platoon.backends.highway.options import LANE_WIDTH, HighwayOptions

MEMBER_COLOR = (50, 200, 0)  # highway-env's ego green
LEADER_COLOR = (200, 0, 150)
RADAR_MARGIN = 1.0  # [m] beyond a lane's half width a vehicle still counts as in it (highway-env's own margin)


class Route:
    """The road's lanes laid end to end, in route coordinates: metres along each lane's centre line from its start.

    A straight segment ``a -> b`` of the whole ``length`` [m], or of its first
    half followed by an arc ``b -> c`` of ``curve_radius`` (a left bend) for
    the second. highway-env numbers lanes from the left; the scenario's lane 0
    is the rightmost, as on SUMO.
    """

    def __init__(self, hw: HighwayOptions, length: float) -> None:
        self.lanes, self.length = hw.lanes, length
        self.straight = length if hw.curve_radius is None else length / 2
        self.radius = hw.curve_radius
        self.network = RoadNetwork()
        for j in range(self.lanes):
            lines = [
                LineType.CONTINUOUS_LINE if j == 0 else LineType.STRIPED,
                LineType.CONTINUOUS_LINE if j == self.lanes - 1 else LineType.NONE,
            ]
            y = j * LANE_WIDTH
            self.network.add_lane("a", "b", StraightLane([0.0, y], [self.straight, y], line_types=lines))
            if self.radius is not None:
                sweep = (length - self.straight) / self.radius  # [rad] of the centre lane of radius R
                # highway-env draws a CONTINUOUS_LINE as one straight segment, a CONTINUOUS one along the lane.
                bends = [LineType.CONTINUOUS if t == LineType.CONTINUOUS_LINE else t for t in lines]
                arc = CircularLane(
                    [self.straight, -self.radius],
                    self.radius + y,
                    np.pi / 2,
                    np.pi / 2 - sweep,
                    False,
                    line_types=bends,
                )
                self.network.add_lane("b", "c", arc)

    def hw_lane(self, lane: int) -> int:
        """highway-env's index of the scenario's lane ``lane``."""
        return self.lanes - 1 - lane

    def end(self, hw_lane: int) -> float:
        """Where lane ``hw_lane`` ends [m] along the route."""
        if self.radius is None:
            return self.length
        return self.straight + self.network.get_lane(("b", "c", hw_lane)).length

    def locate(self, hw_lane: int, s: float):
        """``(lane index, lane, local s)`` of route position ``s`` [m] on lane ``hw_lane``."""
        index = ("a", "b", hw_lane) if self.radius is None or s < self.straight else ("b", "c", hw_lane)
        local = s if index[0] == "a" else s - self.straight
        return index, self.network.get_lane(index), local

    def along(self, vehicle: Vehicle, hw_lane: int) -> tuple[float, float]:
        """``(route s, lateral offset)`` [m] of a vehicle's centre measured on lane ``hw_lane``."""
        index = ("a", "b", hw_lane)
        s, r = self.network.get_lane(index).local_coordinates(vehicle.position)
        if self.radius is not None and s > self.straight:
            s, r = self.network.get_lane(("b", "c", hw_lane)).local_coordinates(vehicle.position)
            s += self.straight
        return s, r


class Member(ControlledVehicle):
    """A platoon member: its longitudinal motion is the platoon's model, its lane keeping highway-env's.

    Each step highway-env's bicycle model moves it with the steering of
    :meth:`ControlledVehicle.steering_control` towards its lane's centre;
    then its place along the lane is set to the model's (:attr:`target_s`,
    :attr:`target_v`), keeping the lateral offset and heading the steering gave.
    """

    def __init__(self, road: Road, route: Route, hw_lane: int, length: float, s_center: float, speed: float):
        self.lanes_of, self.hw_lane = route, hw_lane  # not "route": ControlledVehicle plans one of its own
        index, lane, local = route.locate(hw_lane, s_center)
        super().__init__(road, lane.position(local, 0.0), lane.heading_at(local), speed, index)
        self.LENGTH = length
        self.diagonal = float(np.hypot(length, self.WIDTH))
        self.lane_index, self.lane = index, lane
        self.target_s, self.target_v = s_center, speed
        self.color = MEMBER_COLOR

    def on_state_update(self) -> None:
        # The lane is the model's (members keep theirs), not highway-env's search over every lane.
        return

    def act(self, action=None) -> None:
        steering = np.clip(self.steering_control(self.lane_index), -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
        self.action = {"steering": float(steering), "acceleration": 0.0}

    def step(self, dt: float) -> None:
        Vehicle.step(self, dt)
        _, r = self.lane.local_coordinates(self.position)
        self.lane_index, self.lane, local = self.lanes_of.locate(self.hw_lane, self.target_s)
        self.target_lane_index = self.lane_index
        self.position = self.lane.position(local, r)
        self.speed = self.target_v


class PlatoonRoad(Road):
    """highway-env's road, its pairwise collision check kept for the pairs with a background vehicle.

    Two members cannot touch without their model gap reaching zero, which the
    run's safety check sees at every record time; checking every member pair
    here would cost O(n^2) Python calls a step.
    """

    background: list[Vehicle]

    def step(self, dt: float) -> None:
        for vehicle in self.vehicles:
            vehicle.step(dt)
        for i, other in enumerate(self.background):
            for vehicle in [*self.members, *self.background[i + 1 :]]:
                other.handle_collisions(vehicle, dt)


def build_road(route: Route, seed: int) -> PlatoonRoad:
    """An empty highway-env road on ``route``'s network, its own random draws seeded."""
    road = PlatoonRoad(route.network, np_random=np.random.RandomState(seed))
    road.members, road.background = [], []
    return road


def add_background(road: PlatoonRoad, route: Route, hw_lane: int, s_center: float, speed: float, target: float):
    """An IDM/MOBIL vehicle on lane ``hw_lane`` at route position ``s_center`` [m], ``speed`` [m/s], aiming at
    ``target`` [m/s]."""
    index, lane, local = route.locate(hw_lane, s_center)
    car = IDMVehicle(road, lane.position(local, 0.0), lane.heading_at(local), speed, index, target)
    road.vehicles.append(car)
    road.background.append(car)
    return car


class Camera:
    """highway-env's renderer on an offscreen surface: the road and every vehicle, centred on a point."""

    def __init__(self, size: tuple[int, int], scaling: float) -> None:
        pygame.font.init()
        self.surface = WorldSurface(size, 0, pygame.Surface(size))
        self.surface.scaling = scaling
        self.font = pygame.font.Font(None, 18)

    def frame(self, road: Road, centre: np.ndarray, label: str) -> np.ndarray:
        """An RGB picture, (H, W, 3) uint8, with ``label`` in its corner."""
        surface = self.surface
        surface.move_display_window_to(centre)
        RoadGraphics.display(road, surface)
        RoadGraphics.display_traffic(road, surface, offscreen=True)
        surface.blit(self.font.render(label, True, (0, 0, 0)), (4, 4))
        return np.ascontiguousarray(np.moveaxis(pygame.surfarray.array3d(surface), 0, 1))
