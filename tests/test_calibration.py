"""PWM calibration: the fit and its refusals, the file, the routine against botlab.sim, and --from-log."""

from __future__ import annotations

import dataclasses
import glob
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_path

from botlab.errors import BotlabError
from botlab.experiments.bridge_sim import OPEN_FLOOR
from botlab.sim.board import BoardParams
from botlab.sim.node import SimulatorNode
from botlab.sim.params import SimParams
from firmware_bridge.calibration import (
    Calibration,
    FitError,
    FitQuality,
    fit_direction,
    fit_line,
    load_calibration,
    save_calibration,
)
from firmware_bridge.calibration_routine import (
    CalibrateParams,
    CalibrationRoutine,
    check_consistency,
    run_routine,
    stats_table,
    summarize,
    to_calibration,
)
from firmware_bridge.fake_board import FakeBoard

REPO = Path(__file__).resolve().parents[1]


def test_fit_line_is_least_squares():
    speed = np.array([1.0, 2.0, 3.0, 4.0])
    duty = 0.07 * speed + 0.05
    f = fit_line(speed, duty)
    assert (f.slope, f.intercept, f.r2) == (pytest.approx(0.07), pytest.approx(0.05), pytest.approx(1.0))
    noisy = duty + np.array([0.01, -0.01, -0.01, 0.01])
    g = fit_line(speed, noisy)
    ref = np.polyfit(speed, noisy, 1)
    assert (g.slope, g.intercept) == (pytest.approx(ref[0]), pytest.approx(ref[1]))


def _ramp(slope=0.07, intercept=0.06, dead=0.08, steps=20, sign=1):
    duty = sign * np.arange(1, steps + 1) / steps
    speed = np.where(np.abs(duty) > dead, (duty - sign * intercept) / slope, 0.0)
    return duty, speed


def test_fit_direction_leaves_out_the_dead_band():
    duty, speed = _ramp()
    f = fit_direction(duty, speed, 1)
    assert f.slope == pytest.approx(0.07) and f.intercept == pytest.approx(0.06) and f.n == 19
    duty, speed = _ramp(sign=-1)
    f = fit_direction(duty, speed, -1)
    assert f.slope == pytest.approx(0.07) and f.intercept == pytest.approx(-0.06)


def test_fit_refusals_say_why():
    duty, speed = _ramp()
    stalled = speed.copy()
    stalled[12:] = 1.0  # the wheel stalls at step 13
    with pytest.raises(FitError, match="not monotonic"):
        fit_direction(duty, stalled, 1)
    with pytest.raises(FitError, match="never turned"):
        fit_direction(duty, np.zeros_like(speed), 1)
    with pytest.raises(FitError, match="never turned"):  # wrong polarity: it turned backward
        fit_direction(duty, -speed, 1)
    curved = np.where(speed > 0, 12 * np.sqrt(speed / speed.max()), 0.0)  # strongly non-linear
    with pytest.raises(FitError, match="R\\^2|residual"):
        fit_direction(duty, curved, 1, FitQuality(min_r2=0.999))
    jitter = speed + np.random.default_rng(0).normal(0, 1.5, speed.shape) * (speed > 0)
    jitter = np.maximum.accumulate(jitter)  # monotonic, but noisy
    with pytest.raises(FitError, match="residual|R\\^2"):
        fit_direction(duty, jitter, 1)
    few = speed.copy()
    few[:17] = 0.0
    with pytest.raises(FitError, match="only 3"):
        fit_direction(duty, few, 1)


def test_calibration_file_round_trip_and_errors(tmp_path):
    cal = Calibration()
    cal.left.pos_slope = 0.0812
    cal.motor_polarity = [1, -1]
    path = tmp_path / "c.toml"
    save_calibration(cal, path, "test")
    assert load_calibration(path) == cal
    bad = tmp_path / "bad.toml"
    bad.write_text("[calibration.left]\npos_slope = 0.1\n")
    with pytest.raises(BotlabError, match="needs finite"):
        load_calibration(bad)
    bad.write_text("[calibration]\nmotor_polarity = [1, 2]\n")
    with pytest.raises(BotlabError, match="motor_polarity"):
        load_calibration(bad)
    bad.write_text("[calibration]\nmotr_polarity = [1, 1]\n")
    with pytest.raises(BotlabError, match="unknown parameter"):
        load_calibration(bad)
    bad.write_text("[calibration\n")
    with pytest.raises(BotlabError):
        load_calibration(bad)


class _NullBus:
    def publish(self, channel, msg):
        pass


def calibrate_in_sim(trials=3, board=None, physics=None, seed=1, pattern="spin"):
    from botlab.sim.world import parse_world

    sp = SimParams(lidar_enabled=False)
    if board is not None:
        sp = dataclasses.replace(sp, board=board)
    if physics is not None:
        sp = dataclasses.replace(sp, physics=physics)
    sim = SimulatorNode(_NullBus(), parse_world(OPEN_FLOOR), sp, seed=seed)
    clock = {"t": 0}

    def pump():
        clock["t"] += sim.tick_us
        sim.on_time(clock["t"])

    routine = CalibrationRoutine(CalibrateParams(trials=trials, pattern=pattern))
    run_routine(sim.board, routine, pump)
    return routine, sim


@pytest.mark.parametrize("pattern", ["spin", "straight"])
def test_calibration_recovers_the_simulators_feed_forward_within_5_percent(pattern, capsys):
    routine, sim = calibrate_in_sim(trials=5, pattern=pattern)
    stats, problems = summarize(routine.trials)
    assert problems == [] and stats.n == 5
    assert check_consistency(stats, routine.params.max_relative_std) == []
    truth = sim.physics.feedforward()
    worst = 0.0
    for wheel in (0, 1):
        t = truth[wheel]
        for key, true in (((wheel, 1, "slope"), t.pos_slope), ((wheel, 1, "intercept"), t.pos_intercept),
                          ((wheel, -1, "slope"), t.neg_slope), ((wheel, -1, "intercept"), t.neg_intercept)):
            rel = abs(stats.mean[key] - true) / abs(true)
            worst = max(worst, rel)
            assert rel < 0.05, (key, stats.mean[key], true)
    assert routine.motor_polarity == [1, 1] and routine.encoder_polarity == [1, 1]
    # The simulated board's clock: 5 trials x 2 ramps x 20 steps x 0.5 s plus rests.
    assert routine.utime / 1e6 == pytest.approx(0.5 + 2 * (1.0 + 1.0) + 5 * 2 * (20 * 0.5 + 1.0), abs=2.0)
    with capsys.disabled():
        print(f"\ncalibration vs simulator truth, pattern {pattern} ({routine.utime / 1e6:.0f} s of board time):")
        print(stats_table(stats))
        for wheel, name in ((0, "L"), (1, "R")):
            t = truth[wheel]
            print(f"  true {name}: + slope {t.pos_slope:.4f} + int {t.pos_intercept:.4f} "
                  f"- slope {t.neg_slope:.4f} - int {t.neg_intercept:.4f}")
        print(f"  worst relative error {100 * worst:.2f} %")


def test_calibration_finds_reversed_motor_and_encoder():
    board = BoardParams(motor_polarity=(1, -1), encoder_polarity=(-1, -1))
    routine, sim = calibrate_in_sim(trials=1, board=board)
    assert routine.polarity_found_by_gyro
    assert routine.motor_polarity == [1, -1]
    # encoder sense = (board sign) so that + means forward: left counts down forward; right counts
    # down forward too (its motor is mirrored but the encoder flag is what the board applies).
    assert routine.encoder_polarity == [-1, -1]
    stats, problems = summarize(routine.trials)
    assert problems == []
    truth = sim.physics.feedforward()
    assert stats.mean[(1, 1, "slope")] == pytest.approx(truth[1].pos_slope, rel=0.05)


class _SaturatingBoard(FakeBoard):
    """A motor that cannot go faster than 6 rad/s (a weak battery): the duty-speed line bends."""

    def steady_speed(self, i, duty):
        return math.copysign(min(6.0, abs(super().steady_speed(i, duty))), duty)


class _BrownoutBoard(FakeBoard):
    """Above 70 % duty the left wheel slows down again (the supply sags): not monotonic."""

    def steady_speed(self, i, duty):
        v = super().steady_speed(i, duty)
        return v * 0.5 if i == 0 and abs(duty) > 0.7 else v


@pytest.mark.parametrize("board_cls, reason", [(_SaturatingBoard, "R\\^2|residual"), (_BrownoutBoard, "monotonic")])
def test_calibration_refuses_a_poor_fit_and_says_why(board_cls, reason):
    import re

    board = board_cls()
    routine = CalibrationRoutine(CalibrateParams(trials=1))
    run_routine(board, routine, lambda: board.advance(0.002))
    stats, problems = summarize(routine.trials)
    assert stats is None and problems
    assert any(re.search(reason, p) for p in problems), problems


def test_calibrated_bridge_uses_the_file(tmp_path):
    routine, sim = calibrate_in_sim(trials=2)
    stats, _ = summarize(routine.trials)
    cal = to_calibration(stats, routine.motor_polarity, routine.encoder_polarity)
    path = tmp_path / "mbot_calibration.toml"
    save_calibration(cal, path)
    from botlab.cli.bridge import load_params

    class Args:
        config = None
        calibration = str(path)
        lowpass_hz = None
        no_feed_forward = False
        no_gyrodometry = False

    params = load_params(Args)
    assert params.calibration.left.pos_slope == pytest.approx(sim.physics.feedforward()[0].pos_slope, rel=0.05)


# ---------------------------------------------------------------- the CLI

def _botlab(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "botlab", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_cli_calibrate_without_a_board_says_so():
    r = _botlab("calibrate", "--port", "/dev/definitely_not_an_mbot")
    assert r.returncode == 2 and "cannot open serial port" in r.stderr and "Traceback" not in r.stderr
    r = _botlab("calibrate", "--port", "loop://", "--trials", "1")  # a port, but nothing answers
    assert r.returncode == 2 and "no encoder frames" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_cli_calibrate_against_botlab_sim_over_a_pty(tmp_path):
    """Two processes: `botlab sim --speed 10` and `botlab calibrate --port <its pty>`, faster than real time."""
    sim = subprocess.Popen([sys.executable, "-m", "botlab", "sim", "--world", "empty", "--no-lidar", "--speed", "10",
                            "--lcm-url", "memq://", "--status", "0"], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        line = sim.stdout.readline()
        assert line.startswith("pty: "), line + sim.stderr.read()
        out = tmp_path / "cal.toml"
        r = _botlab("calibrate", "--port", line.split()[1], "--trials", "2", "--output", str(out), timeout=60)
        assert r.returncode == 0, r.stderr
        assert "+ slope" in r.stdout and "wrote" in r.stderr
        cal = load_calibration(out)
        from botlab.sim.physics import LEFT_MOTOR, RIGHT_MOTOR

        for got, motor in ((cal.left, LEFT_MOTOR), (cal.right, RIGHT_MOTOR)):
            t = motor.feedforward()
            assert got.pos_slope == pytest.approx(t.pos_slope, rel=0.05)
            assert got.neg_slope == pytest.approx(t.neg_slope, rel=0.05)
            assert got.pos_intercept == pytest.approx(t.pos_intercept, rel=0.05)
            assert got.neg_intercept == pytest.approx(t.neg_intercept, rel=0.05)
    finally:
        sim.terminate()
        sim.wait(timeout=10)


def test_cli_calibrate_from_log(tmp_path):
    logs = sorted(glob.glob(str(shared_path("data", "odometry_logs") / "*.log")))
    out = tmp_path / "from_log.toml"
    r = _botlab("calibrate", "--from-log", *logs, "--output", str(out))
    assert r.returncode == 1 and "right -" in r.stderr and "--fill-missing" in r.stderr
    assert not out.exists()  # refused: nothing written
    r = _botlab("calibrate", "--from-log", *logs, "--output", str(out), "--fill-missing")
    assert r.returncode == 0, r.stderr
    cal = load_calibration(out)
    # The F22 robot's motors look like Table II's: slopes 0.06-0.08, intercepts 0.06-0.07.
    for v in (cal.left.pos_slope, cal.left.neg_slope, cal.right.pos_slope):
        assert 0.055 < v < 0.085
    for v in (cal.left.pos_intercept, -cal.left.neg_intercept, cal.right.pos_intercept):
        assert 0.04 < v < 0.09
    assert "kept defaults for: right -" in out.read_text()
    print(r.stdout)


def test_cli_calibrate_from_a_log_without_wheel_ctrl(tmp_path):
    from botlab.logs import LogWriter
    from botlab.msgs.mbot_lcm_msgs import pose2D_t

    path = tmp_path / "x.log"
    with LogWriter(path) as w:
        w.write("MBOT_ODOMETRY", 1, pose2D_t())
    r = _botlab("calibrate", "--from-log", str(path))
    assert r.returncode == 2 and "no MBOT_WHEEL_CTRL" in r.stderr
    r = _botlab("calibrate", "--from-log", str(tmp_path / "missing.log"))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_bridge_config_with_a_partial_calibration_table_is_refused(tmp_path):
    from botlab.cli.bridge import load_params

    cfg = tmp_path / "bridge.toml"
    cfg.write_text("[bridge.calibration.left]\npos_slope = 0.08\n")

    class Args:
        config = str(cfg)
        calibration = None
        lowpass_hz = None
        no_feed_forward = False
        no_gyrodometry = False

    with pytest.raises(BotlabError, match="needs finite"):
        load_params(Args)
