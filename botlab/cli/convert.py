"""Convert a dataset from another robot stack into an LCM log `botlab replay` takes.

`botlab convert carmen IN.clf OUT.log`: a CARMEN log, plain or gzipped (FLASER, RLASER,
ROBOTLASER1, RAWLASER1..4, ODOM, TRUEPOS) to LIDAR, MBOT_ODOMETRY and TRUE_POSE; the
laser's description (beams, field of view, range, mounting pose) goes beside it as
OUT.sensor.toml, which `botlab replay OUT.log` reads.

examples:
  botlab convert carmen ../shared/data/carmen/intel_raw_odometry.clf /tmp/intel.log
  botlab convert carmen run.clf.gz /tmp/run.log --laser-offset 0.095 0 0
"""

from __future__ import annotations

import argparse
import math


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="format", metavar="<format>", required=True)
    carmen = sub.add_parser("carmen", help="a CARMEN log (.clf, .log, .gz)",
                            description="A CARMEN log to an LCM log (F24 channels) and its sensor description.")
    carmen.add_argument("input", help="CARMEN log, plain or gzipped")
    carmen.add_argument("output", help="LCM log to write")
    carmen.add_argument("--laser-offset", nargs=3, type=float, metavar=("X", "Y", "YAW_DEG"),
                        help="the laser's mounting pose on the robot (m, m, deg); default: from the log's "
                             "ROBOTLASER1/FLASER poses, else zero")
    carmen.add_argument("--rear", action="store_true", help="also the rear laser (RLASER, ROBOTLASER2, RAWLASER2..4)")
    carmen.add_argument("--max-range", type=float, default=81.83,
                        help="FLASER/RLASER maximum range: readings at or past it are no return (default 81.83)")
    carmen.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from botlab.datasets import convert_carmen
    from botlab.errors import BotlabError
    from botlab.sensors import write_sidecar

    out = Path(args.output)
    if Path(args.input).resolve() == out.resolve():
        raise BotlabError("the output would overwrite the input")
    if out.exists() and not args.force:
        raise BotlabError(f"{out} exists: pass --force to overwrite it")
    if not args.max_range > 0:
        raise BotlabError("--max-range must be positive")
    offset = None
    if args.laser_offset is not None:
        x, y, yaw = args.laser_offset
        offset = (x, y, math.radians(yaw))
    result = convert_carmen(args.input, out, laser_offset=offset, rear=args.rear, flaser_max_range=args.max_range)
    print(result.describe())
    print(f"wrote: {result.output}")
    print(f"wrote: {write_sidecar(result.output, result.sensor)}")
    return 0
