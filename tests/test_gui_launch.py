"""`botlab launch sim --gui` as real processes in a private network namespace: the page's socket shows the stack
and drives it."""

from __future__ import annotations

import json
import sys

import pytest

from conftest import REPO, run_in_netns
from gui_launch_probe import WANTED


@pytest.mark.slow
@pytest.mark.netns
def test_launch_sim_with_the_gui_shows_the_stack_and_drives_it() -> None:
    done = run_in_netns([sys.executable, str(REPO / "tests" / "gui_launch_probe.py")], timeout=180, cwd=REPO)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    log = report.pop("launch_log")
    print(json.dumps(report, indent=1))
    assert "error" not in report, log
    kinds = report["kinds"]
    for kind in sorted(WANTED):
        assert kinds.get(kind), (kind, kinds, log)
    assert report.get("gui_drive_seen") == pytest.approx(0.15), log  # the GUI process published on MBOT_VEL_CMD
    assert report["launch_exit_code"] == 0, log
