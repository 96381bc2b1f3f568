"""Simulator physics: motor steady state is the stated feed-forward, dead band, encoders, collisions, slip."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from botlab.sim.physics import (LEFT_MOTOR, RIGHT_MOTOR, TICKS_PER_REV, DiffDrivePhysics, MotorModel,
                                PhysicsParams, SlipParams)
from botlab.sim.world import load_world


@pytest.mark.parametrize("params", [LEFT_MOTOR, RIGHT_MOTOR], ids=["left", "right"])
@pytest.mark.parametrize("duty", [0.15, 0.4, 0.8, 1.0, -0.2, -0.6, -1.0])
def test_steady_state_equals_feedforward(params, duty):
    motor = MotorModel(params)
    for _ in range(3000):  # 6 s at 2 ms: many time constants
        motor.step(duty, 0.002)
    ff = motor.feedforward()
    assert motor.omega != 0.0 and math.copysign(1, motor.omega) == math.copysign(1, duty)
    assert ff.duty(motor.omega) == pytest.approx(duty, abs=1e-9)
    assert motor.omega == pytest.approx(motor.steady_speed(duty), rel=1e-9)


def test_feedforward_like_table_ii_and_wheels_differ():
    left, right = LEFT_MOTOR.feedforward(), RIGHT_MOTOR.feedforward()
    for ff in (left, right):
        assert 0.06 < ff.pos_slope < 0.08 and 0.06 < ff.neg_slope < 0.08
        assert 0.04 < ff.pos_intercept < 0.08 and -0.08 < ff.neg_intercept < -0.04
    assert left != right
    assert left.pos_slope == pytest.approx(0.0769) and right.neg_intercept == pytest.approx(-0.0446)


def test_dead_band_and_stiction():
    motor = MotorModel(LEFT_MOTOR)
    start_fwd, _ = LEFT_MOTOR.dead_band()
    for _ in range(500):
        motor.step(0.98 * start_fwd, 0.002)
    assert motor.omega == 0.0  # below breakaway: stuck
    for _ in range(500):
        motor.step(1.05 * start_fwd, 0.002)
    assert motor.omega > 0.0
    # once turning, duty between the coulomb intercept and breakaway keeps it turning (hysteresis)
    between = 0.5 * (LEFT_MOTOR.feedforward().pos_intercept + start_fwd)
    for _ in range(500):
        motor.step(between, 0.002)
    assert motor.omega > 0.0
    for _ in range(500):
        motor.step(0.0, 0.002)
    assert motor.omega == 0.0  # friction brings it to rest, not through zero


def test_first_order_response_time_constant():
    motor = MotorModel(dataclasses.replace(LEFT_MOTOR, electrical_tau=0.0))
    final = motor.steady_speed(0.6)
    tau = LEFT_MOTOR.time_constant()
    dt = 0.0005
    for _ in range(int(round(tau / dt))):
        motor.step(0.6, dt)
    assert motor.omega / final == pytest.approx(1 - math.exp(-1), abs=0.02)


def test_encoder_ticks_are_quantised_wheel_angle():
    world = load_world("arena")
    phys = DiffDrivePhysics(world)
    # ideal wheels: exactly one turn forward for the left wheel, half a turn back for the right
    phys.set_wheel_speeds(2 * math.pi, -math.pi)
    for _ in range(500):
        phys.step(0.002)
    left, right = phys.ticks()
    assert isinstance(left, int) and isinstance(right, int)
    assert abs(left - TICKS_PER_REV) <= 1 and abs(right + TICKS_PER_REV // 2) <= 1
    scale = TICKS_PER_REV / (2 * math.pi)
    assert (left, right) == (math.floor(phys.wheel_angle[0] * scale), math.floor(phys.wheel_angle[1] * scale))


def test_ideal_straight_and_turn_kinematics():
    phys = DiffDrivePhysics(load_world("arena"))
    r = phys.params.wheel_radius
    phys.set_wheel_speeds(0.5 / r, 0.5 / r)  # 0.5 m/s
    for _ in range(1000):  # 2 s
        phys.step(0.002)
    assert phys.true_pose.x == pytest.approx(1.0, abs=1e-9) and abs(phys.true_pose.y) < 1e-9
    wheel = math.pi / 2 * phys.params.half_wheel_base / r  # a quarter turn in 1 s
    phys.set_wheel_speeds(-wheel, wheel)
    for _ in range(500):
        phys.step(0.002)
    assert phys.true_pose.theta == pytest.approx(math.pi / 2, abs=1e-9)
    assert phys.true_pose.x == pytest.approx(1.0, abs=1e-9)


def test_wall_stops_robot_and_is_counted():
    phys = DiffDrivePhysics(load_world("empty"))  # walls at +-2 m
    phys.set_wheel_speeds(6.0, 6.0)  # 0.25 m/s straight at the +x wall
    for _ in range(5000):
        phys.step(0.002)
    x = phys.true_pose.x
    assert 2.0 - phys.params.robot_radius - 0.01 < x < 2.0 - phys.params.robot_radius + 1e-9
    assert phys.collisions == 1 and phys.blocked_steps > 100
    assert np.all(phys.omega > 0)  # the wheels keep spinning against the wall
    # backing off is allowed
    phys.set_wheel_speeds(-6.0, -6.0)
    for _ in range(500):
        phys.step(0.002)
    assert phys.true_pose.x < x - 0.2


def test_slip_events_seeded_and_break_encoder_heading():
    params = PhysicsParams(slip=SlipParams(rate_hz=2.0))
    runs = []
    for _ in range(2):
        phys = DiffDrivePhysics(load_world("arena"), params, np.random.default_rng(7))
        phys.set_wheel_speeds(5.0, 5.0)
        for _ in range(1500):
            phys.step(0.002)
        runs.append((phys.slip_events, phys.true_pose))
    assert runs[0] == runs[1] and runs[0][0] > 0
    # encoders say straight (equal ticks), the slipping wheel turned the robot
    assert abs(runs[0][1].theta) > 0.05


def test_nonfinite_duty_is_zero():
    phys = DiffDrivePhysics(load_world("empty"))
    phys.set_duty(float("nan"), float("inf"))
    assert list(phys.duty) == [0.0, 0.0]
    phys.set_duty(3.0, -3.0)
    assert list(phys.duty) == [1.0, -1.0]


def test_friction_variation_per_seed_and_feedforward_follows():
    params = PhysicsParams(friction_variation=0.05)
    ffs = [DiffDrivePhysics(load_world("empty"), params, np.random.default_rng(s)).feedforward() for s in range(5)]
    assert len(set(ffs)) == 5
    slopes = np.array([ff[0].pos_slope for ff in ffs])
    assert 0.0 < np.std(slopes) / np.mean(slopes) < 0.1
    # the physics really uses the varied motor: its steady state is that robot's feed-forward
    phys = DiffDrivePhysics(load_world("arena"), params, np.random.default_rng(3))
    phys.set_duty(0.5, -0.5)
    for _ in range(3000):
        phys.step(0.002)
    left, right = phys.feedforward()
    assert left.duty(phys.omega[0]) == pytest.approx(0.5, abs=1e-9)
    assert right.duty(phys.omega[1]) == pytest.approx(-0.5, abs=1e-9)
    assert DiffDrivePhysics(load_world("empty")).feedforward() == (LEFT_MOTOR.feedforward(), RIGHT_MOTOR.feedforward())
