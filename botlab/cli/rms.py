"""RMS and max position / heading error of a pose channel against ground truth in a log.

Ground truth is TRUE_POSE when the log has it, else a replay's SLAM_POSE_REFERENCE,
else the log's SLAM_POSE; the estimate defaults to SLAM_POSE. Ground truth is
interpolated at each estimate's time (theta unwrapped). Clocks (COMPAT.md, "Clocks
in logs"): by default a per-scan estimate is placed at the logger timestamp of its
LIDAR scan, anything else at its own logger timestamp, so both sides are on the
logger's clock; `--clock utime` uses message utimes shifted onto the logger's clock
(`--align`). The output says which clock, alignment and frame were used.

examples:
  botlab rms drive_square.log
  botlab rms drive_square.log --estimate ODOMETRY --clock event
  botlab rms drive_square.log --estimate ODOMETRY --at-scans
  botlab rms drive_square_botlab.log --clock utime --align search --json
"""

from __future__ import annotations

import argparse
import json

from botlab.argtypes import finite_float, positive_float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="LCM log file")
    parser.add_argument("--reference", metavar="CHANNEL", help="ground-truth channel (default TRUE_POSE, else SLAM_POSE_REFERENCE, else SLAM_POSE)")
    parser.add_argument("--estimate", metavar="CHANNEL", help="estimate channel (default SLAM_POSE)")
    parser.add_argument("--clock", choices=["auto", "scan", "event", "utime"], default="auto",
                        help="auto (default): scan when the log has LIDAR, else event. scan: per-scan poses at their "
                             "scan's logger timestamp; event: logger timestamps; utime: message utimes, aligned by --align")
    parser.add_argument("--align", choices=["median", "floor", "search", "none"], default="median",
                        help="for --clock utime: shift each channel's utimes by the median (default) or 1st percentile "
                             "of logger - utime, or search the estimate shift with the least position RMS, or none")
    parser.add_argument("--frame", choices=["auto", "none", "first"], default="auto",
                        help="move the estimate into the reference frame at its first pose: auto (when they start more "
                             "than 5 cm / 0.05 rad apart), none, or first (always)")
    parser.add_argument("--offset-ms", type=finite_float, default=0.0, help="extra shift of the estimate's times, ms")
    parser.add_argument("--max-gap", type=positive_float, default=None, metavar="S",
                        help="leave out estimates inside reference gaps longer than S seconds (default: interpolate across)")
    parser.add_argument("--at-scans", action="store_true",
                        help="compare the estimate interpolated at each scan's utime (odometry: same clock as the lidar), "
                             "placed at the scan's logger timestamp, like a per-scan SLAM pose")
    parser.add_argument("--lidar", metavar="CHANNEL", help="lidar channel for --clock scan (default LIDAR)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")


def run(args: argparse.Namespace) -> int:
    from botlab.evaluation import evaluate_log

    report = evaluate_log(
        args.log,
        reference=args.reference,
        estimate=args.estimate,
        clock=args.clock,
        align=args.align,
        frame=args.frame,
        offset_us=args.offset_ms * 1000.0,
        lidar_channel=args.lidar,
        max_gap_us=float("inf") if args.max_gap is None else args.max_gap * 1e6,
        estimate_at_scans=args.at_scans,
    )
    print(json.dumps(report.to_dict()) if args.json else report.describe())
    return 0
