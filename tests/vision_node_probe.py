"""Helper for test_vision_processes: start `botlab vision node --sim`, feed it TRUE_POSE, report what it publishes.

Run inside a private network namespace; prints one JSON object.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import lcm

from botlab.msgs.mbot_lcm_msgs import mbot_apriltag_array_t, pose2D_t

URL = "udpm://239.255.76.67:7667?ttl=0"


def main() -> int:
    seconds = float(sys.argv[1])
    lc = lcm.LCM(URL)
    arrays = []
    lc.subscribe("MBOT_APRILTAG_ARRAY", lambda _c, d: arrays.append(mbot_apriltag_array_t.decode(d)))
    node = subprocess.Popen([sys.executable, "-m", "botlab", "vision", "node", "--sim", "--world", "maze",
                             "--lcm-url", URL], stderr=subprocess.PIPE, text=True)
    sent = []
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        msg = pose2D_t()
        msg.utime, msg.x, msg.y, msg.theta = 1_000_000 + k * 20_000, 0.0, 0.0, 0.0
        lc.publish("TRUE_POSE", msg.encode())
        sent.append(msg.utime)
        k += 1
        deadline = time.monotonic() + 0.02
        while time.monotonic() < deadline:
            lc.handle_timeout(5)
    node.send_signal(signal.SIGTERM)
    _, err = node.communicate(timeout=20)
    print(json.dumps({"arrays": [[a.utime, sorted(d.tag_id for d in a.detections)] for a in arrays],
                      "sent": [sent[0], sent[-1]], "exit": node.returncode, "stderr": err[-2000:]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
