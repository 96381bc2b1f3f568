"""Cube estimates in the map frame from tag observations: centre, face directions, when last seen.

Every side tag of a cube gives its centre (half an edge behind the tag along its
normal). Estimates are smoothed; a sighting far from the estimate means the cube was
moved (pushed away), and the estimate restarts at the new place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from botlab.tag_messages import TagObservation


@dataclass
class TrackedCube:
    tag_id: int
    x: float
    y: float
    z: float              # the seen tag's centre height (m): half an edge on the floor, more on a stack
    yaw: float            # the cube's orientation modulo 90 degrees (a face normal)
    last_seen: int        # utime
    sightings: int = 1
    moves: int = 0        # times it was found far from its estimate

    def face_normals(self) -> list[float]:
        return [math.remainder(self.yaw + k * math.pi / 2, 2 * math.pi) for k in range(4)]


class CubeTracker:
    def __init__(self, cube_size: float, jump: float, smoothing: float = 0.3):
        self.half = cube_size / 2
        self.size = cube_size
        self.jump = jump
        self.smoothing = smoothing
        self.cubes: dict[int, TrackedCube] = {}

    def update(self, utime: int, pose, observations: list[TagObservation]) -> list[int]:
        """Fold one frame's observations (robot frame) in, with the robot at `pose`; returns the ids seen."""
        rx, ry, rt = pose
        c, s = math.cos(rt), math.sin(rt)
        seen = []
        for obs in observations:
            tx, ty = rx + c * obs.x - s * obs.y, ry + s * obs.x + c * obs.y
            normal = rt + obs.normal_yaw
            cx, cy = tx - self.half * math.cos(normal), ty - self.half * math.sin(normal)
            cube = self.cubes.get(obs.tag_id)
            if cube is None:
                self.cubes[obs.tag_id] = TrackedCube(obs.tag_id, cx, cy, obs.z, normal, utime)
            elif math.hypot(cx - cube.x, cy - cube.y) > self.jump or abs(obs.z - cube.z) > self.half:
                cube.x, cube.y, cube.z, cube.yaw = cx, cy, obs.z, normal
                cube.last_seen, cube.moves = utime, cube.moves + 1
                cube.sightings += 1
            else:
                a = self.smoothing
                cube.x += a * (cx - cube.x)
                cube.y += a * (cy - cube.y)
                cube.z += a * (obs.z - cube.z)
                cube.yaw += a * math.remainder(normal - cube.yaw, math.pi / 2)
                cube.last_seen = utime
                cube.sightings += 1
            seen.append(obs.tag_id)
        return seen

    def on_floor(self, tag_id: int) -> bool:
        cube = self.cubes.get(tag_id)
        return cube is not None and cube.z < self.size
