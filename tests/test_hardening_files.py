"""Every file case of issue #12: exit 2 with a message naming the cause, and every input byte-identical afterwards."""

from __future__ import annotations

import errno
import hashlib
import os
import shutil
from pathlib import Path

import pytest

from botlab.cli import main

from test_replay import write_log

REPO = Path(__file__).resolve().parents[1]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def run_cli(capsys, *argv) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.err + captured.out


@pytest.fixture(scope="module")
def log_file(tmp_path_factory) -> Path:
    return write_log(tmp_path_factory.mktemp("logs") / "a.log", seconds=1.0)


@pytest.fixture
def files(tmp_path, log_file):
    """A log, a map and their digests; the test checks they are untouched at the end."""
    log = tmp_path / "a.log"
    shutil.copy(log_file, log)
    mp = tmp_path / "p.map"
    shutil.copy(REPO / "maps" / "maze.map", mp)
    inputs = {p: digest(p) for p in (log, mp)}
    yield log, mp, inputs
    for p, d in inputs.items():
        assert p.exists() and digest(p) == d, f"{p} changed"


def _config(tmp_path, text: str | bytes) -> Path:
    p = tmp_path / "c.toml"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


# ---------------------------------------------------------------- destroyed inputs
def test_calibrate_from_log_never_writes_over_its_log(files, capsys):
    log, _, _ = files
    code, err = run_cli(capsys, "calibrate", "--from-log", log, "--output", log)
    assert code == 2 and "is the input" in err


def test_replay_never_writes_over_the_compare_map(files, capsys):
    log, mp, _ = files
    code, err = run_cli(capsys, "replay", log, "--compare-map", mp, "-o", mp.with_suffix(".log"), "-q")
    assert code == 2 and "is the input" in err and "p.map" in err


def test_replay_localization_never_rewrites_its_map(files, capsys):
    log, mp, _ = files
    code, err = run_cli(capsys, "replay", log, "--mode", "localization", "--map", mp, "-o", mp.with_suffix(".log"), "-q")
    assert code == 2 and "is the input" in err


def test_map_convert_keeps_an_unrelated_yaml(files, capsys, tmp_path):
    _, mp, inputs = files
    yaml = tmp_path / "b.yaml"
    yaml.write_text("image: other.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    inputs[yaml] = digest(yaml)
    code, err = run_cli(capsys, "map", "convert", mp, tmp_path / "b.pgm")
    assert code == 2 and "b.yaml exists" in err and not (tmp_path / "b.pgm").exists()
    code, _ = run_cli(capsys, "map", "convert", mp, tmp_path / "c.pgm")  # a new pair is fine
    assert code == 0 and (tmp_path / "c.yaml").exists()


def test_replay_output_that_is_a_directory(files, capsys, tmp_path):
    log, _, _ = files
    out = tmp_path / "outdir"
    out.mkdir()
    code, err = run_cli(capsys, "replay", log, "-o", out, "-q")
    assert code == 2 and "is a directory" in err and not (tmp_path / "outdir.log").exists()


# ---------------------------------------------------------------- configs
@pytest.mark.parametrize("command", [
    ["slam"], ["replay", "{log}", "-q"], ["control"], ["explore"], ["bridge", "--port", "loop://"],
    ["sim", "--write-map", "{tmp}/w.map"], ["calibrate", "--from-log", "{log}", "--no-save"], ["launch", "sim"],
    ["plan", "test"],
])
@pytest.mark.parametrize("case, expected", [
    ("not-utf8", "not UTF-8"), ("directory", "is a directory"), ("missing", "not found"),
    ("scalar-table", "must be a table"), ("inf", "finite number"), ("huge", "out of range"),
])
def test_every_config_cause_is_a_clear_error(files, capsys, tmp_path, command, case, expected):
    log, _, _ = files
    section = {"slam": "slam", "replay": "slam", "control": "controller", "explore": "explorer", "bridge": "bridge",
               "sim": "sim", "calibrate": "calibrate_log", "launch": "controller", "plan": "planner"}[command[0]]
    key = {"slam": "map_width_m", "controller": "max_step", "explorer": "goal_tolerance", "bridge": "timesync_period_s",
           "sim": "lidar_enabled", "calibrate_log": "window_s", "planner": "robot_radius"}[section]
    if case == "directory":
        cfg = tmp_path / "cfgdir"
        cfg.mkdir()
    elif case == "missing":
        cfg = tmp_path / "none.toml"
    elif case == "not-utf8":
        cfg = _config(tmp_path, b"[x]\nname = \"\xff\xfe\"\n")
    elif case == "scalar-table":
        cfg = _config(tmp_path, f"{section} = 3\n")
    elif case == "inf":
        if section == "sim":
            pytest.skip("[sim] has no plain float at the top (its floats are in nested tables)")
        cfg = _config(tmp_path, f"[{section}]\n{key} = inf\n")
    else:
        if section == "sim":
            pytest.skip("[sim] has no plain number at the top")
        cfg = _config(tmp_path, f"[{section}]\n{key} = 1e300\n")
    argv = [a.format(log=log, tmp=tmp_path) for a in command] + ["--config", cfg]
    if command[0] in ("slam", "control", "explore", "bridge", "launch"):
        argv += ["--lcm-url", "memq://"] if command[0] != "launch" else []
    code, err = run_cli(capsys, *argv)
    assert code == 2, err
    assert expected in err, err
    assert "Traceback" not in err


def test_calibration_file_that_is_not_utf8_or_a_directory(files, capsys, tmp_path):
    bad = _config(tmp_path, b"\xff\xfe\x00")
    code, err = run_cli(capsys, "bridge", "--port", "loop://", "--calibration", bad, "--lcm-url", "memq://")
    assert code == 2 and "not UTF-8" in err
    code, err = run_cli(capsys, "bridge", "--port", "loop://", "--calibration", tmp_path, "--lcm-url", "memq://")
    assert code == 2 and "directory" in err


# ---------------------------------------------------------------- outputs
@pytest.fixture
def read_only_dir(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    if os.access(d, os.W_OK):  # root ignores the mode bits: use a path under a file instead
        d.chmod(0o700)
        blocker = tmp_path / "blocker"
        blocker.write_text("a file, not a folder")
        yield blocker
    else:
        yield d
        d.chmod(0o700)


def test_unwritable_outputs_are_refused_before_the_work(files, capsys, tmp_path, read_only_dir):
    log, _, _ = files
    target = read_only_dir / "x"
    code, err = run_cli(capsys, "log", "export", log, "--channel", "ODOMETRY", "-o", target / "o.csv"
                        if read_only_dir.is_file() else read_only_dir / "o.csv")
    assert code == 2 and "--output" in err
    code, err = run_cli(capsys, "demo", "--out", read_only_dir if read_only_dir.is_file() else read_only_dir / "sub")
    assert code == 2 and "--out" in err
    out = read_only_dir / "cal.toml" if not read_only_dir.is_file() else read_only_dir / "cal.toml"
    code, err = run_cli(capsys, "calibrate", "--from-log", log, "--output", out)
    assert code == 2 and "--output" in err
    assert not list(tmp_path.glob("**/*.tmp*"))  # no stray temporary file


def test_demo_out_that_is_a_file_and_nan_numbers(files, capsys, tmp_path):
    log, _, _ = files
    code, err = run_cli(capsys, "demo", "--out", log)
    assert code == 2 and "is a file" in err
    for argv in (["demo", "--max-sim-s", "nan"], ["map", "info", "maps/maze.map", "--meters-per-cell", "-1"],
                 ["map", "info", "maps/maze.map", "--meters-per-cell", "nan"],
                 ["map", "info", "maps/maze.map", "--origin", "nan", "inf"],
                 ["plan", "test", "--robot-radius", "nan"], ["launch", "sim", "--speed", "inf"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert "finite" in err or "greater than 0" in err, err


@pytest.mark.parametrize("command", [["slam"], ["control"], ["explore"], ["launch", "sim"]])
def test_a_garbage_lcm_url(capsys, command):
    code, err = run_cli(capsys, *command, "--lcm-url", "garbage://x")
    assert code == 2 and "garbage://x" in err and "Traceback" not in err


def test_a_full_disk_during_replay_is_a_clear_error(files, capsys, tmp_path, monkeypatch):
    log, _, _ = files
    from botlab.logs import writer as writer_module

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writer_module.LogWriter, "write", full)
    old = tmp_path / "r.log"
    code, err = run_cli(capsys, "replay", log, "-o", old, "-q")
    assert code == 2 and "disk is full" in err
    assert not old.exists() and not list(tmp_path.glob("*.part"))


def test_sim_write_map_honours_config_and_slam_save_map_is_checked_at_start(files, capsys, tmp_path):
    code, err = run_cli(capsys, "sim", "--write-map", tmp_path / "w.map", "--config", tmp_path / "missing.toml")
    assert code == 2 and "not found" in err and not (tmp_path / "w.map").exists()
    code, err = run_cli(capsys, "slam", "--save-map", tmp_path, "--lcm-url", "memq://")
    assert code == 2 and "--save-map" in err and "directory" in err
    _, mp, _ = files
    code, err = run_cli(capsys, "slam", "--mode", "localization", "--map", mp, "--save-map", mp, "--lcm-url", "memq://")
    assert code == 2 and "is the input" in err


def test_the_robot_scripts_keep_lcm_on_the_robot_and_the_board_for_a_group():
    for unit in ("botlab.service", "botlab-bridge.service"):
        text = (REPO / "scripts" / unit).read_text()
        assert "LCM_DEFAULT_URL=udpm://239.255.76.67:7667?ttl=0" in text
    rule = (REPO / "scripts" / "99-mbot-lcm.rules").read_text()
    assert 'MODE="0660"' in rule and "0666" not in rule and 'GROUP="dialout"' in rule
