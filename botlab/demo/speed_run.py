"""`botlab demo speed-run`: the Speed Run event: map the arena and return to the start, as fast as it goes.

The same whole stack as `botlab demo` (full SLAM, explorer, pure pursuit, through the
bridge and the virtual board), in the arena world; scored on ground truth: the share
of the arena's reachable free area mapped, the return-home error and the time.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from collections.abc import Callable

from botlab.demo.run import DemoParams, DemoResult, run_demo

SPEED_RUN = replace(DemoParams(), world="arena", max_sim_s=900.0)


def run_speed_run(params: DemoParams, out_dir: Path, progress: Callable[[str], None] | None = None,
                  watch=None) -> DemoResult:
    return run_demo(params, out_dir, progress, stem="speed_run", watch=watch)


def speed_run_summary(result: DemoResult) -> str:
    """The demo's summary, led by the event's score line."""
    ok = result.completed and not result.collided
    head = (f"speed run: {'done' if ok else 'NOT done'} in {result.sim_s:.1f} s simulated; "
            f"{100 * result.mapped_fraction:.1f} % of the arena mapped, home within {100 * result.home_error_m:.1f} cm")
    return head + "\n" + result.summary()
