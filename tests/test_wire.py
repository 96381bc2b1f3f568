"""The wire layer: fingerprint per channel, value checks, the time window, rate limits, and its hook in the runtimes."""

from __future__ import annotations

import math

import pytest

from botlab.msgs.mbot_lcm_msgs import (
    lidar_t,
    mbot_motor_pwm_t,
    mbot_slam_reset_t,
    occupancy_grid_t,
    path2D_t,
    pose2D_t,
    twist2D_t,
)
from botlab.runtime.inprocess import InProcessRuntime
from botlab.runtime.node import Node
from botlab.runtime.process import MessageClock, wire_guard
from botlab.wire import FUTURE, PAST, UNANCHORED, TimeWindow, WireGuard, WireParams, problem


def _pose(utime=1, x=0.0, y=0.0, theta=0.0) -> pose2D_t:
    m = pose2D_t()
    m.utime, m.x, m.y, m.theta = utime, x, y, theta
    return m


def _lidar(n=3, utime=1) -> lidar_t:
    m = lidar_t()
    m.utime, m.num_ranges = utime, n
    m.ranges, m.thetas, m.times, m.intensities = [1.0] * n, [0.1 * i for i in range(n)], [utime] * n, [0.0] * n
    return m


@pytest.mark.parametrize("msg, ok", [
    (_pose(), True),
    (_pose(x=math.nan), False),
    (_pose(theta=math.inf), False),
    (_pose(x=1e7), False),
    (_lidar(), True),
    (_lidar(0), True),
])
def test_generic_and_pose_checks(msg, ok):
    assert (problem(msg, WireParams()) is None) is ok


def test_type_specific_ranges():
    p = WireParams()
    scan = _lidar()
    scan.ranges[1] = -1.0
    assert "negative" in problem(scan, p)
    pwm = mbot_motor_pwm_t()
    pwm.pwm = [1.5, 0.0, 0.0]
    assert problem(pwm, p)
    cmd = twist2D_t()
    cmd.vx = 50.0
    assert problem(cmd, p)
    grid = occupancy_grid_t()
    grid.width, grid.height, grid.num_cells, grid.cells, grid.meters_per_cell = 3, 3, 9, [0] * 9, 0.0
    assert "meters_per_cell" in problem(grid, p)
    path = path2D_t()
    path.path = [_pose(x=math.nan)]
    path.path_length = 1
    assert problem(path, p)
    reset = mbot_slam_reset_t()
    reset.slam_map_location = "x" * 10_000
    assert "string" in problem(reset, p)


def _guard(now=10_000_000):
    clock = {"now": now}
    seen = []
    g = WireGuard(WireParams(), window=TimeWindow(WireParams(), lambda: clock["now"]), rate_clock=lambda: clock["now"],
                  on_accept=seen.append)
    return g, clock, seen


def test_wrong_type_on_a_channel_is_dropped_by_fingerprint():
    g, _, _ = _guard()
    assert g.admit("MBOT_VEL_CMD", _pose(10_000_000).encode()) is None  # a valid pose on the drive channel
    assert g.admit("LIDAR", _pose(10_000_000).encode()) is None
    assert g.drops[("MBOT_VEL_CMD", "wrong-type")] == 1 and g.drops[("LIDAR", "wrong-type")] == 1
    assert g.admit("SLAM_POSE", _pose(10_000_000).encode()) is not None
    assert g.admit("MY_OWN_POSE", _lidar(utime=10_000_000).encode()) is not None  # a channel with no role: any type


def test_garbage_and_truncated_events_are_counted_as_undecodable():
    g, _, _ = _guard()
    data = _lidar(utime=10_000_000).encode()
    assert g.admit("LIDAR", data[:20]) is None
    assert g.admit("LIDAR", b"\x00" * 5) is None
    assert g.drops[("LIDAR", "undecodable")] == 2


def test_far_future_and_past_are_dropped_and_never_move_the_clock():
    g, clock, seen = _guard()
    assert g.admit("MBOT_ODOMETRY", _pose(10_000_000 + 10**12).encode()) is None
    assert g.admit("MBOT_ODOMETRY", _pose(10_000_000 - 10**12).encode()) is None
    assert g.admit("MBOT_ODOMETRY", _pose(-5).encode()) is None
    assert g.drops[("MBOT_ODOMETRY", FUTURE)] == 1 and g.drops[("MBOT_ODOMETRY", PAST)] == 2
    assert seen == []
    assert g.admit("MBOT_ODOMETRY", _pose(10_100_000).encode()) is not None and seen == [10_100_000]
    assert "MBOT_ODOMETRY future 1" in g.summary()


def test_rate_limit_per_channel():
    g, clock, _ = _guard()
    accepted = sum(g.admit("LIDAR", _lidar(utime=10_000_000 + i).encode()) is not None for i in range(500))
    assert accepted == int(WireParams().lidar_hz)  # one second's burst, then nothing until time passes
    assert g.drops[("LIDAR", "rate")] == 500 - accepted
    clock["now"] += 1_000_000
    assert g.admit("LIDAR", _lidar(utime=11_000_000).encode()) is not None
    odo = sum(g.admit("MBOT_ODOMETRY", _pose(10_000_000 + i).encode()) is not None for i in range(500))
    assert odo == 500  # other channels have their own budget


def test_a_process_node_anchors_only_on_agreeing_stamps_and_follows_a_restarted_clock():
    wall = {"s": 100.0}
    clock = MessageClock(wall=lambda: int(wall["s"] * 1e6))
    node = Node(None)
    params = WireParams()
    g = wire_guard(node, clock, params)
    g.window._wall = lambda: wall["s"]
    sim0 = 5_000_000_000
    g.window._wall_utime = lambda: sim0 - 600_000_000 + int(wall["s"] * 1e6)  # a simulator minutes ahead
    # the very first message is from the far future: it must not become the clock
    assert g.admit("SLAM_POSE", _pose(sim0 + 10**12).encode()) is None
    assert g.drops[("SLAM_POSE", UNANCHORED)] == 1
    tries = 0
    while True:
        tries += 1
        wall["s"] += 0.02
        u = sim0 + 20_000 * tries
        if g.admit("SLAM_POSE", _pose(u).encode()) is not None:
            break
        assert tries < 10
    assert tries >= params.anchor_messages  # nothing was trusted before enough stamps agreed
    assert g.window.anchored and abs(clock.now() - u) < 100_000
    # one far-future message later is dropped, the clock stays
    before = clock.now()
    assert g.admit("SLAM_POSE", _pose(before + 10**12).encode()) is None
    assert clock.now() - before < 1_000_000
    # the simulator restarted at another clock: no in-window message for reanchor_after_s, then it is followed
    new0 = sim0 - 600_000_000
    t = new0
    for _ in range(int(params.reanchor_after_s / 0.02) + params.anchor_messages + 2):
        wall["s"] += 0.02
        t += 20_000
        g.admit("SLAM_POSE", _pose(t).encode())
    assert g.window.reanchors == 1 and abs(clock.now() - t) < 100_000


def test_a_stamp_near_the_hosts_own_clock_is_trusted_at_once():
    clock = MessageClock()
    g = wire_guard(Node(None), clock, WireParams())
    now = clock.now()
    assert g.admit("SLAM_POSE", _pose(now + 10**12).encode()) is None  # still never the far future
    assert g.admit("SLAM_POSE", _pose(now + 1000).encode()) is not None and g.window.anchored


def test_a_flood_beside_live_traffic_never_reanchors():
    wall = {"s": 0.0}
    clock = MessageClock(wall=lambda: int(wall["s"] * 1e6))
    g = wire_guard(Node(None), clock, WireParams())
    g.window._wall = lambda: wall["s"]
    g.window._wall_utime = lambda: 1_000_000_000 + int(wall["s"] * 1e6)
    t = 1_000_000_000
    for i in range(400):
        wall["s"] += 0.005
        if i % 4 == 0:
            t += 20_000
            g.admit("MBOT_ODOMETRY", _pose(t).encode())  # live, 50 Hz
        else:
            g.admit("MBOT_ODOMETRY", _pose(t + 10**12 + i).encode())  # the flood, agreeing with itself
    assert g.window.reanchors == 0 and abs(clock.now() - t) < 100_000


def _window(follow_restarts=True):
    wall = {"s": 0.0}
    now = {"u": 1_000_000_000}
    w = TimeWindow(WireParams(), lambda: now["u"], wall=lambda: wall["s"], wall_utime=lambda: now["u"],
                   follow_restarts=follow_restarts)
    assert w.check(now["u"]) == "ok"
    return w, wall, now


def test_a_burst_after_the_node_was_busy_for_seconds_is_no_restarted_clock():
    """A node stalled 5 wall seconds (a slow step on a loaded machine), then a burst from the far future arrives over
    0.3 s: that is no source that restarted with another clock, and must never become the clock."""
    w, wall, now = _window()
    wall["s"] += 5.0
    for i in range(30):
        wall["s"] += 0.01
        assert w.check(now["u"] + 10**12 + i) == FUTURE
    assert w.reanchors == 0


def test_a_clock_that_is_the_authority_never_follows_another():
    """In one process (and in the simulator) the node's clock is the authority: even a source that agrees with
    itself for 10 s while nothing in-window arrives is dropped."""
    w, wall, now = _window(follow_restarts=False)
    for i in range(500):
        wall["s"] += 0.02
        assert w.check(now["u"] - 10**9 + 20_000 * i) == PAST
    assert w.reanchors == 0
    follower, wall, now = _window()
    for i in range(500):
        wall["s"] += 0.02
        follower.check(now["u"] - 10**9 + 20_000 * i)
    assert follower.reanchors >= 1  # the same traffic is followed by a node whose clock is only what it hears


def test_the_in_process_runtime_never_follows_a_far_future_clock():
    rt = InProcessRuntime()
    node = rt.add(Node(rt.bus))
    assert node.wire.window.follow_restarts is False


class _Recorder(Node):
    name = "recorder"

    def __init__(self, bus):
        super().__init__(bus)
        self.got = []

    def subscriptions(self):
        return {"MBOT_ODOMETRY": self.got.append, "MBOT_VEL_CMD": self.got.append}


def test_the_in_process_runtime_puts_every_node_behind_the_guard():
    rt = InProcessRuntime()
    node = rt.add(_Recorder(rt.bus))
    rt.advance_to(5_000_000)
    rt.lc.publish("MBOT_ODOMETRY", _pose(5_000_000, x=math.nan).encode())
    rt.lc.publish("MBOT_ODOMETRY", _pose(5_000_000 + 10**12).encode())
    rt.lc.publish("MBOT_VEL_CMD", _pose(5_000_000).encode())
    rt.lc.publish("MBOT_ODOMETRY", b"garbage")
    rt.lc.publish("MBOT_ODOMETRY", _pose(5_000_000, x=1.0).encode())
    rt.drain()
    assert [m.x for m in node.got] == [1.0]
    assert rt.dropped == 4 and node.wire.dropped == 4


def test_a_planner_request_may_leave_its_heading_unset_but_not_infinite():
    from botlab.msgs.mbot_lcm_msgs.planner_request_t import planner_request_t
    from botlab.wire.params import WireParams
    from botlab.wire.validators import problem

    msg = planner_request_t()
    msg.goal.x, msg.goal.y, msg.goal.theta = 1.0, 2.0, float("nan")  # NaN: no final heading wanted
    assert problem(msg, WireParams()) is None
    msg.goal.theta = float("inf")
    assert "goal.theta" in (problem(msg, WireParams()) or "")
    msg.goal.theta, msg.goal.x = 0.0, float("nan")  # only the heading may be unset
    assert "goal.x" in (problem(msg, WireParams()) or "")
