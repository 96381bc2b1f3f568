"""The Heavy Lift behaviour in the simulator: one cube with full SLAM, and the bad cases on ground-truth pose."""

from __future__ import annotations


import pytest

from botlab.demo.heavy_lift import HeavyLiftDemoParams, run_heavy_lift
from botlab.msgs.botlab_msgs import heavy_lift_status_t as S

ONE_CUBE = [(-0.3, -0.7)]


def _run(tmp_path, on_step=None, **kw):
    params = HeavyLiftDemoParams(**{"cubes": 1, "cube_positions": ONE_CUBE, "cube_yaws": [0.4],
                                    "pose_channel": "TRUE_POSE", "max_sim_s": 240.0, **kw})
    return run_heavy_lift(params, tmp_path, write_outputs=False, on_step=on_step)


def _no_wall_contact(r):
    assert r.collisions == 0 and r.min_clearance_m > 0.1 and r.min_fork_clearance_m > 0.0, r.summary()


@pytest.mark.slow
def test_one_cube_with_full_slam(tmp_path):
    params = HeavyLiftDemoParams(cubes=1, cube_positions=ONE_CUBE, cube_yaws=[0.4], max_sim_s=200.0,
                                 particles=300)
    r = run_heavy_lift(params, tmp_path)
    assert r.completed and r.stacked == 1, r.summary() + "\n" + "\n".join(e for _, e in r.events)
    assert r.stack_offset_m < 0.03 and r.sim_s < 120.0
    _no_wall_contact(r)
    for name in ("log", "map", "png"):
        assert r.outputs[name].stat().st_size > 0


@pytest.mark.slow
def test_one_cube_on_a_given_map(tmp_path):
    """`--map`: SLAM localizes on the given map of the world from the first scan (no exploring needed to plan)."""
    from botlab.maps.mapfile import write_map
    from botlab.sim.world import load_world

    given = tmp_path / "given.map"
    write_map(load_world("heavy_lift").rasterize(0.05, unknown_outside=True), given)
    params = HeavyLiftDemoParams(cubes=1, cube_positions=ONE_CUBE, cube_yaws=[0.4], max_sim_s=200.0,
                                 particles=300, map_path=str(given))
    r = run_heavy_lift(params, tmp_path / "out", write_outputs=False)
    assert r.completed and r.stacked == 1, r.summary() + "\n" + "\n".join(e for _, e in r.events)
    _no_wall_contact(r)


def test_the_given_map_puts_slam_in_localization_on_it(tmp_path):
    from botlab.demo.heavy_lift import build_stack
    from botlab.maps.mapfile import write_map
    from botlab.runtime.inprocess import InProcessRuntime
    from botlab.sim.world import load_world
    from botlab.slam.node import SlamMode

    grid = load_world("heavy_lift").rasterize(0.05, unknown_outside=True)
    write_map(grid, tmp_path / "given.map")
    _, _, _, slam, _ = build_stack(InProcessRuntime(), HeavyLiftDemoParams(map_path=str(tmp_path / "given.map")))
    assert slam.core.mode == SlamMode.LOCALIZATION_ONLY and slam.map_path.endswith("given.map")
    assert (slam.core.grid.width, slam.core.grid.height) == (grid.width, grid.height)
    _, _, _, mapping, _ = build_stack(InProcessRuntime(), HeavyLiftDemoParams())
    assert mapping.core.mode == SlamMode.FULL_SLAM


def test_a_cube_pushed_away_mid_approach_is_found_again(tmp_path):
    done = {}

    def push(run):
        if run.behaviour.state == S.STATE_SERVOING and "pushed" not in done:
            done["pushed"] = True
            run.cubes.x[0] += 0.35  # somebody kicks it away
    r = _run(tmp_path, push)
    assert done and r.completed and r.stacked == 1, "\n".join(e for _, e in r.events)
    assert any("pushed away" in e or "moved" in e for _, e in r.events)
    _no_wall_contact(r)


def test_a_tag_that_vanishes_during_the_approach(tmp_path):
    hidden = {"until": None}

    def cover(run):
        if hidden["until"] is None and run.behaviour.state == S.STATE_SERVOING:
            hidden["until"] = run.sim.board.utime + 2_500_000
            original = run.sensor.observe

            def observe(pose):
                shown = original(pose)
                return shown if run.sim.board.utime > hidden["until"] else [d for d in shown if d[0] != 0]
            run.sensor.observe = observe
    r = _run(tmp_path, cover)
    assert r.completed and r.stacked == 1, "\n".join(e for _, e in r.events)
    assert any("vanished during the approach" in e for _, e in r.events)
    _no_wall_contact(r)


def test_a_tag_gone_for_good_stops_with_a_clear_status(tmp_path):
    def cover(run):
        if run.behaviour.state == S.STATE_SERVOING and not getattr(run.sensor, "covered", False):
            run.sensor.covered = True
            original = run.sensor.observe
            run.sensor.observe = lambda pose: [d for d in original(pose) if d[0] != 0]
    r = _run(tmp_path, cover, behaviour={"search_timeout_s": 15.0})
    assert r.final_state == "FAILED" and r.stacked == 0
    assert "0 of 1 cubes stacked" in r.reason and "vanished during the approach (3 attempts)" in r.reason
    _no_wall_contact(r)


def test_an_unreachable_cube_is_given_up_with_the_reason(tmp_path):
    r = _run(tmp_path, cube_positions=[(-1.38, -1.38)], cube_yaws=[0.0], behaviour={"search_timeout_s": 15.0})
    assert r.final_state == "FAILED"
    assert "cube 0 is not reachable" in r.reason, r.reason
    _no_wall_contact(r)


def test_paths_sent_before_the_controller_listens_are_sent_again(tmp_path):
    def deaf_controller(run):
        if run.sim.board.utime < 8_000_000:  # a controller still starting: it drops every path it gets
            run.controller.mode, run.controller.v, run.controller.w = "idle", 0.0, 0.0
    r = _run(tmp_path, deaf_controller)
    assert r.completed and r.stacked == 1, "\n".join(e for _, e in r.events)
    assert any("sending the path again" in e for _, e in r.events)
    assert not any("did not arrive" in e for _, e in r.events)

