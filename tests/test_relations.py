"""The Kuemmerle et al. 2009 relations metric: a hand-computed vector, file formats, matching, and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.cli import main
from botlab.evaluation.relations import (
    Estimate, Relations, RelationsError, read_estimate, read_relations, relations_error,
)
from botlab.logs import LogWriter
from botlab.msgs.mbot_lcm_msgs.pose2D_t import pose2D_t
from conftest import shared_path

# Three estimated poses and two relations, worked by hand:
#   relation 1 -> 2, truth (1.1, 0, 0); estimated (1, 0, 0): error inv(T) E = (-0.1, 0, 0): 0.1 m, 0 rad
#   relation 2 -> 3, truth (0, 1, pi/2 + 0.1); estimated inv((1,0,0)) (1,1,pi/2) = (0, 1, pi/2):
#   error (0, 0, -0.1): 0 m, 0.1 rad.
# Means 0.05 m and 0.05 rad = 2.8648 deg; sample standard deviations 0.070711 m and 4.0514 deg;
# squared: 0.005 m^2 and 5.729578^2 / 2 = 16.41403 deg^2 (sd 0.0070711 m^2 and 23.21295 deg^2).
POSES = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, math.pi / 2]])
TIMES = np.array([1.0, 2.0, 3.0])
REL = Relations(np.array([1.0, 2.0]), np.array([2.0, 3.0]), np.array([[1.1, 0.0, 0.0], [0.0, 1.0, math.pi / 2 + 0.1]]))


def test_hand_computed_vector():
    r = relations_error(Estimate(TIMES, POSES), REL)
    assert r.used == 2 and not r.unmatched
    assert r.translation == pytest.approx([0.1, 0.0], abs=1e-12)
    assert r.rotation == pytest.approx([0.0, 0.1], abs=1e-12)
    assert r.translation_mean_std == pytest.approx((0.05, 0.0707107), abs=1e-6)
    assert r.rotation_mean_std_deg == pytest.approx((2.864789, 4.051423), abs=1e-5)
    sq = relations_error(Estimate(TIMES, POSES), REL, squared=True)
    assert sq.translation_mean_std == pytest.approx((0.005, 0.00707107), abs=1e-7)
    assert sq.rotation_mean_std_deg == pytest.approx((16.414032, 23.212946), abs=1e-5)


def test_error_is_frame_independent():
    """Moving the whole estimate rigidly changes no relative motion, so no error."""
    c, s = math.cos(0.7), math.sin(0.7)
    moved = np.column_stack((3 + c * POSES[:, 0] - s * POSES[:, 1], -2 + s * POSES[:, 0] + c * POSES[:, 1],
                             POSES[:, 2] + 0.7))
    a = relations_error(Estimate(TIMES, POSES), REL)
    b = relations_error(Estimate(TIMES, moved), REL)
    assert b.translation == pytest.approx(a.translation, abs=1e-12) and b.rotation == pytest.approx(a.rotation, abs=1e-12)


def test_nearest_pose_and_unmatched_relations_named():
    rel = Relations(np.array([1.0, 2.0, 50.0]), np.array([2.02, 3.0, 51.0]),
                    np.array([[1.1, 0, 0], [0, 1, math.pi / 2 + 0.1], [1, 0, 0]]))
    r = relations_error(Estimate(TIMES, POSES), rel)
    assert r.used == 2 and len(r.unmatched) == 1 and r.unmatched[0].startswith("relation 3 (50.000000")
    with pytest.raises(RelationsError, match="none of the 1 relations"):
        relations_error(Estimate(TIMES, POSES), Relations(np.array([50.0]), np.array([51.0]), np.zeros((1, 3))))


def _files(tmp_path):
    rel = tmp_path / "r.relations"
    rel.write_text("1 2 1.1 0 0 0 0 0\n2 3 0 1 0 0 0 %r\n" % (math.pi / 2 + 0.1))
    txt = tmp_path / "est.txt"
    txt.write_text("".join(f"{t} {p[0]} {p[1]} {p[2]}\n" for t, p in zip(TIMES, POSES)))
    log = tmp_path / "est.log"
    with LogWriter(log) as w:
        for t, p in zip(TIMES, POSES):
            m = pose2D_t()
            m.utime, m.x, m.y, m.theta = int(t * 1e6), *p
            w.write("SLAM_POSE", int(t * 1e6), m)
    return rel, txt, log


def test_text_log_and_cli_agree(tmp_path, capsys):
    rel, txt, log = _files(tmp_path)
    a = relations_error(read_estimate(txt), read_relations(rel))
    b = relations_error(read_estimate(log), read_relations(rel))
    assert a.translation_mean_std == pytest.approx((0.05, 0.0707107), abs=1e-6)
    assert b.rotation_mean_std_deg == pytest.approx(a.rotation_mean_std_deg, abs=1e-4)  # float32 poses in the log
    assert main(["eval", "relations", str(log), str(rel)]) == 0
    out = capsys.readouterr().out
    assert "translation 0.0500 +- 0.0707 m, rotation 2.865 +- 4.051 deg (2 relations)" in out


@pytest.mark.parametrize("content, message", [
    ("1 2 3\n", "8 fields"),
    ("a b c\n", "line 1: not a line of numbers"),
    ("", "no relation"),
    ("1 2 nan 0 0 0 0 0\n", "non-finite"),
])
def test_bad_relations_exit_2(tmp_path, capsys, content, message):
    _, txt, _ = _files(tmp_path)
    bad = tmp_path / "bad.relations"
    bad.write_text(content)
    assert main(["eval", "relations", str(txt), str(bad)]) == 2
    assert message in capsys.readouterr().err


def test_relations_matching_no_pose_exit_2(tmp_path, capsys):
    _, txt, _ = _files(tmp_path)
    far = tmp_path / "far.relations"
    far.write_text("100 101 1 0 0 0 0 0\n")
    assert main(["eval", "relations", str(txt), str(far)]) == 2
    assert "relation 1 (100.000000 -> 101.000000)" in capsys.readouterr().err
    assert main(["eval", "relations", str(tmp_path / "nope.txt"), str(far)]) == 2


def test_raw_odometry_on_intel_matches_the_published_figure():
    clf = shared_path("data", "carmen", "intel_raw_odometry.clf")
    rel = shared_path("data", "carmen", "intel_90subset.relations")
    if not clf.is_file() or not rel.is_file():
        pytest.skip("shared Intel dataset absent")
    r = relations_error(read_estimate(clf), read_relations(rel))
    assert r.used == 90
    tm, ts = r.translation_mean_std
    rm, rs = r.rotation_mean_std_deg
    assert (round(tm, 2), round(ts, 2), round(rm, 1), round(rs, 1)) == (3.31, 7.42, 17.2, 34.9)
