"""The acceptance checks of `botlab control --sim` on the maze: what a controller run must show to pass.

Kept apart from the command: the command runs the simulation and prints; these figures are the targets.
"""

from __future__ import annotations

from botlab.robot import MBOT

ROBOT_RADIUS = MBOT.radius  # m, the MBot's footprint, for the clearance check
MIN_SPEEDUP = 1.5  # pure pursuit vs RTR on the maze route
MAX_CROSS_TRACK_RMS = 0.05  # m


def maze_verdict(results, robot_radius: float = ROBOT_RADIUS) -> int:
    """Print each check's verdict (clearance against `robot_radius`, --config's [robot]); 0 when all passed, else 1."""
    by = {r.controller: r for r in results}
    ok = True
    for r in results:
        if r.completion_time is None:
            print(f"FAIL: {r.controller} did not complete")
            ok = False
        elif not r.min_clearance > robot_radius:
            print(f"FAIL: {r.controller} came within {r.min_clearance:.3f} m of a wall (robot radius {robot_radius})")
            ok = False
    if "pp" in by and by["pp"].completion_time is not None:
        pp = by["pp"]
        if pp.cross_track_rms >= MAX_CROSS_TRACK_RMS:
            print(f"FAIL: pure pursuit cross-track RMS {pp.cross_track_rms:.3f} m >= {MAX_CROSS_TRACK_RMS}")
            ok = False
        if "rtr" in by and by["rtr"].completion_time is not None:
            speedup = by["rtr"].completion_time / pp.completion_time
            verdict = "ok" if speedup >= MIN_SPEEDUP else "FAIL"
            print(f"{verdict}: pure pursuit is {speedup:.2f}x faster than RTR (wanted >= {MIN_SPEEDUP})")
            ok = ok and speedup >= MIN_SPEEDUP
    if ok:
        print(f"ok: every run completed with clearance above the robot radius ({robot_radius} m)")
    return 0 if ok else 1
