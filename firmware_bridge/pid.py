"""Discrete PID with a filtered derivative and a clamped integrator, and a first-order low-pass.

Both are stepped with the measured step time (the encoder frame's delta_time), so
they behave the same whatever rate the board sends at. Scalar and tiny: run once
per encoder frame, so plain Python (no kernel needed).
"""

from __future__ import annotations

import math

from firmware_bridge.params import PidGains


class Pid:
    """u = kp e + ki integral(e) + kd s/(Tf s + 1) e, backward Euler; Tf = tf_periods * dt."""

    def __init__(self, gains: PidGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # ki * integral(e), already in output units
        self.derivative = 0.0
        self.prev_error: float | None = None

    def step(self, error: float, dt: float) -> float:
        g = self.gains
        if dt <= 0.0 or not math.isfinite(error):
            return g.kp * error if math.isfinite(error) else 0.0
        if g.ki != 0.0:
            lim = abs(g.integrator_limit)
            self.integral = min(lim, max(-lim, self.integral + g.ki * error * dt))
        if g.kd != 0.0 and self.prev_error is not None:
            tf = g.tf_periods * dt
            self.derivative = (tf * self.derivative + g.kd * (error - self.prev_error)) / (tf + dt)
        self.prev_error = error
        return g.kp * error + self.integral + self.derivative


class LowPass:
    """First-order low-pass y' = (x - y) / tau, tau = 1 / (2 pi cutoff), exact for a held input."""

    def __init__(self, cutoff_hz: float, initial: float = 0.0):
        self.cutoff_hz = cutoff_hz
        self.value = initial

    def reset(self, value: float = 0.0) -> None:
        self.value = value

    def step(self, x: float, dt: float) -> float:
        if self.cutoff_hz <= 0.0:
            self.value = x
        elif dt > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            self.value += alpha * (x - self.value)
        return self.value
