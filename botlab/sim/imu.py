"""The simulated board's IMU: a z gyro with bias and white noise, gravity, and the board's own heading.

The gyro measures the body's true yaw rate (so it keeps the truth while a wheel slips,
which is what gyrodometry exploits) plus a constant bias and Gaussian noise per sample.
angles_rpy[2] is the board's integration of its own (biased) gyro, like the firmware's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from botlab.msgs.mbot_lcm_msgs import mbot_imu_t

GRAVITY = 9.81


@dataclass(frozen=True)
class ImuParams:
    gyro_bias: float = 0.002         # rad/s added to the z rate (an MPU's typical residual bias)
    gyro_noise_std: float = 0.003    # rad/s per sample
    accel_noise_std: float = 0.02    # m/s^2 per axis and sample
    temperature: float = 30.0        # deg C, reported as is


class ImuModel:
    def __init__(self, params: ImuParams, rng: np.random.Generator):
        self.params = params
        self.rng = rng
        self.heading = 0.0          # integrated measured yaw rate
        self._last_v: float | None = None

    def sample(self, utime: int, v: float, w: float, dt: float) -> mbot_imu_t:
        """One IMU message for body speed v (m/s) and true yaw rate w (rad/s) over the last dt s."""
        p = self.params
        noise = self.rng.normal(0.0, 1.0, size=5)
        gz = w + p.gyro_bias + p.gyro_noise_std * noise[0]
        self.heading = (self.heading + gz * dt + math.pi) % (2 * math.pi) - math.pi
        ax = 0.0 if self._last_v is None or dt <= 0 else (v - self._last_v) / dt
        self._last_v = v
        msg = mbot_imu_t()
        msg.utime = int(utime)
        msg.gyro = [p.gyro_noise_std * noise[1], p.gyro_noise_std * noise[2], gz]
        msg.accel = [ax + p.accel_noise_std * noise[3], v * w + p.accel_noise_std * noise[4], GRAVITY]
        msg.mag = [0.0, 0.0, 0.0]
        msg.angles_rpy = [0.0, 0.0, self.heading]
        half = 0.5 * self.heading
        msg.angles_quat = [math.cos(half), 0.0, 0.0, math.sin(half)]
        msg.temp = p.temperature
        return msg
