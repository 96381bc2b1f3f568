"""Run a course event in the simulator with the whole stack: the maze (default), heavy-lift or speed-run.

All nodes run in one process on memq:// with simulated time (faster than real time,
deterministic for a seed); no ground truth reaches the stack, it is used only to score.
Each event writes its log (lcm-logplayer plays it, `botlab replay` replays it), the
final map and a PNG of the map with the trajectory.

  maze        Maze Explorer: explore the maze (or --world), return home (demo.log/.map/.png)
  heavy-lift  Heavy Lift: find the tagged cubes, stack them in the drop zone (heavy_lift.log/.map/.png)
  speed-run   Speed Run: map the arena, return to the start (speed_run.log/.map/.png)

examples:
  botlab demo
  botlab demo --seed 3 --out /tmp/demo
  botlab demo heavy-lift --seed 2 --cubes 3
  botlab demo heavy-lift --vision          (tag detection on rendered camera frames instead of ground truth)
  botlab demo speed-run --seed 1
  botlab demo --config robot.toml          (another robot: the file's [robot] table, e.g. radius = 0.12)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from botlab.argtypes import positive_float, positive_int

EVENTS = ("maze", "heavy-lift", "speed-run")
# what each event names its log, map and picture
STEMS = {"maze": "demo", "heavy-lift": "heavy_lift", "speed-run": "speed_run"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("event", nargs="?", choices=EVENTS, default="maze", help="the event (default: maze)")
    parser.add_argument("--world", default=None, help="simulator world (default: maze; arena for speed-run; "
                                                     "heavy_lift for heavy-lift)")
    parser.add_argument("--seed", type=int, default=0, help="simulation seed (default: 0)")
    parser.add_argument("--out", type=Path, default=Path("logs"), help="output folder (default: logs/)")
    parser.add_argument("--particles", type=positive_int, default=None, help="SLAM particles")
    parser.add_argument("--max-sim-s", type=positive_float, default=None, help="give up after this much simulated time")
    parser.add_argument("--controller", choices=["auto", "pp", "rtr"], default=None,
                        help="motion controller (default auto: pure pursuit on multi-pose paths)")
    parser.add_argument("--direct-drive", action="store_true",
                        help="ideal wheel speeds instead of the virtual board and the bridge (maze, speed-run)")
    parser.add_argument("--cubes", type=int, default=3, help="heavy-lift: cubes to find and stack (default 3)")
    parser.add_argument("--vision", action="store_true",
                        help="heavy-lift: tags from the vision node on the simulated camera (default: the "
                             "simulator's ground-truth tag sensor, much faster)")
    parser.add_argument("--config", metavar="TOML", default=None,
                        help="the robot description: the file's [robot] table (radius, wheels, encoders, lidar and "
                             "camera mounts) for every node of the stack; the demo reads no other section")
    parser.add_argument("--map", type=Path, default=None,
                        help="heavy-lift: a given map of the world (.map, world frame, e.g. a previous run's "
                             "heavy_lift.map): SLAM localizes on it instead of mapping")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    parser.add_argument("--gui", action="store_true",
                        help="watch and drive it in the browser (botlab gui): runs in real time, and on after "
                             "exploration ends until Ctrl-C")
    parser.add_argument("--gui-port", type=int, default=None, help="--gui: TCP port (default 8765)")
    parser.add_argument("--gui-host", default=None, help="--gui: address to bind (default 127.0.0.1)")
    parser.add_argument("--gui-speed", type=float, default=1.0, help="--gui: simulated seconds per wall second")


def run(args: argparse.Namespace) -> int:
    from botlab.demo.run import print_progress

    progress = None if args.quiet else print_progress
    _check_out(args.out, STEMS[args.event])
    if args.map is not None and args.event != "heavy-lift":
        from botlab.errors import BotlabError

        raise BotlabError("--map applies to heavy-lift (the maze and speed-run events map the world themselves)")
    if args.event == "heavy-lift":
        code = _heavy_lift(args, progress)
    else:
        code = _explore(args, progress)
    return code


def _check_out(out: Path, stem: str) -> None:
    """The output folder and files are checked before the run, so a bad --out loses no run."""
    from botlab.errors import BotlabError
    from botlab.outputs import check_output

    if out.exists() and not out.is_dir():
        raise BotlabError(f"--out {out} is a file: give a folder ({stem}.log, {stem}.map and {stem}.png go in it)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BotlabError(f"--out {out}: cannot create the folder: {exc.strerror}") from None
    for suffix in (".log", ".map", ".png"):
        check_output(out / f"{stem}{suffix}", (), "--out")


def explore_params(args: argparse.Namespace):
    """The maze or speed-run parameters for --config's [robot], then the flags."""
    from botlab.config import override
    from botlab.demo import DemoParams
    from botlab.demo.speed_run import SPEED_RUN
    from botlab.robot import load_robot

    base = (SPEED_RUN if args.event == "speed-run" else DemoParams()).for_robot(load_robot(args.config))
    return override(base, world=args.world, seed=args.seed, particles=args.particles, max_sim_s=args.max_sim_s,
                    controller=args.controller, use_bridge=False if args.direct_drive else None)


def heavy_lift_params(args: argparse.Namespace):
    """The heavy-lift demo's parameters for --config's [robot], then the flags."""
    from botlab.config import override
    from botlab.demo.heavy_lift import HeavyLiftDemoParams
    from botlab.robot import load_robot

    return override(HeavyLiftDemoParams(robot=load_robot(args.config)), world=args.world, seed=args.seed,
                    particles=args.particles, max_sim_s=args.max_sim_s, cubes=args.cubes, vision=args.vision or None,
                    map_path=str(args.map) if args.map is not None else None)


def _explore(args: argparse.Namespace, progress) -> int:
    from botlab.demo import run_demo
    from botlab.demo.speed_run import run_speed_run, speed_run_summary

    params = explore_params(args)
    run_event = run_speed_run if args.event == "speed-run" else run_demo
    if args.gui:
        from botlab.gui.session import run_demo_with_gui

        result = run_demo_with_gui(params, args, run_event, progress=progress)
    else:
        result = run_event(params, args.out, progress=progress)
    text = speed_run_summary(result) if args.event == "speed-run" else result.summary()
    _end_progress(args)
    print(text)
    ok = result.completed and not result.collided
    return 0 if ok else 1


def _heavy_lift(args: argparse.Namespace, progress) -> int:
    from botlab.demo.heavy_lift import run_heavy_lift
    from botlab.errors import BotlabError

    if not 1 <= args.cubes <= 4:
        raise BotlabError(f"--cubes must be 1 to 4 (the lift's 125 mm of travel lifts the 4th 38 mm cube over a "
                          f"stack of 3, no higher), got {args.cubes}")
    if args.direct_drive or args.controller:
        raise BotlabError("heavy-lift drives through the bridge and the board (the lift is motor 2): "
                          "--direct-drive and --controller do not apply")
    params = heavy_lift_params(args)
    result = run_heavy_lift(params, args.out, progress)
    _end_progress(args)
    print(result.summary())
    return 0 if result.success else 1


def _end_progress(args: argparse.Namespace) -> None:
    if not args.quiet and sys.stderr.isatty():
        print(file=sys.stderr)
