"""Explore the simulated maze with the whole stack (full SLAM, explorer, pure pursuit), return home, and report.

Runs every node in one process on memq:// with simulated time (faster than real time,
deterministic for a seed); no ground truth reaches the stack, it is used only to score.
Writes the log (lcm-logplayer plays it, `botlab replay` replays it), the final map and
a PNG of the map with the trajectory, the ground truth and the explorer's targets.

examples:
  botlab demo
  botlab demo --seed 3 --out /tmp/demo
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from botlab.cli.argtypes import positive_float, positive_int


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="maze", help="simulator world (default: maze)")
    parser.add_argument("--seed", type=int, default=0, help="simulation seed (default: 0)")
    parser.add_argument("--out", type=Path, default=Path("logs"), help="output folder (default: logs/)")
    parser.add_argument("--particles", type=positive_int, default=None, help="SLAM particles")
    parser.add_argument("--max-sim-s", type=positive_float, default=None, help="give up after this much simulated time")
    parser.add_argument("--controller", choices=["auto", "pp", "rtr"], default=None,
                        help="motion controller (default auto: pure pursuit on multi-pose paths)")
    parser.add_argument("--direct-drive", action="store_true",
                        help="ideal wheel speeds instead of the virtual board and the bridge")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    parser.add_argument("--gui", action="store_true",
                        help="watch and drive it in the browser (botlab gui): runs in real time, and on after "
                             "exploration ends until Ctrl-C")
    parser.add_argument("--gui-port", type=int, default=None, help="--gui: TCP port (default 8765)")
    parser.add_argument("--gui-host", default=None, help="--gui: address to bind (default 127.0.0.1)")
    parser.add_argument("--gui-speed", type=float, default=1.0, help="--gui: simulated seconds per wall second")


def run(args: argparse.Namespace) -> int:
    from botlab.config import override
    from botlab.demo import DemoParams, run_demo
    from botlab.demo.run import print_progress

    from botlab.errors import BotlabError
    from botlab.outputs import check_output

    if args.out.exists() and not args.out.is_dir():
        raise BotlabError(f"--out {args.out} is a file: give a folder (demo.log, demo.map and demo.png go in it)")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BotlabError(f"--out {args.out}: cannot create the folder: {exc.strerror}") from None
    for name in ("demo.log", "demo.map", "demo.png"):
        check_output(args.out / name, (), "--out")
    params = override(DemoParams(), world=args.world, seed=args.seed, particles=args.particles,
                      max_sim_s=args.max_sim_s, controller=args.controller, use_bridge=False if args.direct_drive else None)
    if args.gui:
        from botlab.gui.session import run_demo_with_gui

        result = run_demo_with_gui(params, args, run_demo, progress=None if args.quiet else print_progress)
    else:
        result = run_demo(params, args.out, progress=None if args.quiet else print_progress)
    if not args.quiet and sys.stderr.isatty():
        print(file=sys.stderr)
    print(result.summary())
    ok = result.completed and not result.collided
    return 0 if ok else 1
