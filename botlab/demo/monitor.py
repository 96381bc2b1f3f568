"""The demo's observer: ground truth, SLAM poses, exploration states, for the summary.

It only listens. Errors are measured in the SLAM frame: the demo starts SLAM at the
world's start pose, so ground truth and estimate share a frame by construction.
"""

from __future__ import annotations

import numpy as np

from botlab.channels import F24, ChannelProfile
from botlab.geometry import angle_diff, interpolate_poses
from botlab.runtime.node import Node

STATE_NAMES = {0: "INITIALIZING", 1: "EXPLORING_MAP", 2: "RETURNING_HOME", 3: "COMPLETED_EXPLORATION",
               4: "FAILED_EXPLORATION"}
STATUS_NAMES = {0: "IN_PROGRESS", 1: "COMPLETE", 2: "FAILED"}


class DemoMonitor(Node):
    name = "monitor"

    def __init__(self, bus, profile: ChannelProfile = F24):
        super().__init__(bus)
        self.profile = profile
        self.true_poses: list[tuple[int, float, float, float]] = []
        self.scan_utimes: set[int] = set()
        self.scan_poses: list[tuple[int, float, float, float]] = []  # SLAM_POSE carrying a scan's utime
        self.states: list[tuple[int, int, int]] = []  # (utime, state, status), consecutive duplicates dropped
        self.paths = 0
        self.targets: list[tuple[float, float]] = []  # end point of each new CONTROLLER_PATH

    def subscriptions(self):
        p = self.profile
        return {p.true_pose: self._on_true, p.lidar: self._on_lidar, p.slam_pose: self._on_slam,
                p.exploration_status: self._on_status, p.controller_path: self._on_path}

    def _on_true(self, msg) -> None:
        self.true_poses.append((int(msg.utime), float(msg.x), float(msg.y), float(msg.theta)))

    def _on_lidar(self, msg) -> None:
        self.scan_utimes.add(int(msg.utime))

    def _on_slam(self, msg) -> None:
        if int(msg.utime) in self.scan_utimes:
            self.scan_poses.append((int(msg.utime), float(msg.x), float(msg.y), float(msg.theta)))

    def _on_status(self, msg) -> None:
        entry = (int(msg.utime), int(msg.state), int(msg.status))
        if not self.states or self.states[-1][1:] != entry[1:]:
            self.states.append(entry)

    def _on_path(self, msg) -> None:
        self.paths += 1
        if msg.path_length > 1:
            end = (round(float(msg.path[-1].x), 3), round(float(msg.path[-1].y), 3))
            if not self.targets or self.targets[-1] != end:
                self.targets.append(end)

    @property
    def state(self) -> int | None:
        return self.states[-1][1] if self.states else None

    def state_sequence(self) -> list[str]:
        return [f"{STATE_NAMES.get(s, s)}/{STATUS_NAMES.get(st, st)}" for _, s, st in self.states]

    def truth_array(self) -> np.ndarray:
        return np.asarray(self.true_poses, dtype=np.float64).reshape(-1, 4)

    def slam_errors(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and heading (rad) error of each per-scan SLAM pose against interpolated truth."""
        truth = self.truth_array()
        est = np.asarray(self.scan_poses, dtype=np.float64).reshape(-1, 4)
        if len(truth) < 2 or len(est) == 0:
            return np.zeros(0), np.zeros(0)
        gt = interpolate_poses(truth[:, 0], truth[:, 1:], est[:, 0])
        pos = np.hypot(est[:, 1] - gt[:, 0], est[:, 2] - gt[:, 1])
        head = np.abs(angle_diff(est[:, 3], gt[:, 2]))
        return pos, head
