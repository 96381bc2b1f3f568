"""Print the best parameter set of a `botlab eval run` table and write it as a config file.

  botlab eval best sweep_eval/table.csv --metric rms_position_m -o best.toml
  botlab eval best sweep_eval/table.csv --metric rms_position_m --stat worst
  botlab replay LOG --config best.toml

Only parameter sets whose jobs of that kind all succeeded compete. The config has one TOML table
per section ([slam], [planner], ...), read by `botlab replay --config` with its usual checks.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("table", help="table.csv written by botlab eval run")
    p.add_argument("--metric", required=True, help="metric column, e.g. rms_position_m")
    p.add_argument("--stat", choices=["mean", "worst"], default="mean", help="which summary row to rank (default mean)")
    p.add_argument("--kind", help="job kind, when several report the metric")
    direction = p.add_mutually_exclusive_group()
    direction.add_argument("--maximize", action="store_true", help="larger is better (default: the metric's own sense)")
    direction.add_argument("--minimize", action="store_true", help="smaller is better")
    p.add_argument("--output", "-o", metavar="FILE.toml", help="config to write (default: best_METRIC.toml beside TABLE)")


def run(args: argparse.Namespace) -> int:
    from botlab.batch import pick_best, read_csv, write_config

    table = read_csv(args.table)
    maximize = True if args.maximize else (False if args.minimize else None)
    best = pick_best(table, args.metric, args.stat, args.kind, maximize)
    print(f"best: set {best.set}, {best.stat} {best.metric} = {best.value:.6g} over its {best.kind} jobs")
    for key, value in best.params.items():
        print(f"  {key} = {value!r}")
    runner_up = best.ranking[1:4]
    if runner_up:
        print("next: " + ", ".join(f"{s} {v:.6g}" for s, v in runner_up))
    if best.excluded:
        print(f"left out (a job failed): {', '.join(best.excluded)}")
    out = Path(args.output) if args.output else Path(args.table).with_name(f"best_{best.metric}.toml")
    write_config(best, out, args.table)
    print(f"wrote {out}")
    return 0
