"""The simulator's ground-truth tag sensor: MBOT_APRILTAG_ARRAY from the true cube poses, not vision.

It stands in for a camera plus a tag detector where no image is rendered: each frame
it reports the tags (botlab.sim.cubes tag placements) that a camera on the robot's
mount could detect: in the field of view, facing the camera within `max_view_angle`,
between `min_range` and `max_range`, at least `min_pixels` wide in the image, and not
hidden by a wall or another cube. Reported poses get noise that grows with distance
and with the viewing angle, and a detection is dropped now and then, like a real
detector's. The poses are in the camera frame, as the vision node publishes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from botlab.runtime.node import Node
from botlab.vision.camera_model import CameraModel, report_camera
from botlab.vision.messages import apriltag_array_msg
from botlab.vision.mount import CameraMount


@dataclass(frozen=True)
class TagSensorParams:
    rate_hz: float = 10.0             # detections per second (a Pi camera + detector)
    min_range: float = 0.10           # m
    max_range: float = 1.6            # m
    min_pixels: float = 14.0          # a tag narrower than this in the image is not decoded
    max_view_angle: float = math.radians(65.0)   # between the tag's normal and the line to the camera
    edge_margin: float = 0.9          # fraction of the half field of view a tag centre must be within
    position_noise: float = 0.002     # m, plus ...
    position_noise_per_m2: float = 0.006   # m per m^2 of distance
    normal_noise: float = math.radians(2.0)   # rad, plus as much again at the largest view angle
    dropout: float = 0.05             # probability of missing a visible tag in a frame
    mount: CameraMount = field(default_factory=CameraMount)      # botlab.vision's MBot default
    camera: CameraModel = field(default_factory=report_camera)   # field of view and pixel size: the report's K


class GroundTruthTagSensor:
    """`observe(pose)`: the detections (id, position, rotation) a camera at the robot's pose would make."""

    def __init__(self, world, cubes, params: TagSensorParams | None = None, rng: np.random.Generator | None = None):
        self.world = world
        self.cubes = cubes
        self.params = params or TagSensorParams()
        self.rng = rng or np.random.default_rng(0)
        self.frames = 0
        self.reported = 0

    def observe(self, pose) -> list[tuple[int, np.ndarray]]:
        """(tag id, 4x4 camera-from-tag pose) of every tag detected from the robot at `pose` (x, y, theta)."""
        p, cam_model = self.params, self.params.camera
        rx, ry, rt = float(pose[0]), float(pose[1]), float(pose[2])
        c, s = math.cos(rt), math.sin(rt)
        r_wr = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        robot_from_camera = p.mount.robot_from_camera()
        r_wc = r_wr @ robot_from_camera[:3, :3]
        cam = np.array([rx, ry, 0.0]) + r_wr @ robot_from_camera[:3, 3]
        tan_h = cam_model.width / 2 / cam_model.fx * p.edge_margin
        tan_v = cam_model.height / 2 / cam_model.fy * p.edge_margin
        self.frames += 1
        out = []
        placements = self.cubes.tag_placements()
        for tag in placements:
            centre = np.array([tag.x, tag.y, tag.z])
            rel_w = centre - cam
            dist = float(np.linalg.norm(rel_w))
            if not p.min_range <= dist <= p.max_range:
                continue
            rel_c = r_wc.T @ rel_w
            if rel_c[2] <= 0 or abs(rel_c[0] / rel_c[2]) > tan_h or abs(rel_c[1] / rel_c[2]) > tan_v:
                continue
            normal_w = np.array([math.cos(tag.yaw), math.sin(tag.yaw), 0.0])
            view = math.acos(max(-1.0, min(1.0, float(-rel_w @ normal_w) / dist)))
            if view > p.max_view_angle:
                continue
            if cam_model.fx * tag.size * math.cos(view) / rel_c[2] < p.min_pixels:
                continue
            if self._hidden(cam, centre, dist, tag.tag_id):
                continue
            if self.rng.random() < p.dropout:
                continue
            out.append(self._noisy(tag, rel_c, dist, view, r_wc))
        self.reported += len(out)
        return out

    def _hidden(self, cam: np.ndarray, centre: np.ndarray, dist: float, tag_id: int) -> bool:
        dx, dy = centre[0] - cam[0], centre[1] - cam[1]
        flat = math.hypot(dx, dy)
        if flat > 1e-6:
            wall = float(self.world.raycast(cam[0], cam[1], np.array([math.atan2(dy, dx)]), flat + 0.01)[0])
            if wall < flat - 1e-3:
                return True
        half = self.cubes.params.size / 2
        for cube in self.cubes.ground_truth():
            if cube.tag_id == tag_id:
                continue
            # the other cube's closest approach to the sight line, in the plane, and the line's height there
            t = ((cube.x - cam[0]) * dx + (cube.y - cam[1]) * dy) / max(flat * flat, 1e-12)
            if not 0.0 < t < 1.0:
                continue
            gap = math.hypot(cam[0] + t * dx - cube.x, cam[1] + t * dy - cube.y)
            line_z = cam[2] + t * (centre[2] - cam[2])
            if gap < half and cube.z <= line_z <= cube.z + 2 * half:
                return True
        return False

    def _noisy(self, tag, rel_c: np.ndarray, dist: float, view: float, r_wc: np.ndarray):
        p = self.params
        sigma = p.position_noise + p.position_noise_per_m2 * dist * dist
        position = rel_c + self.rng.normal(0.0, sigma, 3)
        yaw = tag.yaw + self.rng.normal(0.0, p.normal_noise * (1.0 + view / p.max_view_angle))
        z_t = np.array([math.cos(yaw), math.sin(yaw), 0.0])      # out of the face
        y_t = np.array([0.0, 0.0, 1.0])                           # up
        x_t = np.cross(y_t, z_t)
        r_wt = np.stack([x_t, y_t, z_t], axis=1)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = r_wc.T @ r_wt, position
        return tag.tag_id, T


class TagSensorNode(Node):
    """Publishes the ground-truth tag sensor's frames on MBOT_APRILTAG_ARRAY at its rate, stamped with sim time."""

    name = "tag_sensor"

    def __init__(self, bus, sim, sensor: GroundTruthTagSensor, channel: str):
        super().__init__(bus)
        self.sim = sim
        self.sensor = sensor
        self.channel = channel
        self.tick_us = int(round(1e6 / sensor.params.rate_hz))
        self.published = 0

    def on_time(self, utime: int) -> None:
        now = self.sim.board.utime
        self.bus.publish(self.channel, apriltag_array_msg(now, self.sensor.observe(self.sim.physics.pose)))
        self.published += 1
