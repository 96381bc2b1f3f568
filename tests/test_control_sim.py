"""Closed loop: the drive square in a kinematic sim, and RTR vs pure pursuit through the maze in botlab.sim."""

from __future__ import annotations

import pytest

from botlab.experiments.routes import maze_tour, square
from botlab.experiments.simrun import run_path


@pytest.mark.parametrize("controller", ["rtr", "pp"])
def test_square_four_loops_in_a_kinematic_sim_completes_with_small_error(controller):
    r = run_path(square(1.0, 4), controller, backend="kinematic", label="square")
    assert r.completion_time is not None and r.controller == controller
    assert r.final_position_error < 0.03 and r.final_heading_error < 0.05
    assert r.cross_track_rms < 0.03 and r.cross_track_max < 0.08  # pure pursuit rounds the corners a little


def _backend():
    """The full chain: simulator board + firmware bridge."""
    return "bridge"


def _maze_pair(ref):
    from botlab.sim import load_world

    world = load_world("maze")
    return [run_path(ref, c, backend=_backend(), world=world, start=tuple(world.start), label="maze")
            for c in ("rtr", "pp")]


def _check_maze(rtr, pp, min_speedup):
    assert rtr.completion_time is not None and pp.completion_time is not None
    assert rtr.completion_time >= min_speedup * pp.completion_time
    assert pp.cross_track_rms < 0.05
    assert rtr.min_clearance > 0.1 and pp.min_clearance > 0.1  # robot radius
    assert pp.final_position_error < 0.03


def test_maze_cell_route_pure_pursuit_is_faster_than_rtr_without_collision():
    """A waypoint per corridor cell: pure pursuit runs near the speed cap, so the ratio is bounded (~1.5)."""
    rtr, pp = _maze_pair(maze_tour())
    _check_maze(rtr, pp, 1.4)
    minimum = 15.2 / 0.3  # path length / speed cap
    assert pp.completion_time < 1.1 * minimum


def test_maze_astar_path_pure_pursuit_is_faster_than_rtr_without_collision():
    from botlab.experiments.astar_route import plan_route
    from botlab.experiments.routes import MAZE_TOUR_XY, with_headings
    from botlab.sim import load_world

    ref = with_headings(plan_route(load_world("maze"), MAZE_TOUR_XY[0], MAZE_TOUR_XY[-1])[:, :2])
    _check_maze(*_maze_pair(ref), 1.5)


@pytest.mark.parametrize("controller", ["rtr", "pp"])
def test_final_heading_lands_inside_the_tolerance_through_the_drive_lag(controller):
    """Through the bridge (its 1 Hz low-pass lags the drive) the robot turns on after a zero command; the final
    rotation steers on the error left after that turn (ControllerNode.coast) and ends inside the heading
    tolerance. Stopping as the heading entered the tolerance ended 3.5-3.8 degrees off (0.061-0.066 rad)."""
    from botlab.control.params import PurePursuitParams

    r = run_path(square(1.0, 1), controller, backend=_backend(), world=_empty(), label="square")
    assert r.completion_time is not None
    assert r.final_heading_error < PurePursuitParams().heading_tolerance  # 0.03 rad, both controllers'


def test_final_turn_steers_on_the_error_left_after_the_coast():
    from botlab.control.limits import final_turn

    assert final_turn(0.5, 0.0, 0.03) == 0.5  # nothing owed: the plain error
    assert final_turn(0.5, 0.2, 0.03) == pytest.approx(0.3)  # 0.2 rad still to come: steer on the rest
    assert final_turn(-0.5, -0.2, 0.03) == pytest.approx(-0.3)
    assert final_turn(0.1, 0.09, 0.03) is None  # the coast lands within half the tolerance: stop
    assert final_turn(0.1, 0.2, 0.03) is None  # it would overshoot: stop now
    assert final_turn(0.02, 0.0, 0.03) == 0.02  # inside the band but not its middle half, at rest: go on
    assert final_turn(0.01, 0.0, 0.03) is None


def test_square_with_odometry_only_in_the_simulator_stays_close():
    """The original checkpoint: dead reckoning on the bridge's (or simulator's) odometry, judged on TRUE_POSE."""
    r = run_path(square(1.0, 1), "rtr", backend=_backend(), world=None if _backend() == "kinematic" else _empty(),
                 pose_source="odometry", label="square")
    assert r.completion_time is not None
    assert r.final_position_error < 0.05 and r.cross_track_rms < 0.03


def _empty():
    from botlab.sim import load_world

    return load_world("empty")


def test_cli_square_sim_prints_figures_and_writes_pngs(tmp_path, capsys):
    from botlab.cli import main

    rc = main(["control", "square", "--sim", "--loops", "1", "--backend", "kinematic", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0 and "xtrack RMS cm" in out and "rtr" in out and "pp" in out
    for name in ("square_rtr.png", "square_pp.png", "square_compare.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_cli_rejects_bad_square_size(capsys):
    from botlab.cli import main

    try:  # refused by argparse (SystemExit 2) or by the command (return 2): either way exit 2, naming --size
        code = main(["control", "square", "--size", "-1", "--sim"])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert "--size" in capsys.readouterr().err


@pytest.mark.parametrize("controller", ["rtr", "pp"])
def test_replanning_every_half_second_completes_smoothly(controller):
    import numpy as np

    from botlab.control.params import ControllerParams
    from botlab.experiments.routes import with_headings

    goal = (2.0, 1.0)

    def replan(pose):  # a path from wherever the robot is, through a fixed waypoint when still before it
        pts = [pose[:2], (1.0, 0.0), goal] if pose[0] < 0.8 else [pose[:2], goal]
        return with_headings(pts)

    params = ControllerParams()
    r = run_path(with_headings([(0.0, 0.0), (1.0, 0.0), goal]), controller, backend="kinematic",
                 replan=replan, replan_period=0.5, params=params)
    assert r.completion_time is not None and r.extra["replans"] >= 4
    assert r.final_position_error < 0.03
    dt = np.diff(r.cmd_times)
    assert np.all(np.abs(np.diff(r.cmd_v)) <= params.max_linear_accel * dt + 1e-6)
    assert np.all(np.abs(np.diff(r.cmd_w)) <= params.max_angular_accel * dt + 1e-6)
