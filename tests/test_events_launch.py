"""The course events under `botlab launch`: which processes run, with what arguments; bad input is a clear error."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from botlab.cli import launch as launch_cli
from botlab.errors import BotlabError
from botlab.launch.stack import EVENTS, StackConfig, robot_stack, sim_stack


def test_heavy_lift_in_the_simulator_runs_cubes_and_the_behaviour():
    cfg = StackConfig(lcm_url="udpm://239.255.76.67:7667?ttl=0", nodes=EVENTS["heavy-lift"]["nodes"],
                      world="heavy_lift", cubes=3, drop=(0.1, 1.9))
    specs = {s.name: s.argv for s in sim_stack(cfg, Path("/tmp/pty"))}
    assert set(specs) == {"sim", "bridge", "slam", "control", "heavy-lift"}
    assert specs["sim"][-2:] == ["--cubes", "3"]
    assert specs["heavy-lift"][-3:] == ["--drop", "0.1", "1.9"]


def test_speed_run_is_the_explorer_in_the_arena():
    assert EVENTS["speed-run"]["world"] == "arena" and "explore" in EVENTS["speed-run"]["nodes"]


def test_the_sim_drop_zone_is_given_in_slams_map_frame():
    # the heavy_lift world starts the robot at (-1, -1): SLAM's origin
    assert launch_cli._sim_drop_in_map_frame("heavy_lift", EVENTS["heavy-lift"]) == (0.1, 1.9)


def test_heavy_lift_on_a_robot_needs_a_drop_zone():
    parser = argparse.ArgumentParser()
    launch_cli.add_arguments(parser)
    args = parser.parse_args(["robot", "--event", "heavy-lift"])
    with pytest.raises(BotlabError, match="--drop"):
        launch_cli.run(args)
    cfg = StackConfig(lcm_url="udpm://x", nodes=("bridge", "heavy-lift"), drop=(1.0, 2.0))
    names = [s.name for s in robot_stack(cfg)]
    assert "heavy-lift" in names and "bridge" in names and "explore" not in names
    with pytest.raises(BotlabError, match="unknown node"):
        robot_stack(StackConfig(lcm_url="udpm://x", nodes=("bridge", "lifter")))


@pytest.mark.parametrize("argv, message", [
    (["demo", "heavy-lift", "--cubes", "9"], "--cubes must be 1 to 4"),
    (["demo", "heavy-lift", "--direct-drive"], "drives through the bridge"),
    (["heavy-lift", "--cubes", "0"], "--cubes must be at least 1"),
])
def test_bad_event_arguments_are_clear_errors(argv, message, capsys):
    from botlab.cli import main

    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_teleop_without_a_terminal_is_a_clear_error(capsys):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "botlab", "teleop", "--lcm-url", "memq://"], stdin=subprocess.DEVNULL,
                       capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1], timeout=60)
    assert r.returncode == 2 and "needs a terminal" in r.stderr
