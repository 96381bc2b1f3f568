"""`botlab vision node --sim` as its own process on UDP multicast, in a private network namespace."""

from __future__ import annotations

import json
import os
import sys

import pytest

from conftest import REPO, run_in_netns


@pytest.mark.slow
@pytest.mark.netns
def test_sim_vision_node_publishes_tags_stamped_with_true_pose_times() -> None:
    done = run_in_netns([sys.executable, str(REPO / "tests" / "vision_node_probe.py"), "25"], timeout=120, cwd=REPO,
                        env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    arrays = report["arrays"]
    assert report["exit"] == 0, report["stderr"]
    assert len(arrays) >= 3, report
    first, last = report["sent"]
    for utime, ids in arrays:
        assert first <= utime <= last and (utime - first) % 20_000 == 0  # a TRUE_POSE's utime: the frame time
        assert ids == [1]  # the maze's tag straight ahead of the start pose
    utimes = [u for u, _ in arrays]
    assert utimes == sorted(set(utimes))
    assert "frames in" in report["stderr"]
