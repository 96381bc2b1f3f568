"""Benchmarks that print their numbers: `botlab bench slam|plan|control|logs|sim`.

Each benchmark is a module of botlab.bench (botlab.bench.<name>) with the usual
add_arguments/run pair, and is imported only when it runs (its kernels pull in
numba); benchmarks never live inside the algorithm packages. Speed targets are judged from these printed ratios, never from timed tests.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util

_ALL_BENCHES = {
    "slam": ("botlab.bench.slam", "SLAM update time vs particle count, mapping, replay speed, start-up"),
    "plan": ("botlab.bench.plan", "A* time per map against pyastar2d on the same cost grid; frontiers"),
    "control": ("botlab.bench.control", "cost of one controller update"),
    "logs": ("botlab.bench.logs", "log reading/decoding and .map I/O speed"),
    "sim": ("botlab.bench.sim", "simulator speed vs real time, raycast and clearance rates"),
    "vision": ("botlab.bench.vision", "AprilTag detection: recall, corner error and time against the usual detectors"),
    "gui": ("botlab.bench.gui", "web GUI: frames per second, latency, socket bytes"),
    "export": ("botlab.bench.export", "log export speed (MCAP, TUM)"),
    "datasets": ("botlab.bench.datasets", "SLAM on real-world datasets: relations metric and replay speed"),
    "eval": ("botlab.bench.eval", "batch evaluation: jobs per hour per core, local pool against Ray"),
    "soak": ("botlab.bench.soak", "memory of a 30-minute simulated run: RSS per minute, growth after warm-up"),
}


def _exists(module_name: str) -> bool:
    try:
        return importlib.util.find_spec(module_name) is not None
    except ModuleNotFoundError:
        return False


# Only the benchmarks whose module is built.
BENCHES = {name: entry for name, entry in _ALL_BENCHES.items() if _exists(entry[0])}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = "benches:\n" + "\n".join(f"  {name:<8} {text}" for name, (_, text) in BENCHES.items())
    parser.add_argument("bench", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument("bench_args", nargs=argparse.REMAINDER, help="its own options (see botlab bench NAME --help)")


def run(args: argparse.Namespace) -> int:
    module_name, help_text = BENCHES[args.bench]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"botlab bench {args.bench}", description=module.__doc__ or help_text,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    module.add_arguments(parser)
    return int(module.run(parser.parse_args(args.bench_args)) or 0)
