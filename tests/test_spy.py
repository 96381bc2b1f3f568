"""lcm-spy with botlab's jar (skipped without a JDK), and the terminal view `botlab spy --tui`."""

from __future__ import annotations

import subprocess
import sys

import pytest

from botlab.msgs import java, registry
from botlab.spy import ChannelMonitor, render, summarize

from conftest import REPO

needs_jdk = pytest.mark.skipif(java.java_tools() is None, reason="no JDK (java, javac) on this machine")


@pytest.fixture(scope="module")
def jar(tmp_path_factory):
    return java.build_jar(tmp_path_factory.mktemp("jar") / "botlab_lcmtypes.jar")


def _every_type() -> dict[str, type]:
    """Qualified name -> class, one per .lcm file."""
    names = (f"{p.parent.name}.{p.stem}" for p in java.sources())
    return {name: registry.type_named(name) for name in names}


@needs_jdk
def test_the_jar_holds_every_type_with_its_fingerprint_and_lcm_spy_decodes_a_log_of_them(jar, tmp_path) -> None:
    import zipfile

    from botlab.logs import LogWriter

    types = _every_type()
    assert len(types) == len(java.sources()) >= 35  # the MBot's 35 types plus botlab's own
    classes = {n[:-6].replace("/", ".") for n in zipfile.ZipFile(jar).namelist() if n.endswith(".class")}
    assert set(types) <= classes
    # one log with a message of every type, on a channel named after it, plus LCM's own self-test
    log = tmp_path / "every_type.log"
    writer = LogWriter(log)
    for i, (name, cls) in enumerate(sorted(types.items())):
        writer.write(name, 1_000_000 + i, cls())
    writer.close()
    decoded = java.spy_decodes(str(log), jar)
    for name, cls in types.items():
        events, ok, java_class = decoded[name]
        assert events == ok == 1, (name, decoded[name])
        # lcm-spy finds a class by fingerprint: this one, or a type with the same fingerprint (pose2D_t = odometry_t)
        assert java_class in registry.aliases(cls), (name, java_class)
    fingerprints = java.spy_types(sorted(types), jar)
    for name, cls in types.items():
        fp, found = fingerprints[name]
        assert fp == int.from_bytes(cls._get_packed_fingerprint(), "big"), name
        assert found in registry.aliases(cls)


@needs_jdk
def test_botlab_spy_check_on_the_demo_log(jar) -> None:
    demo = REPO / "logs" / "demo.log"
    if not demo.exists():
        pytest.skip("logs/demo.log is absent (make demo writes it)")
    done = subprocess.run([sys.executable, "-m", "botlab", "spy", "--check", str(demo), "--jar", str(jar)],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "SLAM_MAP" in done.stdout and "LIDAR" in done.stdout


def test_spy_without_java_or_with_a_missing_jar_is_a_clear_error(tmp_path, monkeypatch) -> None:
    from botlab.errors import BotlabError

    monkeypatch.setattr(java, "java_tools", lambda: None)
    with pytest.raises(BotlabError, match="no JDK"):
        java.build_jar(tmp_path / "x.jar")
    with pytest.raises(BotlabError, match="no such jar"):
        java.ensure_jar(tmp_path / "missing.jar")


def test_monitor_counts_rates_and_decodes_the_last_message() -> None:
    from botlab.msgs.mbot_lcm_msgs import lidar_t, pose2D_t

    mon = ChannelMonitor(window_s=1.0)
    for i in range(20):
        pose = pose2D_t()
        pose.utime, pose.x, pose.y, pose.theta = i, 0.5 * i, -1.0, 0.25
        mon.add("SLAM_POSE", pose.encode(), 10.0 + i * 0.1)
    scan = lidar_t()
    scan.num_ranges, scan.ranges, scan.thetas, scan.times, scan.intensities = 4, [1.0, 2, 3, 4], [0, 1, 2, 3], [0] * 4, [0] * 4
    mon.add("LIDAR", scan.encode(), 11.9)
    mon.add("JUNK", b"\x01\x02\x03", 11.9)
    rows = {r.channel: r for r in mon.rows(11.95)}
    assert rows["SLAM_POSE"].count == 20 and rows["SLAM_POSE"].rate_hz == pytest.approx(10.0)
    assert rows["SLAM_POSE"].type_name == "pose2D_t" and "x=9.5" in rows["SLAM_POSE"].summary
    assert rows["LIDAR"].summary.startswith("utime=0 num_ranges=4 ranges=[4: 1, 2, 3, …]")
    assert rows["JUNK"].summary == "(unknown type)" and rows["JUNK"].type_name.startswith("unknown")
    assert len(summarize(scan.encode(), width=20)) == 20

    from rich.console import Console

    console = Console(record=True, width=160)
    console.print(render(list(rows.values())))
    text = console.export_text()
    assert "SLAM_POSE" in text and "pose2D_t" in text and "10.0" in text


def test_botlab_spy_tui_runs_and_exits() -> None:
    done = subprocess.run([sys.executable, "-m", "botlab", "spy", "--tui", "--lcm-url", "memq://", "--duration", "0.5"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "botlab spy" in done.stdout and "nothing yet" in done.stdout
