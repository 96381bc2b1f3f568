"""Numba kernels of the simulated MBot's physics: one motor step and one whole-robot step.

Motor parameters are one row per wheel (see MOTOR_FIELDS); the robot state is plain
arrays. physics_step does, in one call, what a physics tick needs: both motors, the
wheel angles the encoders read, the body motion the slip allows, and the collision
test against the walls (exact clearance to the segments).
"""

from __future__ import annotations

import numba
import numpy as np

from botlab.sim.raycast_kernels import _point_segment_distance

# column order of a motor parameter row
MOTOR_FIELDS = ("torque_per_duty", "back_emf", "viscous_pos", "viscous_neg", "coulomb_pos", "coulomb_neg",
                "static_pos", "static_neg", "inertia", "electrical_tau")


@numba.njit(cache=True)
def motor_step(omega, drive, duty, p, dt):
    """One step of a DC motor + gearbox at the wheel: returns (omega, drive) after dt seconds.

    drive is the duty the motor's current has reached (first-order lag electrical_tau);
    torque = torque_per_duty * drive - back_emf * omega - viscous * omega - coulomb * sign(omega),
    and a wheel at rest stays at rest until |torque_per_duty * drive| exceeds the static
    friction of that direction. Damping is integrated implicitly (stable for any dt), so the
    steady state is exactly duty = (back_emf + viscous) / torque_per_duty * omega + coulomb / torque_per_duty.
    """
    k_u = p[0]
    k_b = p[1]
    tau_e = p[9]
    if tau_e > 0.0:
        drive += (duty - drive) * (1.0 - np.exp(-dt / tau_e))
    else:
        drive = duty
    torque = k_u * drive
    if omega == 0.0:
        if torque > p[6]:
            direction = 1.0
        elif torque < -p[7]:
            direction = -1.0
        else:
            return 0.0, drive
    else:
        direction = 1.0 if omega > 0.0 else -1.0
    if direction > 0.0:
        viscous = p[2]
        coulomb = p[4]
    else:
        viscous = p[3]
        coulomb = p[5]
    inertia = p[8]
    new = (inertia * omega + dt * (torque - direction * coulomb)) / (inertia + dt * (k_b + viscous))
    if new * direction <= 0.0:
        new = 0.0  # friction stopped it within the step: it sticks until the torque beats static friction
    return new, drive


@numba.njit(cache=True)
def clearance(x, y, segments):
    best = np.inf
    for j in range(segments.shape[0]):
        d = _point_segment_distance(x, y, segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3])
        if d < best:
            best = d
    return best


@numba.njit(cache=True)
def physics_step(pose, omega, drive, wheel_angle, duty, motors, ideal, ground_factor,
                 wheel_radius, half_base, robot_radius, segments, dt):
    """Advance the robot by dt; arrays are updated in place. Returns (collided, v, w) of the body.

    pose (3,) x y theta; omega, drive, wheel_angle, duty, ground_factor (2,) left/right;
    motors (2, 10) rows of MOTOR_FIELDS. ideal >= 0: wheels turn at `duty` rad/s exactly (a
    kinematic robot, no motors). ground_factor < 1 is a slipping wheel: the floor gets that
    fraction of its rim speed. A step that would bring the robot (a disk) closer than
    robot_radius to a wall and nearer than it was is refused: the body stays, the wheels spin.
    """
    for k in range(2):
        if ideal > 0:
            omega[k] = duty[k]
            drive[k] = 0.0
        else:
            omega[k], drive[k] = motor_step(omega[k], drive[k], duty[k], motors[k], dt)
        wheel_angle[k] += omega[k] * dt
    vl = wheel_radius * omega[0] * ground_factor[0]
    vr = wheel_radius * omega[1] * ground_factor[1]
    v = 0.5 * (vl + vr)
    w = (vr - vl) / (2.0 * half_base)
    x = pose[0]
    y = pose[1]
    th = pose[2]
    if abs(w) > 1e-9:
        nx = x + v / w * (np.sin(th + w * dt) - np.sin(th))
        ny = y - v / w * (np.cos(th + w * dt) - np.cos(th))
    else:
        nx = x + v * dt * np.cos(th + 0.5 * w * dt)
        ny = y + v * dt * np.sin(th + 0.5 * w * dt)
    nth = th + w * dt
    nth = (nth + np.pi) % (2.0 * np.pi) - np.pi
    if nx != x or ny != y:
        new_clear = clearance(nx, ny, segments)
        if new_clear < robot_radius and new_clear < clearance(x, y, segments):
            return True, 0.0, 0.0
    pose[0] = nx
    pose[1] = ny
    pose[2] = nth
    return False, v, w
