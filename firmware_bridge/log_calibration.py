"""Fit the feed-forward model from a recorded log's PWM and wheel-speed channel (MBOT_WHEEL_CTRL).

The F22 logs carry mbot_wheel_ctrl_t (duty and measured speed of each wheel, speeds in
m/s) at ~50 Hz from closed-loop driving, not a ramp. Duty and speed are averaged over
`window_s`; windows where the speed is steady (its standard deviation under
`max_speed_std`) and above the dead band are the steady-state samples of the line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_bridge.calibration import FitError, FitQuality, LineFit, fit_line


@dataclass
class LogFitParams:
    window_s: float = 0.5
    max_speed_std: float = 0.5  # rad/s within a window
    wheel_radius: float = 0.04  # m: the F22 robot of ../shared/data/odometry_logs (the Classic is 0.04185)
    min_samples: int = 20
    quality: FitQuality = field(default_factory=lambda: FitQuality(min_r2=0.85, max_residual=0.08))


def read_wheel_ctrl(paths: list[str | Path]) -> list[np.ndarray]:
    """Per log: rows (utime, pwm L, pwm R, speed L m/s, speed R m/s)."""
    from botlab.errors import BotlabError
    from botlab.logs import iter_messages

    out = []
    for path in paths:
        rows = [(m.utime, m.left_motor_pwm, m.right_motor_pwm, m.left_motor_vel, m.right_motor_vel)
                for _, m in iter_messages(path, channels={"MBOT_WHEEL_CTRL"})]
        if not rows:
            raise BotlabError(f"{path}: no MBOT_WHEEL_CTRL messages (mbot_wheel_ctrl_t); --from-log needs a log "
                              "with the wheel controller's PWM and wheel speeds")
        out.append(np.array(rows, dtype=np.float64))
    return out


def steady_samples(rows: np.ndarray, wheel: int, params: LogFitParams) -> tuple[np.ndarray, np.ndarray]:
    """(mean speed rad/s, mean duty) of each steady window of one log."""
    dt = np.median(np.diff(rows[:, 0])) * 1e-6 if len(rows) > 1 else 0.02
    k = max(2, int(round(params.window_s / max(dt, 1e-3))))
    if len(rows) < k:
        return np.empty(0), np.empty(0)
    kernel = np.ones(k) / k
    duty = rows[:, 1 + wheel]
    speed = rows[:, 3 + wheel] / params.wheel_radius
    ms = np.convolve(speed, kernel, "valid")
    md = np.convolve(duty, kernel, "valid")
    std = np.sqrt(np.maximum(np.convolve(speed ** 2, kernel, "valid") - ms ** 2, 0.0))
    steady = std < params.max_speed_std
    return ms[steady], md[steady]


def fit_from_logs(paths: list[str | Path], params: LogFitParams | None = None) -> dict:
    """(wheel, sign) -> LineFit, or FitError saying why that wheel/direction could not be fitted."""
    params = params or LogFitParams()
    logs = read_wheel_ctrl(paths)
    out: dict = {}
    q = params.quality
    for wheel in (0, 1):
        parts = [steady_samples(r, wheel, params) for r in logs]
        speed = np.concatenate([p[0] for p in parts])
        duty = np.concatenate([p[1] for p in parts])
        for sign in (1, -1):
            name = f"{'left' if wheel == 0 else 'right'} {'+' if sign > 0 else '-'}"
            m = sign * speed > q.min_speed
            if m.sum() < params.min_samples:
                out[(wheel, sign)] = FitError(f"{name}: only {int(m.sum())} steady samples turning that way "
                                              f"in the log(s) (need {params.min_samples})")
                continue
            fit: LineFit = fit_line(speed[m], duty[m])
            if fit.r2 < q.min_r2:
                out[(wheel, sign)] = FitError(f"{name}: poor linear fit: R^2 {fit.r2:.3f} < {q.min_r2}")
            elif fit.max_residual > q.max_residual:
                out[(wheel, sign)] = FitError(f"{name}: residual {fit.max_residual:.3f} duty exceeds {q.max_residual}")
            elif fit.slope <= 0:
                out[(wheel, sign)] = FitError(f"{name}: slope {fit.slope:.4f} is not positive")
            else:
                out[(wheel, sign)] = fit
    return out
