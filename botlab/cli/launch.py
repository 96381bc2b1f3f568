"""Launch the whole stack as supervised processes: `botlab launch robot` or `botlab launch sim`.

Each node (bridge, slam, control, explore; plus the simulator for `sim`) runs in its
own process on LCM. A crashed process is restarted with back-off and the restart is
logged; Ctrl-C or SIGTERM stops everything within 3 s, with a zero drive command sent
before the bridge stops (the bridge zeroes the motors as it exits).

examples:
  botlab launch robot --port /dev/mbot_lcm --record logs/run.log
  botlab launch robot --nodes bridge,slam
  botlab launch sim --world maze --speed 2 --duration 60
  botlab launch sim --camera sim            (plus the vision node on the simulated camera)
  botlab launch robot --camera 0 --camera-info camera.yaml
  botlab launch robot --lidar system            (keep the MBot image's own lidar driver)
  botlab launch sim --lidar emulated            (LIDAR through botlab's driver and an emulated RPLidar)
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import tempfile
import time
from pathlib import Path

from botlab.cli.argtypes import nonnegative_float, positive_float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", choices=["robot", "sim"], help="a real MBot, or the simulator over a pty")
    parser.add_argument("--nodes", default="bridge,slam,control,explore",
                        help="comma-separated nodes to run (default: all)")
    parser.add_argument("--port", default="/dev/mbot_lcm", help="control board serial port (robot)")
    parser.add_argument("--lcm-url", default=None, help="LCM URL (default $LCM_DEFAULT_URL or udpm ttl=0)")
    parser.add_argument("--profile", default="F24", help="channel profile F24 or W20")
    parser.add_argument("--config", default=None, help="TOML parameter file passed to every node")
    parser.add_argument("--record", nargs="?", const="auto", default=None,
                        help="record every channel with lcm-logger (default file logs/launch-<time>.log)")
    parser.add_argument("--world", default="maze", help="simulator world (sim)")
    parser.add_argument("--speed", type=nonnegative_float, default=1.0, help="simulated time per wall second (sim)")
    parser.add_argument("--seed", type=int, default=0, help="simulator seed (sim)")
    parser.add_argument("--duration", type=positive_float, default=None, help="stop after this many seconds")
    parser.add_argument("--camera", default=None,
                        help="start the vision node on this camera: an index, device or GStreamer pipeline "
                             "(robot), or 'sim' for the simulated camera")
    parser.add_argument("--camera-info", default=None, help="camera_info YAML for the vision node")
    parser.add_argument("--lidar", default=None, choices=["driver", "system", "sim", "emulated"],
                        help="robot: driver (botlab's RPLidar driver, default) or system (the robot's own); "
                             "sim: sim (LIDAR straight from the simulator, default) or emulated (an RPLidar on a "
                             "pty read by botlab's driver)")
    parser.add_argument("--lidar-port", default="/dev/rplidar", help="RPLidar serial port (robot, --lidar driver)")
    parser.add_argument("--gui", action="store_true", help="also serve the web GUI (botlab gui)")
    parser.add_argument("--gui-host", default=None, help="--gui: address to bind (default 127.0.0.1)")
    parser.add_argument("--gui-port", type=int, default=None, help="--gui: TCP port (default 8765)")


def run(args: argparse.Namespace) -> int:
    from botlab.channels import get_profile
    from botlab.errors import BotlabError
    from botlab.launch.preflight import check_config, check_lcm_url, claim_recording, release_recording
    from botlab.launch.stack import StackConfig
    from botlab.runtime.process import lcm_url

    if not (math.isfinite(args.speed) and args.speed >= 0):
        raise BotlabError(f"--speed must be a finite number >= 0, not {args.speed}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise BotlabError(f"--duration must be a positive number of seconds, not {args.duration}")
    get_profile(args.profile)
    check_config(args.config)  # a bad config is exit 2 now, not a crash loop of every node
    url = lcm_url(args.lcm_url)
    check_lcm_url(url)
    record = None
    if args.record == "auto":
        record = Path("logs") / time.strftime("launch-%Y%m%d-%H%M%S.log")
    elif args.record:
        record = Path(args.record)
    lock = claim_recording(record) if record is not None else None
    cfg = StackConfig(lcm_url=url, nodes=tuple(n for n in args.nodes.split(",") if n),
                      port=args.port, profile=args.profile, config=args.config, record=record,
                      world=args.world, speed=args.speed, seed=args.seed, camera=args.camera,
                      camera_info=args.camera_info, lidar=args.lidar, lidar_port=args.lidar_port)
    try:
        return _supervise(args, cfg)
    finally:
        release_recording(lock)


def _supervise(args: argparse.Namespace, cfg) -> int:
    from botlab.launch.stack import robot_stack, sim_stack
    from botlab.launch.supervisor import Supervisor

    with tempfile.TemporaryDirectory(prefix="botlab-launch-") as tmp:
        specs = robot_stack(cfg) if args.target == "robot" else sim_stack(cfg, Path(tmp) / "mbot_pty")
        if args.gui:
            from botlab.launch.stack import gui_spec

            gui_args = [*(["--host", args.gui_host] if args.gui_host else []),
                        *(["--port", str(args.gui_port)] if args.gui_port is not None else [])]
            specs.append(gui_spec(cfg, gui_args))
        supervisor = Supervisor(specs)
        stop = {"now": False}

        def request_stop(_signum, _frame):
            stop["now"] = True

        old = {s: signal.signal(s, request_stop) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            supervisor.start()
            t_end = None if args.duration is None else time.monotonic() + args.duration
            while not stop["now"] and (t_end is None or time.monotonic() < t_end) and supervisor.fatal is None:
                supervisor.poll()
                time.sleep(supervisor.params.poll_s)
        finally:
            supervisor.stop(before_each_rank=_zero_drive_before_bridge(cfg))
            for s, h in old.items():
                signal.signal(s, h)
    if supervisor.fatal is not None:
        name, code = supervisor.fatal
        print(f"botlab launch: {name} could not run (exit code {code}); the stack was stopped", file=sys.stderr)
        return 2 if code == 2 else 1
    return 0


def _zero_drive_before_bridge(cfg):
    """Publish a zero drive command just before the bridge is asked to stop."""
    from botlab.launch.stack import RANK

    def hook(rank: int) -> None:
        if rank != RANK["bridge"] or "bridge" not in cfg.nodes:
            return
        from botlab.launch.zero_drive import publish_zero_drive

        publish_zero_drive(cfg.lcm_url, cfg.profile)

    return hook
