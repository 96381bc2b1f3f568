"""The replay's output log plays with lcm-logplayer (private netns, ttl=0); a subscriber counts what arrives.

(lcm-logger itself is not used to record: it sometimes hangs on exit after SIGINT.)"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import pytest

from botlab.logs import read_events
from botlab.slam.params import SlamParams
from botlab.slam.replay import replay
from conftest import run_in_netns
from test_replay import write_log

BIN = Path(sys.executable).parent
LISTENER = """
import collections, json, sys, time, lcm
lc = lcm.LCM(sys.argv[1])
got = collections.Counter()
lc.subscribe(".*", lambda channel, data: got.update([channel]))
end = time.time() + float(sys.argv[2])
while time.time() < end:
    lc.handle_timeout(50)
print(json.dumps(got))
"""


def _tools() -> bool:
    return (BIN / "lcm-logplayer").exists()


@pytest.mark.slow
@pytest.mark.netns
def test_lcm_logplayer_plays_the_output_log(tmp_path):
    if not _tools():
        pytest.skip("needs the lcm wheel's lcm-logplayer")
    result = replay(write_log(tmp_path / "in.log", seconds=2.0), params=SlamParams(num_particles=50), progress=False)
    listener = tmp_path / "listen.py"
    listener.write_text(LISTENER)
    script = (
        'U="udpm://239.255.76.67:7667?ttl=0"; '
        f'{sys.executable} {listener} "$U" 4 & P=$!; sleep 1; '
        f'{BIN}/lcm-logplayer -s 2 -l "$U" {result.output_log}; wait $P'
    )
    done = run_in_netns(["bash", "-c", script], timeout=60)
    sent = collections.Counter(e.channel for e in read_events(result.output_log))
    got = collections.Counter(json.loads(done.stdout.strip().splitlines()[-1]))
    for channel in ("SLAM_POSE", "SLAM_MAP", "SLAM_STATUS", "SLAM_PARTICLES", "SLAM_POSE_REFERENCE", "LIDAR", "ODOMETRY"):
        assert got[channel] >= 0.8 * sent[channel] > 0, (channel, sent[channel], got[channel])
