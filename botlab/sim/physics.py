"""Physics of the simulated MBot Classic: two DC motors that differ left to right, a differential drive, slip, walls.

The motor model is what the bridge's calibration has to discover: duty -> wheel speed
through a first-order electrical lag, back-EMF, viscous and coulomb friction (each per
direction) and a static-friction dead band. Its steady state is exactly linear in speed,
so `MotorModel.feedforward()` gives the true `duty = slope * speed + intercept` per
direction, against which a calibration is judged. The default motors are chosen so that
those coefficients look like the report's Table II (a real MBot).

Conventions: left wheel index 0, right 1; positive duty and positive wheel speed drive
that wheel forward (the robot's +x) on both sides, unless a polarity is set to -1 (then
the board reports and accepts that wheel mirrored, as a real motor wired the other way).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from botlab.geometry import Pose2D
from botlab.robot import MBOT
from botlab.sim import physics_kernels as kern
from botlab.sim.world import World

# MBot Classic (COMPAT.md), from the robot description
WHEEL_RADIUS = MBOT.wheel_radius
HALF_WHEEL_BASE = MBOT.half_wheel_base
TICKS_PER_REV = int(MBOT.ticks_per_rev)  # 48 counts per motor turn x gear ratio 78


class FeedForward(NamedTuple):
    """duty = slope * speed + intercept, for positive and for negative wheel speeds (rad/s)."""

    pos_slope: float
    pos_intercept: float
    neg_slope: float
    neg_intercept: float  # negative, as the report writes it

    def duty(self, speed: float) -> float:
        if speed > 0:
            return self.pos_slope * speed + self.pos_intercept
        if speed < 0:
            return self.neg_slope * speed + self.neg_intercept
        return 0.0


@dataclass(frozen=True)
class MotorParams:
    """One wheel's motor and gearbox, as torques at the wheel (N m, rad/s, kg m^2, s)."""

    torque_per_duty: float = 0.30      # stall torque at duty 1
    back_emf: float = 0.018            # back-EMF torque per rad/s
    viscous_pos: float = 0.00507       # viscous friction per rad/s, turning forward
    viscous_neg: float = 0.00258       # ... turning backward
    coulomb_pos: float = 0.01779       # dry friction torque, turning forward
    coulomb_neg: float = 0.0228        # ... turning backward
    static_ratio: float = 1.25         # breakaway torque / coulomb torque (the dead band)
    inertia: float = 0.0015            # wheel + motor + its share of the robot
    electrical_tau: float = 0.005      # current rise time constant

    def row(self) -> np.ndarray:
        return np.array([self.torque_per_duty, self.back_emf, self.viscous_pos, self.viscous_neg,
                         self.coulomb_pos, self.coulomb_neg, self.static_ratio * self.coulomb_pos,
                         self.static_ratio * self.coulomb_neg, self.inertia, self.electrical_tau])

    def feedforward(self) -> FeedForward:
        k = self.torque_per_duty
        return FeedForward((self.back_emf + self.viscous_pos) / k, self.coulomb_pos / k,
                           (self.back_emf + self.viscous_neg) / k, -self.coulomb_neg / k)

    def dead_band(self) -> tuple[float, float]:
        """The duty a wheel at rest needs to start turning: (forward, backward magnitude)."""
        return (self.static_ratio * self.coulomb_pos / self.torque_per_duty,
                self.static_ratio * self.coulomb_neg / self.torque_per_duty)

    def time_constant(self, direction: int = 1) -> float:
        """Mechanical time constant inertia / (back_emf + viscous) of that direction (s)."""
        return self.inertia / (self.back_emf + (self.viscous_pos if direction >= 0 else self.viscous_neg))


# Left: Table II's left column; right: its right column (slopes 0.0769/0.0686, 0.0671/0.0752).
LEFT_MOTOR = MotorParams()
RIGHT_MOTOR = MotorParams(torque_per_duty=0.32, back_emf=0.018, viscous_pos=0.003472, viscous_neg=0.006064,
                          coulomb_pos=0.017408, coulomb_neg=0.014272, inertia=0.0014)


class MotorModel:
    """One motor with its state, stepped on its own (for tests and calibration checks)."""

    def __init__(self, params: MotorParams):
        self.params = params
        self._row = params.row()
        self.omega = 0.0
        self.drive = 0.0

    def feedforward(self) -> FeedForward:
        """The true feed-forward coefficients of this motor (what calibration should recover)."""
        return self.params.feedforward()

    def step(self, duty: float, dt: float) -> float:
        self.omega, self.drive = kern.motor_step(self.omega, self.drive, float(duty), self._row, float(dt))
        return self.omega

    def steady_speed(self, duty: float) -> float:
        """Wheel speed (rad/s) a constant duty settles at from rest (0 inside the dead band)."""
        p = self.params
        fwd, back = p.dead_band()
        k = p.torque_per_duty
        if duty > fwd:
            return (k * duty - p.coulomb_pos) / (p.back_emf + p.viscous_pos)
        if duty < -back:
            return (k * duty + p.coulomb_neg) / (p.back_emf + p.viscous_neg)
        return 0.0


@dataclass(frozen=True)
class SlipParams:
    """Random wheel-slip events: a wheel's grip drops for a while (off by default)."""

    rate_hz: float = 0.0               # mean events per second (Poisson)
    min_duration: float = 0.1          # s
    max_duration: float = 0.4          # s
    min_grip: float = 0.3              # fraction of rim speed that reaches the floor during a slip
    max_grip: float = 0.7


@dataclass(frozen=True)
class PhysicsParams:
    """The simulated robot: geometry (MBot Classic), motors, slip, body size, physics step."""

    wheel_radius: float = WHEEL_RADIUS
    half_wheel_base: float = HALF_WHEEL_BASE
    robot_radius: float = MBOT.radius  # collision disk (m)
    ticks_per_rev: float = MBOT.ticks_per_rev  # encoder counts per wheel turn
    left_motor: MotorParams = LEFT_MOTOR
    right_motor: MotorParams = RIGHT_MOTOR
    slip: SlipParams = field(default_factory=SlipParams)
    dt_us: int = 2000                  # physics step (500 Hz)
    # relative std of a per-robot random change of every friction coefficient, drawn from the
    # seed (a different floor spot or a worn gearbox per trial); 0 = the motors exactly as given
    friction_variation: float = 0.0


class DiffDrivePhysics:
    """The robot body in a world: set wheel duties, step time, read the true pose and wheel angles."""

    def __init__(self, world: World, params: PhysicsParams | None = None, rng: np.random.Generator | None = None,
                 start: Pose2D | None = None):
        self.world = world
        self.params = params or PhysicsParams()
        self.rng = rng or np.random.default_rng(0)
        p = self.params
        if p.dt_us <= 0:
            from botlab.errors import BotlabError

            raise BotlabError(f"physics dt_us must be positive, got {p.dt_us}")
        self.motor_params = tuple(_vary(m, p.friction_variation, self.rng) for m in (p.left_motor, p.right_motor))
        self.motors = np.ascontiguousarray(np.stack([m.row() for m in self.motor_params]))
        self.pose = np.array(start if start is not None else world.start, dtype=np.float64)
        self.omega = np.zeros(2)
        self.drive = np.zeros(2)
        self.wheel_angle = np.zeros(2)
        self.duty = np.zeros(2)
        self.ground_factor = np.ones(2)
        self.ideal = False                 # True: duty is taken as wheel speed in rad/s (no motors)
        self.v = 0.0
        self.w = 0.0
        self.collisions = 0                # times the robot ran into a wall (rising edges)
        self.blocked_steps = 0             # steps refused because of a wall
        self.slip_events = 0
        self._colliding = False
        self._slip_until = 0.0
        self._time = 0.0

    def set_duty(self, left: float, right: float) -> None:
        self.ideal = False
        self.duty[0] = min(1.0, max(-1.0, float(left))) if math.isfinite(left) else 0.0
        self.duty[1] = min(1.0, max(-1.0, float(right))) if math.isfinite(right) else 0.0

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Ideal wheels: turn at exactly these speeds (rad/s) from the next step on."""
        self.ideal = True
        self.duty[0] = float(left) if math.isfinite(left) else 0.0
        self.duty[1] = float(right) if math.isfinite(right) else 0.0

    def stop(self) -> None:
        self.duty[:] = 0.0

    def step(self, dt: float) -> bool:
        """Advance dt seconds; returns True when a wall stopped the body in this step."""
        self._update_slip(dt)
        p = self.params
        collided, self.v, self.w = kern.physics_step(
            self.pose, self.omega, self.drive, self.wheel_angle, self.duty, self.motors, 1 if self.ideal else 0,
            self.ground_factor, p.wheel_radius, p.half_wheel_base, p.robot_radius, self.world.segments, dt)
        if collided:
            self.blocked_steps += 1
            if not self._colliding:
                self.collisions += 1
        self._colliding = bool(collided)
        self._time += dt
        return bool(collided)

    def _update_slip(self, dt: float) -> None:
        s = self.params.slip
        if self._slip_until and self._time >= self._slip_until:
            self.ground_factor[:] = 1.0
            self._slip_until = 0.0
        if s.rate_hz > 0 and not self._slip_until and self.rng.random() < s.rate_hz * dt:
            wheel = int(self.rng.integers(2))
            self.ground_factor[wheel] = self.rng.uniform(s.min_grip, s.max_grip)
            self._slip_until = self._time + self.rng.uniform(s.min_duration, s.max_duration)
            self.slip_events += 1

    @property
    def true_pose(self) -> Pose2D:
        return Pose2D(float(self.pose[0]), float(self.pose[1]), float(self.pose[2]))

    def feedforward(self) -> tuple[FeedForward, FeedForward]:
        """True (left, right) feed-forward coefficients of this robot's motors (after any variation)."""
        return self.motor_params[0].feedforward(), self.motor_params[1].feedforward()

    def ticks(self) -> tuple[int, int]:
        """Encoder counts of each wheel: quantised (floor) wheel angle, params.ticks_per_rev per turn."""
        scale = self.params.ticks_per_rev / (2.0 * math.pi)
        return (math.floor(self.wheel_angle[0] * scale), math.floor(self.wheel_angle[1] * scale))


def _vary(motor: MotorParams, variation: float, rng: np.random.Generator) -> MotorParams:
    """`motor` with each friction coefficient scaled by 1 + N(0, variation) (itself when 0)."""
    if variation <= 0:
        return motor
    names = ("viscous_pos", "viscous_neg", "coulomb_pos", "coulomb_neg")
    scale = np.clip(1.0 + variation * rng.standard_normal(len(names)), 0.2, 5.0)
    return dataclasses.replace(motor, **{n: getattr(motor, n) * float(k) for n, k in zip(names, scale)})
