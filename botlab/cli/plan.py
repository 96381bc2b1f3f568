"""Plan paths with A*: run the botlab A* test cases (`botlab plan test [DIR]`) or plan one path on a map.

  botlab plan test                       the shared A* cases (../shared/data/astar), pass rules and timing table
  botlab plan test DIR --repeats 50      cases in DIR, each planned 50 times for the timing
  botlab plan maps/maze.map --start 0 0 --goal -1.4 1.9 --png path.png

`plan test` exits 0 only when every case passes, and names each failing case.
Planner parameters come from the [planner] table of --config (defaults: the original's).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from botlab.experiments.shared_data import ASTAR_CASES as DEFAULT_CASES

from botlab.argtypes import finite_float, nonnegative_float, positive_int


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", help="'test' to run the A* cases, or a .map file to plan one path on")
    parser.add_argument("dir", nargs="?", default=None,
                        help=f"with 'test': folder of <map>.map and <map>_poses.txt (default {DEFAULT_CASES})")
    parser.add_argument("--start", nargs=2, type=finite_float, metavar=("X", "Y"), help="start position (m)")
    parser.add_argument("--goal", nargs=2, type=finite_float, metavar=("X", "Y"), help="goal position (m)")
    parser.add_argument("--png", default=None, help="image of the map and path (default: <map>_path.png here)")
    parser.add_argument("--no-png", action="store_true", help="do not write an image")
    parser.add_argument("--repeats", type=positive_int, default=10, help="with 'test': plans per case for the timing (default 10)")
    parser.add_argument("--config", default=None, help="TOML file with a [planner] table and the [robot] description")
    parser.add_argument("--robot-radius", type=nonnegative_float, default=None, help="override the planner's robot radius (m)")


def _params(args):
    from botlab.config import override
    from botlab.robot import load_for_robot
    from botlab.planning.params import PlannerParams

    return override(load_for_robot(PlannerParams, args.config, "planner"), robot_radius=args.robot_radius)


def run(args: argparse.Namespace) -> int:
    from botlab.errors import BotlabError

    if args.target == "test":
        return _run_tests(args)
    if args.dir is not None:
        raise BotlabError(f"unexpected argument {args.dir!r}: a second positional argument only goes with 'test'")
    if args.start is None or args.goal is None:
        raise BotlabError("planning on a map needs --start X Y and --goal X Y (or use 'botlab plan test')")
    return _run_one(args)


def _run_one(args) -> int:
    from botlab.errors import BotlabError
    from botlab.planning.astar import Planner
    from botlab.planning.mapio import draw_path_png, load_map

    map_path = Path(args.target)
    if not map_path.exists():
        raise BotlabError(f"map file {map_path} not found")
    grid = load_map(map_path)
    planner = Planner(grid, _params(args))
    result = planner.plan(tuple(args.start), tuple(args.goal))
    if result.ok:
        print(f"path: {len(result.poses)} poses, cost {result.cost:.3f}, {len(result.cells)} cells, "
              f"{result.expanded} expanded")
        if result.note:
            print(f"note: {result.note}")
        for x, y, t in result.poses:
            print(f"  {x:9.3f} {y:9.3f} {t:8.3f}")
    else:
        print(f"no path: {result.reason}")
    if not args.no_png:
        png = Path(args.png) if args.png else Path(f"{map_path.stem}_path.png")
        draw_path_png(grid, result.poses if result.ok else result.poses[:1], png, tuple(args.start), tuple(args.goal))
        print(f"wrote {png}", file=sys.stderr)
    return 0 if result.ok else 1


def _run_tests(args) -> int:
    from botlab.errors import BotlabError
    from botlab.experiments import plan_cases as harness

    directory = Path(args.dir) if args.dir else DEFAULT_CASES
    if args.repeats < 1:
        raise BotlabError("--repeats must be at least 1")
    params = _params(args)
    outcomes = []
    for name, map_path, poses_path in harness.find_maps(directory):
        print(f"STARTING: {name}", file=sys.stderr)
        results = harness.run_map(map_path, poses_path, params, args.repeats)
        for o in results:
            c = o.case
            tag = "PASS" if o.passed else "FAIL"
            print(f"{tag} {name} line {c.line}: ({c.start[0]:g}, {c.start[1]:g}) -> ({c.goal[0]:g}, {c.goal[1]:g}) "
                  f"should_exist={int(c.should_exist)}: {o.message}")
        outcomes.extend(results)
    print("\nTiming for successful planning attempts (us):")
    print(harness.format_table(harness.timing_rows(outcomes, successful=True)))
    failed_rows = harness.timing_rows(outcomes, successful=False)
    if failed_rows:
        print("\nTiming for attempts that returned no path (us):")
        print(harness.format_table(failed_rows))
    failing = [o for o in outcomes if not o.passed]
    print(f"\n{len(outcomes) - len(failing)} of {len(outcomes)} cases passed")
    for o in failing:
        print(f"FAILED: {o.map_name} line {o.case.line}: {o.message}")
    return 0 if not failing else 1
