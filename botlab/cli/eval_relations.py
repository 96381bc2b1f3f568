"""The relations metric (Kuemmerle et al. 2009) of an estimate against ground-truth relations.

ESTIMATE is a botlab log (poses of --channel, by message utime: `botlab replay`'s output),
a pose text file (`t x y theta`, or TUM `t x y z qx qy qz qw`), or a CARMEN log (its FLASER
lines' robot poses, as GMapping writes its corrected log). RELATIONS is a Freiburg
relations file (`t1 t2 x y z roll pitch yaw`). Prints the mean and standard deviation of the
translation (m) and rotation (deg) errors, as the Freiburg metricEvaluator does.

examples:
  botlab eval relations /tmp/intel_botlab.log ../shared/data/carmen/intel_90subset.relations
  botlab eval relations ../shared/data/carmen/intel_raw_odometry.clf intel_90subset.relations   # raw odometry
  botlab eval relations poses.txt intel.relations --squared --json
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from botlab.evaluation.relations import DEFAULT_MAX_TIME_GAP_S

    parser.add_argument("estimate", help="botlab LCM log, pose text file or CARMEN log")
    parser.add_argument("relations", help="relations file (t1 t2 x y z roll pitch yaw)")
    parser.add_argument("--channel", default="SLAM_POSE", help="pose channel of a log estimate (default SLAM_POSE)")
    parser.add_argument("--squared", action="store_true", help="squared errors (m^2, deg^2)")
    parser.add_argument("--max-gap", type=float, default=DEFAULT_MAX_TIME_GAP_S,
                        help=f"a relation timestamp takes the nearest pose within this many seconds "
                             f"(default {DEFAULT_MAX_TIME_GAP_S})")
    parser.add_argument("--json", action="store_true", help="machine-readable output")


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from botlab.errors import BotlabError
    from botlab.evaluation.relations import read_estimate, read_relations, relations_error

    if not args.max_gap >= 0:
        raise BotlabError("--max-gap must be >= 0")
    relations = read_relations(args.relations)
    estimate = read_estimate(args.estimate, args.channel)
    result = relations_error(estimate, relations, squared=args.squared, max_time_gap_s=args.max_gap)
    (tm, ts), (rm, rs) = result.translation_mean_std, result.rotation_mean_std_deg
    if args.json:
        print(json.dumps({"estimate": estimate.source, "relations": relations.source, "used": result.used,
                          "left_out": len(result.unmatched), "squared": result.squared,
                          "translation_mean": tm, "translation_std": ts,
                          "rotation_mean_deg": rm, "rotation_std_deg": rs}))
    else:
        print(result.describe(estimate.source))
    for line in result.unmatched[:10]:
        print(f"left out: {line}", file=sys.stderr)
    if len(result.unmatched) > 10:
        print(f"left out: ... and {len(result.unmatched) - 10} more", file=sys.stderr)
    return 0
