"""Watch a running `botlab launch`: message rates per channel, restarts, and a clean stop.

`python -m botlab.launch.probe --seconds 60 -- botlab launch sim` starts the launch
command, listens on the same LCM URL, optionally kills one node mid-run to see it
restarted, then sends SIGTERM and checks that every process is gone within the stop
budget and that the last drive command was zero. It prints one JSON report. The tests
run it inside a private network namespace; on a robot it checks a live stack.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

import lcm

from botlab.msgs import registry
from botlab.runtime.process import lcm_url

STARTED = re.compile(r"(?:started|restarted) (\w+) \(pid (\d+)")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _pids(log_text: str) -> dict[str, list[int]]:
    out: dict[str, list[int]] = defaultdict(list)
    for name, pid in STARTED.findall(log_text):
        out[name].append(int(pid))
    return dict(out)


def probe(command: list[str], seconds: float, url: str, kill: str | None, kill_at: float,
          drive_channel: str, pose_channel: str, stop_budget_s: float) -> dict:
    lc = lcm.LCM(url)
    counts: dict[str, int] = defaultdict(int)
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    drive: list[tuple[float, float, float]] = []  # (t, vx, wz)
    poses: list[float] = []

    def on_any(channel: str, data: bytes) -> None:
        now = time.monotonic()
        counts[channel] += 1
        first.setdefault(channel, now)
        last[channel] = now
        if channel == drive_channel:
            msg = registry.decode(data)
            if msg is not None:
                drive.append((now, float(getattr(msg, "vx", getattr(msg, "trans_v", 0.0))),
                              float(getattr(msg, "wz", getattr(msg, "angular_v", 0.0)))))
        elif channel == pose_channel:
            poses.append(now)

    lc.subscribe(".*", on_any)
    log = tempfile.NamedTemporaryFile("w+", prefix="launch-", suffix=".txt", delete=False)
    env = dict(os.environ, LCM_DEFAULT_URL=url, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(command, stderr=log, stdout=log, env=env)
    t0 = time.monotonic()
    killed: dict | None = None
    while time.monotonic() - t0 < seconds:
        lc.handle_timeout(50)
        if kill and killed is None and time.monotonic() - t0 >= kill_at:
            pids = _pids(open(log.name).read()).get(kill, [])
            if pids:
                os.kill(pids[-1], signal.SIGKILL)
                killed = {"node": kill, "pid": pids[-1], "t": time.monotonic() - t0}
    t_term = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    # keep reading while the stack stops: the stop commands are what this checks, and an
    # unread socket drops the newest datagrams first
    while proc.poll() is None and time.monotonic() - t_term < stop_budget_s + 5:
        lc.handle_timeout(10)
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    launch_exit_s = time.monotonic() - t_term
    text = open(log.name).read()
    all_pids = [p for ps in _pids(text).values() for p in ps]
    while any(_alive(p) for p in all_pids) and time.monotonic() - t_term < stop_budget_s + 5:
        lc.handle_timeout(20)
    gone_s = time.monotonic() - t_term
    t_drain = time.monotonic()
    while time.monotonic() - t_drain < 0.3:
        lc.handle_timeout(20)
    rates = {}
    for ch, n in counts.items():
        rates[ch] = round((n - 1) / (last[ch] - first[ch]), 2) if n > 1 and last[ch] > first[ch] else 0.0
    report = {
        "command": command,
        "seconds": seconds,
        "rates_hz": dict(sorted(rates.items())),
        "counts": dict(sorted(counts.items())),
        "launch_exit_code": proc.returncode,
        "launch_exit_s": round(launch_exit_s, 3),
        "all_processes_gone_s": round(gone_s, 3),
        "processes_left": [p for p in all_pids if _alive(p)],
        "pids": _pids(text),
        "last_drive": drive[-1][1:] if drive else None,
        "drive_tail": [(round(t - t_term, 3), v, w) for t, v, w in drive[-6:]],
        "killed": killed,
        "restarted": [n for n in re.findall(r"restarted (\w+)", text)],
        "launch_log": text[-4000:],
    }
    if killed:
        t_kill = t0 + killed["t"]
        gap = [t for t in poses if t > t_kill]
        report["pose_gap_s"] = round(gap[0] - t_kill, 3) if gap else None
        # drive commands while no pose arrived, once the controller's slam_lost_stop (1 s) has passed
        during = [(t, v, w) for t, v, w in drive if t_kill + 1.2 < t < (gap[0] if gap else t_term)]
        report["drive_during_gap_count"] = len(during)
        report["drive_during_gap_max_abs"] = max((max(abs(v), abs(w)) for _, v, w in during), default=None)
    log.close()
    os.unlink(log.name)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m botlab.launch.probe", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--lcm-url", default=None)
    parser.add_argument("--kill", default=None, help="node to SIGKILL mid-run (e.g. slam)")
    parser.add_argument("--kill-at", type=float, default=10.0, help="seconds after start")
    parser.add_argument("--drive-channel", default="MBOT_VEL_CMD")
    parser.add_argument("--pose-channel", default="SLAM_POSE")
    parser.add_argument("--stop-budget", type=float, default=3.0)
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- the launch command")
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the launch command after --")
    report = probe(command, args.seconds, lcm_url(args.lcm_url), args.kill, args.kill_at,
                   args.drive_channel, args.pose_channel, args.stop_budget)
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
