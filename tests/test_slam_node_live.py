"""`botlab slam` as its own process on UDP multicast, inside a private network namespace (ttl=0, loopback)."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest
from conftest import run_in_netns

REPO = Path(__file__).resolve().parents[1]

FEEDER = textwrap.dedent('''
    import sys, time, lcm
    sys.path.insert(0, "tests")
    from test_slam_node import lidar_msg, pose_msg, truth, T0, ODOM_US, SCAN_US, SCAN_SHIFT_US
    from botlab.msgs import registry
    lc = lcm.LCM(sys.argv[1])
    poses, maps, status = [], [], []
    lc.subscribe("SLAM_POSE", lambda c, d: poses.append(registry.decode(d).utime))
    lc.subscribe("SLAM_MAP", lambda c, d: maps.append(1))
    lc.subscribe("SLAM_STATUS", lambda c, d: status.append(registry.decode(d).slam_mode))
    deadline = time.time() + 20
    t, nxt = T0, T0 + SCAN_SHIFT_US
    while not poses and time.time() < deadline:  # until botlab slam answers (it may still be starting)
        lc.publish("MBOT_ODOMETRY", pose_msg(t, truth(t)).encode())
        if t >= nxt + ODOM_US:
            lc.publish("LIDAR", lidar_msg(nxt, truth(nxt)).encode()); nxt += SCAN_US
        lc.handle_timeout(5)
        t += ODOM_US
    for _ in range(100):
        lc.publish("MBOT_ODOMETRY", pose_msg(t, truth(t)).encode())
        if t >= nxt + ODOM_US:
            lc.publish("LIDAR", lidar_msg(nxt, truth(nxt)).encode()); nxt += SCAN_US
        lc.handle_timeout(2)
        t += ODOM_US
    end = time.time() + 1.0
    while time.time() < end:
        lc.handle_timeout(50)
    print("POSES", len(poses), "MAPS", len(maps), "STATUS", status[:1])
''')


@pytest.mark.slow
@pytest.mark.netns
def test_botlab_slam_serves_lcm_and_stops_cleanly_on_sigint(tmp_path):
    feeder = tmp_path / "feed.py"
    feeder.write_text(FEEDER)
    map_out = tmp_path / "live.map"
    botlab = [sys.executable, "-m", "botlab"]
    script = (
        'U="udpm://239.255.76.67:7667?ttl=0"; '
        f'{" ".join(botlab)} slam --url "$U" --particles 100 --save-map {map_out} & P=$!; '
        f'{sys.executable} {feeder} "$U"; kill -INT $P; wait $P; echo "SLAM_RC $?"'
    )
    done = run_in_netns(["bash", "-c", script], timeout=60, cwd=REPO)
    out = done.stdout
    assert "SLAM_RC 0" in out, done.stderr
    words = out.split()
    assert int(words[words.index("POSES") + 1]) > 5
    assert int(words[words.index("MAPS") + 1]) >= 1
    assert "STATUS [3]" in out
    assert map_out.read_text().startswith("-5 -5 200 200 0.05")
    assert "scans processed" in done.stderr
