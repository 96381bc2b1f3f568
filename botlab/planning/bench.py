"""`botlab bench plan`: A* time per map on the shared cases, botlab against the C++ pyastar2d on one cost grid.

For each map of the A* cases (should-exist cases), in one run:
  * botlab plan: the full plan (A* under botlab's cost, pruning, headings), as `botlab plan test` times it;
  * the same-grid race: pyastar2d charges the weight of the cell entered for every move,
    straight or diagonal, so both planners search one float32 grid of integer weights
    (10 x botlab's cost per meter, rounded; forbidden cells +inf) with that move cost:
    botlab's kernel (diag factor 1, admissible octile/Chebyshev heuristic) and pyastar2d
    (allow_diagonal=True), through its public astar_path and through its core call
    without the wrapper's per-call grid check and copy. Both paths are re-costed in
    float64 by one function: equal costs (within 1e-6) mean the same optimum.
Then frontier detection and ranking on a 400 x 400 grid.
Timed runs follow a warm-up; means are of `--repeats` plans per case, interleaved.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

WEIGHT_SCALE = 10.0  # integer weights: sums are exact in pyastar2d's float32


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from botlab.cli.plan import DEFAULT_CASES

    parser.add_argument("dir", nargs="?", default=str(DEFAULT_CASES), help="folder of <map>.map and <map>_poses.txt")
    parser.add_argument("--repeats", type=int, default=30, help="plans per case and planner (default 30)")
    parser.add_argument("--no-pyastar", action="store_true", help="skip the pyastar2d comparison")
    parser.add_argument("--frontier-repeats", type=int, default=50, help="frontier runs on the 400x400 grid")


def race_weights(planner) -> np.ndarray:
    """float32 weights >= 1 per cell (integers; +inf forbidden) built from the planner's cost per meter."""
    per_meter = planner.cost_flat / planner.mpc
    w = np.full(per_meter.shape, np.inf, np.float32)
    ok = np.isfinite(per_meter)
    w[ok] = np.round(per_meter[ok] * WEIGHT_SCALE).astype(np.float32)
    return w


def _time(fn, repeats):
    out = []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        result = fn()
        out.append((time.perf_counter_ns() - t0) / 1000.0)
    return result, out


def run(args: argparse.Namespace) -> int:
    from botlab.errors import BotlabError
    from botlab.planning import harness
    from botlab.planning import search_kernels as kern
    from botlab.planning.astar import Planner, cell_path_cost, warm_up
    from botlab.planning.mapio import load_map
    from botlab.planning.params import PlannerParams

    pyastar = None
    if not args.no_pyastar:
        try:
            import pyastar2d
            import pyastar2d.astar as pyastar_core

            pyastar = pyastar2d
        except ImportError:
            raise BotlabError("pyastar2d is not installed (pip install pyastar2d), or pass --no-pyastar") from None
    if args.repeats < 1:
        raise BotlabError("--repeats must be at least 1")
    jit_s = warm_up()
    print(f"kernel warm-up (numba compile or cache load): {jit_s * 1000:.0f} ms", file=sys.stderr)
    params = PlannerParams()
    header = (f"{'map':<8}{'cases':>6}{'botlab plan':>13}{'botlab':>10}{'pyastar2d':>11}{'pyastar2d':>11}"
              f"{'speed-up':>10}{'max |cost diff|':>17}")
    sub = (f"{'':<8}{'':>6}{'mean us':>13}{'race us':>10}{'api us':>11}{'core us':>11}{'vs core':>10}{'':>17}")
    print("A* on the shared cases (should-exist cases; means in microseconds)")
    print(header)
    print(sub)
    all_ok = True
    for name, map_path, poses_path in harness.find_maps(args.dir):
        grid = load_map(map_path)
        cases = [c for c in harness.read_cases(poses_path) if c.should_exist]
        if not cases:
            continue
        planner = Planner(grid, params)
        w = race_weights(planner)
        w_flat = np.ascontiguousarray(w.astype(np.float64))
        w_padded = kern.pad_grid(w.reshape(planner.height, planner.width).astype(np.float64))
        h_scale = float(w[np.isfinite(w)].min())
        w2d = w.reshape(planner.height, planner.width)
        work = planner._work
        plan_times, ours_times, api_times, core_times = [], [], [], []
        max_diff = 0.0
        for c in cases:
            s = planner.dgrid.world_to_cell(*c.start)
            g = planner.dgrid.world_to_cell(*c.goal)
            si, gi = s[1] * planner.width + s[0], g[1] * planner.width + g[0]

            sp, gp = planner.padded_index(*s), planner.padded_index(*g)

            def ours():
                cost, _ = kern.astar(w_padded, planner.pw, sp, gp, 1.0, h_scale, work.g, work.parent, work.pos,
                                     work.stamp, work.next_gen(), work.keys, work.items)
                return cost, kern.trace_back(work.parent, gp, planner.pw)

            ours()
            for _ in range(args.repeats):
                _, t = _time(lambda: planner.plan(c.start, c.goal), 1)
                plan_times += t
                (cost, cells), t = _time(ours, 1)
                ours_times += t
                if pyastar is not None:
                    path_api, t = _time(lambda: pyastar.astar_path(w2d, (s[1], s[0]), (g[1], g[0]), allow_diagonal=True), 1)
                    api_times += t
                    _, t = _time(lambda: pyastar_core.astar(w, planner.height, planner.width, si, gi, True, 0), 1)
                    core_times += t
            if pyastar is not None:
                if path_api is None:
                    print(f"  {name} line {c.line}: pyastar2d found no path", file=sys.stderr)
                    all_ok = False
                    continue
                theirs = np.asarray(path_api)[:, ::-1]  # (i, j) = (y, x) -> (x, y)
                c_ours = cell_path_cost(w_flat, planner.width, cells, 1.0)
                c_theirs = cell_path_cost(w_flat, planner.width, theirs, 1.0)
                if not (math.isfinite(c_ours) and math.isfinite(c_theirs)):
                    all_ok = False
                max_diff = max(max_diff, abs(c_ours - c_theirs), abs(c_ours - cost))
        plan_mean = float(np.mean(plan_times))
        ours_mean = float(np.mean(ours_times))
        if pyastar is not None:
            api_mean, core_mean = float(np.mean(api_times)), float(np.mean(core_times))
            speed = core_mean / ours_mean
            all_ok &= max_diff <= 1e-6 and ours_mean <= core_mean and plan_mean < 2000
            print(f"{name:<8}{len(cases):>6}{plan_mean:>13.1f}{ours_mean:>10.1f}{api_mean:>11.1f}{core_mean:>11.1f}"
                  f"{speed:>9.2f}x{max_diff:>17.2e}")
        else:
            all_ok &= plan_mean < 2000
            print(f"{name:<8}{len(cases):>6}{plan_mean:>13.1f}{ours_mean:>10.1f}{'-':>11}{'-':>11}{'-':>10}{'-':>17}")
    print("(botlab plan: full plan with botlab's cost incl. pruning; race: both planners on one integer weight grid)")
    _bench_frontiers(args)
    return 0 if all_ok else 1


def synthetic_exploration_grid(size: int = 400, seed: int = 0):
    """A size x size grid at 0.05 m that looks mid-exploration: rooms and walls, a known disc around the robot."""
    from botlab.maps.grid import OccupancyGrid

    rng = np.random.default_rng(seed)
    cells = np.zeros((size, size), np.int8)
    truth = np.full((size, size), -100, np.int8)
    truth[[0, -1], :] = 100
    truth[:, [0, -1]] = 100
    for k in range(40, size, 80):  # a grid of rooms with doors
        truth[k, :] = 100
        truth[:, k] = 100
    for k in range(40, size, 80):
        for m in range(0, size, 80):
            d = int(rng.integers(m + 10, m + 60))
            truth[k, d:d + 12] = -100
            d = int(rng.integers(m + 10, m + 60))
            truth[d:d + 12, k] = -100
    yy, xx = np.mgrid[0:size, 0:size]
    known = (xx - size / 2) ** 2 + (yy - size / 2) ** 2 < (0.35 * size) ** 2
    cells[known] = truth[known]
    grid = OccupancyGrid(cells, -size * 0.025, -size * 0.025, 0.05)
    return grid


def _bench_frontiers(args) -> None:
    try:
        from botlab.planning.frontiers import find_frontiers
    except ImportError:
        return
    from botlab.planning.params import FrontierParams, PlannerParams

    grid = synthetic_exploration_grid()
    robot = (0.3, 0.3)
    find_frontiers(grid, robot, PlannerParams(), FrontierParams())
    times = []
    result = None
    for _ in range(max(1, args.frontier_repeats)):
        t0 = time.perf_counter_ns()
        result = find_frontiers(grid, robot, PlannerParams(), FrontierParams())
        times.append((time.perf_counter_ns() - t0) / 1000.0)
    t = np.asarray(times)
    counts = grid.counts() if hasattr(grid, "counts") else {}
    print(f"\nfrontiers on a 400 x 400 grid ({counts.get('free', 0)} free, {counts.get('occupied', 0)} occupied cells): "
          f"{len(result.frontiers)} frontiers ranked, {result.reachable_cells} cells swept; "
          f"detection + ranking mean {t.mean():.0f} us, median {np.median(t):.0f} us, min {t.min():.0f} us "
          f"(distances {result.timing_us.get('distances', 0):.0f}, detect {result.timing_us.get('detect', 0):.0f}, "
          f"sweep {result.timing_us.get('sweep', 0):.0f} us in the last run)")
