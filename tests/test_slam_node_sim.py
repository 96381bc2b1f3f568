"""SlamNode against the simulator (CCW lidar with per-ray times, 50 Hz odometry) on the in-process runtime."""

from __future__ import annotations

import numpy as np

from botlab.channels import F24
from botlab.geometry import angle_diff, interpolate_poses
from botlab.msgs.mbot_lcm_msgs import twist2D_t
from botlab.runtime import Node
from botlab.runtime.inprocess import InProcessRuntime
from botlab.sim import node as sim_node
from botlab.sim import world as sim_world
from botlab.slam.node import SlamNode
from botlab.slam.params import SlamParams



class Driver(Node):
    """Forward at 0.15 m/s, turning left and right in turns of 4 s."""

    tick_us = 50_000

    def on_time(self, utime):
        m = twist2D_t()
        m.utime, m.vx, m.wz = utime, 0.15, 0.25 if (utime // 4_000_000) % 2 else -0.1
        self.bus.publish(F24.drive_command, m)


class Recorder(Node):
    def __init__(self, bus):
        super().__init__(bus)
        self.truth, self.slam = [], []

    def subscriptions(self):
        return {F24.true_pose: lambda m: self.truth.append((m.utime, m.x, m.y, m.theta)),
                F24.slam_pose: lambda m: self.slam.append((m.utime, m.x, m.y, m.theta))}


def test_full_slam_follows_the_simulated_robot():
    world = sim_world.load_world("arena")
    rt = InProcessRuntime()
    rt.add(sim_node.SimulatorNode(rt.bus, world, seed=1, direct_drive=True))
    s = world.start
    slam = rt.add(SlamNode(rt.bus, SlamParams(num_particles=300), F24, "full", initial_pose=(s.x, s.y, s.theta)))
    rt.add(Driver(rt.bus))
    rec = rt.add(Recorder(rt.bus))
    while rt.utime < 12_000_000:
        rt.advance_to(rt.utime + 10_000)
    c = slam.counters()
    assert slam.lidar_clockwise is False
    assert c["scans_processed"] >= 0.9 * c["scans_received"] > 50
    assert c["scans_malformed"] == 0 and c["odometry_out_of_order"] == 0
    truth, est = np.array(rec.truth, float), np.array(rec.slam, float)
    g = interpolate_poses(truth[:, 0], truth[:, 1:], est[:, 0])
    err = np.hypot(est[:, 1] - g[:, 0], est[:, 2] - g[:, 1])
    head = np.abs(angle_diff(est[:, 3], g[:, 2]))
    assert np.sqrt(np.mean(err ** 2)) < 0.06 and np.sqrt(np.mean(head ** 2)) < 0.05
    assert slam.core.grid.counts()["occupied"] > 100
