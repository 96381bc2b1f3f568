"""Log mode: play / pause / speed / seek a log into the GUI, through botlab SLAM with --replay, and in the browser."""

from __future__ import annotations

import json
import shutil
import threading
import time
from pathlib import Path

import pytest

from botlab.cli import main
from botlab.gui import commands as cmd
from botlab.gui.params import GuiParams
from botlab.gui.player import LogPlayer
from botlab.gui.session import GuiSession


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory) -> Path:
    from botlab.demo.run import DemoParams, run_demo

    out = tmp_path_factory.mktemp("demo")
    run_demo(DemoParams(max_sim_s=6.0), out)
    return out / "demo.log"


class Events:
    def __init__(self, session):
        self.lines = []
        session.hub.event = lambda text, level="info", client_id=None: self.lines.append((text, level))


def player_for(log, replay=False, **kw):
    session = GuiSession(GuiParams(port=0), mode="log")
    events = Events(session)
    return LogPlayer(session, log, replay=replay, **kw), events


def test_playing_and_seeking_a_log(demo_log):
    player, events = player_for(demo_log)
    assert 5.0 < player.duration < 7.0 and player.profile.name == "F24"
    player.play_until(player.t0 + 3_000_000)
    node = player.gui
    assert node.pose is not None and node.grid is not None and len(node.trail) > 3
    at3 = node.pose
    player.apply(1, cmd.Player("seek", 1.0))
    assert player.pos == player.t0 + 1_000_000
    assert player.gui is not node  # a fresh node: every page starts over
    assert player.gui.pose != at3 and player.gui.grid is not None  # the last map before 1 s, the pose then
    player.apply(1, cmd.Player("pause"))
    assert not player.playing
    player.apply(1, cmd.Player("speed", 4.0))
    assert player.speed == 4.0
    player.apply(1, cmd.Drive(0.2, 0.0))
    assert any("plays a log" in text for text, _ in events.lines)
    player.apply(1, cmd.Player("open", name="nope.log"))
    assert any("no log 'nope.log'" in text for text, _ in events.lines)


def test_replay_runs_the_log_through_botlab_slam(demo_log):
    from botlab.slam.params import SlamParams

    player, _ = player_for(demo_log, replay=True, slam_params=SlamParams(num_particles=100))
    player.play_until(player.t1)
    assert player.slam.stats["scans_processed"] > 20
    node = player.gui
    assert node.pose is not None and node.grid is not None
    reference = json.loads(player.session.hub._snapshot["pose:SLAM_POSE_REFERENCE"])
    assert reference["role"] == "reference"  # the log's own SLAM_POSE, drawn beside botlab's
    assert abs(reference["x"] - node.pose[0]) < 0.1 and abs(reference["y"] - node.pose[1]) < 0.1
    end = node.pose
    player.seek(2.0)  # backwards: SLAM starts again from the log's start
    assert player.slam.stats["scans_processed"] < 20 and player.gui.pose != end


def test_a_truncated_log_plays_up_to_the_break(demo_log, tmp_path):
    broken = tmp_path / "broken.log"
    data = demo_log.read_bytes()
    broken.write_bytes(data[: len(data) // 2] + b"\xff\x00garbage")
    player, events = player_for(broken)
    player.play_until(player.t1)
    assert player.gui.pose is not None
    assert any("breaks at byte" in text for text, _ in events.lines)


def test_the_cli_refuses_what_it_cannot_play(tmp_path, capsys):
    assert main(["gui", "--log", str(tmp_path / "missing.log")]) == 2
    assert "no such log file" in capsys.readouterr().err
    assert main(["gui", "--replay"]) == 2
    assert "needs a log" in capsys.readouterr().err
    empty = tmp_path / "empty.log"
    empty.write_bytes(b"")
    assert main(["gui", "--log", str(empty)]) == 2
    assert "no events" in capsys.readouterr().err


def test_the_page_plays_pauses_and_seeks(demo_log, tmp_path):
    from botlab.bench.gui_harness import chromium_context, chromium_path

    pytest.importorskip("playwright.sync_api")
    if chromium_path() is None:
        pytest.skip("Chromium is absent (/usr/bin/chromium): `make chromium` as root installs it")
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(demo_log, logs / "a.log")
    shutil.copy(demo_log, logs / "b.log")
    session = GuiSession(GuiParams(port=0), mode="log", log_dir=logs)
    player = LogPlayer(session, logs / "a.log", speed=0.5)
    url = session.start()
    runner = threading.Thread(target=player.run, args=(30.0,), daemon=True)
    runner.start()
    try:
        with chromium_context(tmp_path / "profile") as context:
            page = context.new_page()
            page.goto(url)
            page.wait_for_function("botgui.state.player && botgui.state.poses.slam", timeout=20000)
            assert page.locator("#player").is_visible()
            page.click("#play")  # pause
            page.wait_for_function("!botgui.state.player.playing", timeout=5000)
            t_paused = page.evaluate("botgui.state.player.time")
            time.sleep(0.6)
            assert abs(page.evaluate("botgui.state.player.time") - t_paused) < 1e-6
            page.locator("#timeline").fill("800")  # seek to 80 %
            page.wait_for_function("Math.abs(botgui.state.player.time - 0.8 * botgui.state.player.duration) < 0.05",
                                   timeout=5000)
            page.wait_for_function("botgui.state.map !== null", timeout=5000)
            assert page.evaluate("Array.from(document.querySelectorAll('#logs option')).map(o => o.value)") == [
                "a.log", "b.log"]
            page.select_option("#logs", "b.log")
            page.click("#open")
            page.wait_for_function("botgui.state.player.file === 'b.log' && botgui.state.player.playing",
                                   timeout=5000)
            assert not page.locator("#estop").is_visible()  # nothing to drive in log mode
            page.wait_for_function("botgui.state.player.time > 2.0 && botgui.state.map", timeout=10000)
            page.screenshot(path=str(Path(__file__).parent / "artifacts" / "gui_log.png"))
    finally:
        player.stopped = True
        runner.join(5)
        session.stop()


def test_botlab_demo_gui_serves_the_page_while_the_demo_runs(tmp_path):
    import re
    import subprocess
    import sys
    import urllib.request

    from conftest import REPO

    proc = subprocess.Popen([sys.executable, "-m", "botlab", "demo", "--gui", "--gui-port", "0", "--max-sim-s", "2",
                             "--out", str(tmp_path), "--quiet"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stderr:
            found = re.search(r"open (http://127\.0\.0\.1:\d+/)", line)
            if found:
                url = found.group(1)
                break
        assert url, "botlab demo --gui printed no URL"
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200 and b"botgui" in r.read()
        assert proc.wait(120) == 1  # 2 s is too short to complete the exploration: exit 1, outputs written
    finally:
        if proc.poll() is None:
            proc.kill()
    assert (tmp_path / "demo.log").stat().st_size > 0 and (tmp_path / "demo.map").exists()
