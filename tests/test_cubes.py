"""Tagged cubes in the simulator, the ground-truth tag sensor and the MBOT_APRILTAG_ARRAY conversion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.errors import BotlabError
from botlab.lift_geometry import LIFT
from botlab.msgs import registry
from botlab.sim.cubes import FLOOR, Cubes
from botlab.sim.tag_sensor import GroundTruthTagSensor, TagSensorParams
from botlab.sim.world import parse_world
from botlab.tag_messages import observations
from botlab.vision.messages import apriltag_array_msg

WORLD = parse_world("box -2 -2 2 2\nwall 1.0 -0.5 1.0 0.5\nstart 0 0 0\n", "test")
R = 0.1
GRASP = LIFT.fork_base_x + 0.019


def drive(cubes, start, end, theta, height, steps=200):
    for t in np.linspace(0.0, 1.0, steps):
        x = start[0] + t * (end[0] - start[0])
        y = start[1] + t * (end[1] - start[1])
        cubes.update((x, y, theta), height, R)


def lift(cubes, pose, h0, h1, steps=100):
    for h in np.linspace(h0, h1, steps):
        cubes.update(pose, h, R)


def test_body_pushes_a_cube_away():
    cubes = Cubes(WORLD, [1], [(0.0, 0.5)])
    drive(cubes, (0.0, 0.0), (0.0, 0.45), math.pi / 2 + 0.7, 0.05)  # sideways-ish, forks off to the side
    c = cubes.ground_truth()[0]
    assert math.hypot(c.x - 0.0, c.y - 0.45) >= R + 0.019 - 1e-6 and cubes.pushes > 0


def test_pick_up_carry_set_down_and_stack():
    cubes = Cubes(WORLD, [1, 2], [(0.5, 0.0), (-0.5, 0.0)], [0.3, 0.0])
    # forks down, drive in under cube 1: the carriage face squares it on the forks
    drive(cubes, (0.1, 0.0), (0.5 - GRASP + 0.003, 0.0), 0.0, 0.0)
    c = cubes.ground_truth()[0]
    assert abs(math.remainder(c.yaw, math.pi / 2)) < 1e-9
    pose = (0.5 - GRASP + 0.003, 0.0, 0.0)
    lift(cubes, pose, 0.0, 0.06)
    assert cubes.ground_truth()[0].carried and abs(cubes.ground_truth()[0].z - 0.06) < 1e-9
    assert cubes.load_kg == pytest.approx(cubes.params.mass)
    # turn round on the spot, carry it over cube 2 and lower it onto it
    for theta in np.linspace(0.0, math.pi, 100):
        cubes.update((pose[0], 0.0, theta), 0.06, R)
    target = (-0.5 + GRASP, 0.0, math.pi)
    drive(cubes, pose[:2], target[:2], math.pi, 0.06)
    lift(cubes, target, 0.06, 0.036)
    gt = {c.tag_id: c for c in cubes.ground_truth()}
    assert not gt[1].carried and gt[1].on == 2 and abs(gt[1].z - 0.038) < 1e-9
    assert cubes.stack_at(-0.5, 0.0, 0.02) == [2, 1] and cubes.load_kg == 0.0


def test_lifting_the_bottom_cube_lifts_the_stack_and_offcentre_drop_topples():
    cubes = Cubes(WORLD, [1, 2], [(0.5, 0.0), (-0.5, 0.0)])
    i1, i2 = cubes.index_of(1), cubes.index_of(2)
    cubes.on[i1], cubes.z[i1], cubes.x[i1], cubes.y[i1] = i2, 0.038, -0.5, 0.0
    pose = (-0.5 - GRASP, 0.0, 0.0)
    drive(cubes, (-0.9, 0.0), pose[:2], 0.0, 0.0)
    lift(cubes, pose, 0.0, 0.03)
    assert all(c.carried for c in cubes.ground_truth())
    assert cubes.load_kg == pytest.approx(2 * cubes.params.mass)
    # set the bottom one down on the floor: the whole stack comes down with it
    lift(cubes, pose, 0.03, 0.0)
    gt = {c.tag_id: c for c in cubes.ground_truth()}
    assert gt[2].on == FLOOR and gt[1].on == 2 and not gt[1].carried


def test_a_push_into_a_wall_is_refused():
    cubes = Cubes(WORLD, [1], [(0.95, 0.0)])
    drive(cubes, (0.6, 0.0), (0.87, 0.0), 0.0, 0.0)
    assert cubes.ground_truth()[0].x <= 1.0 - 0.019 + 1e-9 and cubes.refused_pushes > 0


def test_bad_cubes_are_clear_errors():
    with pytest.raises(BotlabError, match="distinct"):
        Cubes(WORLD, [1, 1], [(0, 0.5), (0, -0.5)])
    with pytest.raises(BotlabError, match="inside a wall"):
        Cubes(WORLD, [1], [(1.0, 0.0)])
    from botlab.sim.cubes import CubeParams

    with pytest.raises(BotlabError, match="tag"):
        Cubes(WORLD, [1], [(0, 0.5)], params=CubeParams(tag_size=0.05))


def _perfect(**kw):
    return TagSensorParams(dropout=0.0, position_noise=0.0, position_noise_per_m2=0.0, normal_noise=0.0, **kw)


def test_tag_sensor_round_trip_through_the_message():
    cubes = Cubes(WORLD, [3], [(0.6, 0.1)], [0.2])
    sensor = GroundTruthTagSensor(WORLD, cubes, _perfect())
    msg = registry.decode(apriltag_array_msg(7, sensor.observe((0.0, 0.0, 0.0))).encode())
    obs = observations(msg)
    assert msg.utime == 7 and obs
    faces = {(round(t.x, 6), round(t.y, 6)): t.yaw for t in cubes.tag_placements()}
    for o in obs:
        yaw = faces[(round(o.x, 6), round(o.y, 6))]
        assert abs(math.remainder(o.normal_yaw - yaw, 2 * math.pi)) < 1e-6
        assert abs(o.z - 0.019) < 1e-6


def test_tag_sensor_field_of_view_range_and_walls():
    cubes = Cubes(WORLD, [3, 4, 5], [(0.6, 0.0), (1.4, 0.0), (0.0, 0.8)])
    sensor = GroundTruthTagSensor(WORLD, cubes, _perfect())
    seen = {o[0] for o in sensor.observe((0.0, 0.0, 0.0))}
    assert seen == {3}  # 4 is behind the wall at x = 1, 5 is out of the field of view
    seen = {o[0] for o in sensor.observe((0.0, 0.0, math.pi / 2))}
    assert seen == {5}
    far = GroundTruthTagSensor(WORLD, cubes, _perfect(max_range=0.3))
    assert far.observe((0.0, 0.0, 0.0)) == []


def test_malformed_detections_are_skipped():
    T = np.eye(4)
    T[2, 3] = 0.5
    msg = apriltag_array_msg(1, [(1, T)])
    msg.detections[0].pose.angles_rpy = [float("nan"), 0.0, 0.0]
    assert observations(msg) == []
    T[2, 3] = -0.5  # behind the camera
    assert observations(apriltag_array_msg(1, [(1, T)])) == []


def test_cubes_as_tag_placements_for_the_simulated_camera():
    from botlab.sim.cubes import camera_tags

    cubes = Cubes(WORLD, [3], [(0.6, 0.1)], [0.2])
    tags = camera_tags(cubes)
    assert len(tags) == 4 and all(t.tag_id == 3 and t.size == cubes.params.tag_size for t in tags)
    mine = cubes.tag_placements()
    for t, m in zip(tags, mine):
        assert np.allclose(t.pose[:3, 3], (m.x, m.y, m.z))
        assert np.allclose(t.pose[:3, 2], (math.cos(m.yaw), math.sin(m.yaw), 0.0))
