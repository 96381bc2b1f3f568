"""Benchmarks that print their numbers: `botlab bench slam`, `botlab bench plan`.

Each benchmark lives beside the code it measures (botlab.<area>.bench) with the
usual add_arguments/run pair; speed targets are judged from these printed ratios,
never from timed tests.
"""

from __future__ import annotations

import argparse
import importlib

BENCHES = {
    "slam": ("botlab.slam.bench", "SLAM update time vs particle count, mapping, replay speed, start-up"),
    "plan": ("botlab.planning.bench", "A* time per map against pyastar2d on the same cost grid"),
    "control": ("botlab.control.bench", "cost of one controller update"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="<bench>", required=True)
    for name, (module_name, help_text) in BENCHES.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and module_name.startswith(exc.name):
                continue  # that area has no bench yet
            raise
        cmd = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(cmd)
        cmd.set_defaults(_bench_run=module.run)


def run(args: argparse.Namespace) -> int:
    return int(args._bench_run(args) or 0)
