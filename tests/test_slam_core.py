"""SlamCore and its parts on synthetic worlds: scans, odometry buffer, action model, mapping,
localization (kidnapped robot, global), full SLAM, modes and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.geometry import angle_diff, compose
from botlab.maps import OccupancyGrid
from botlab.msgs.mbot_lcm_msgs.lidar_t import lidar_t
from botlab.slam.action_model import ActionModel, rtr_motion
from botlab.slam.core import SlamCore
from botlab.slam.odometry_buffer import PoseBuffer
from botlab.slam.params import SlamMode, SlamParams
from botlab.slam.scan import Scan, ScanError

# A 4 m x 3 m room with an L-shaped wall and a box inside: no rotational symmetry.
ROOM = np.array([
    [-2.0, -1.5, 2.0, -1.5], [2.0, -1.5, 2.0, 1.5], [2.0, 1.5, -2.0, 1.5], [-2.0, 1.5, -2.0, -1.5],
    [-1.0, 0.5, -1.0, 1.5], [-1.0, 0.5, -0.4, 0.5],
    [0.8, 0.6, 1.3, 0.6], [1.3, 0.6, 1.3, 1.0], [1.3, 1.0, 0.8, 1.0], [0.8, 1.0, 0.8, 0.6],
])


def raycast(pose, angles, segments=ROOM, max_range=5.0):
    """Exact ranges from pose along robot-frame CCW angles to the nearest segment."""
    x, y, t = pose
    d = np.stack([np.cos(t + angles), np.sin(t + angles)], axis=1)  # (m, 2)
    p, q = segments[:, :2], segments[:, 2:] - segments[:, :2]  # (s, 2)
    denom = d[:, None, 0] * q[None, :, 1] - d[:, None, 1] * q[None, :, 0]
    w = p[None, :, :] - np.array([x, y])[None, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        tr = (w[..., 0] * q[None, :, 1] - w[..., 1] * q[None, :, 0]) / denom
        u = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / denom
    ok = (np.abs(denom) > 1e-12) & (tr > 0) & (u >= 0) & (u <= 1)
    r = np.where(ok, tr, np.inf).min(axis=1)
    return np.minimum(r, max_range)


def room_grid(res=0.05):
    # origin offset by half a cell so that walls run through cell centres (no rasterisation bias)
    grid = OccupancyGrid.empty(5.0, 4.0, res, -2.5 - res / 2, -2.0 - res / 2)
    cx, cy = np.meshgrid(np.arange(grid.width), np.arange(grid.height))
    wx, wy = grid.cell_to_world(cx, cy)
    inside = (np.abs(wx) < 2.0) & (np.abs(wy) < 1.5)
    grid.cells[inside] = -100
    for x0, y0, x1, y1 in ROOM:
        s = np.linspace(0, 1, int(math.hypot(x1 - x0, y1 - y0) / 0.01) + 2)
        gx, gy = grid.world_to_cell(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
        ok = grid.in_bounds(gx, gy)
        grid.cells[gy[ok], gx[ok]] = 100
    return grid


ANGLES = np.linspace(0, 2 * np.pi, 180, endpoint=False)


def make_scan(utime, pose, rng=None, noise=0.005):
    r = raycast(pose, ANGLES)
    if rng is not None:
        r = r + rng.normal(0, noise, r.size)
    return Scan.from_arrays(utime, r, ANGLES, None)


def params(**kw):
    """SlamParams for instantaneous synthetic scans (no synthetic ray-time spreading)."""
    return SlamParams(synthetic_scan_duration_us=0, **kw)


def lidar_msg(ranges, thetas, times=None, utime=1000):
    msg = lidar_t()
    msg.utime = utime
    msg.num_ranges = len(ranges)
    msg.ranges = list(ranges)
    msg.thetas = list(thetas)
    msg.times = list(times) if times is not None else [utime] * len(ranges)
    msg.intensities = [0.0] * len(ranges)
    return msg


# ---------------------------------------------------------------- Scan
def test_scan_clockwise_angles_become_ccw():
    msg = lidar_msg([1.0, 2.0], [0.5, 2 * np.pi - 0.25])
    cw = Scan.from_lidar(msg, clockwise=True)
    np.testing.assert_allclose(cw.angles, [-0.5, 0.25], atol=1e-6)
    ccw = Scan.from_lidar(msg, clockwise=False)
    np.testing.assert_allclose(ccw.angles, [0.5, -0.25], atol=1e-6)
    assert cw.ranges.dtype == np.float64 and cw.times.dtype == np.int64


def test_scan_drops_and_counts_bad_ranges():
    r = [1.0, float("nan"), float("inf"), 0.0, -1.0, 0.05, 2.0, 30.0]
    scan = Scan.from_lidar(lidar_msg(r, np.linspace(0, 1, len(r))), clockwise=False, min_range=0.1, max_range=12.0)
    np.testing.assert_allclose(scan.ranges, [1.0, 2.0])
    assert scan.dropped == {"nonfinite": 2, "nonpositive": 2, "short": 1, "long": 1, "bad_angle": 0}
    assert scan.num_raw == 8 and scan.num_dropped == 6


def test_scan_mismatched_lengths_raise_scan_error():
    msg = lidar_msg([1.0, 2.0, 3.0], [0.0, 1.0])
    msg.num_ranges = 3
    with pytest.raises(ScanError):
        Scan.from_lidar(msg, clockwise=False)
    with pytest.raises(ValueError):  # ScanError is a ValueError
        Scan.from_arrays(0, [1.0, 2.0], [0.0], [0, 0])


# ---------------------------------------------------------------- PoseBuffer
def test_pose_buffer_out_of_order_and_interpolation_across_pi():
    b = PoseBuffer()
    assert b.append(100, 0.0, 0.0, 3.0)
    assert not b.append(100, 9.0, 9.0, 0.0)  # same time: dropped
    assert not b.append(50, 9.0, 9.0, 0.0)  # earlier: dropped
    assert not b.append(150, float("nan"), 0.0, 0.0)
    assert b.append(200, 1.0, 2.0, -3.0)
    assert b.dropped_out_of_order == 2 and b.dropped_invalid == 1 and len(b) == 2
    mid = b.pose_at(150)
    assert mid[0] == pytest.approx(0.5) and mid[1] == pytest.approx(1.0)
    assert abs(angle_diff(mid[2], np.pi)) < 1e-9  # through pi, not through 0
    assert b.covers(100, 200) and not b.covers(99, 200) and not b.covers(100, 201)
    with pytest.raises(LookupError):
        PoseBuffer().pose_at(0)


# ---------------------------------------------------------------- action model
def test_action_model_spread_matches_analytic_variance():
    p = SlamParams()
    am = ActionModel(p)
    am.update((0.0, 0.0, 0.0))
    assert am.update((0.6, 0.3, 0.9))
    m = am.motion
    n = 200_000
    rng = np.random.default_rng(0)
    x, y, t = np.zeros(n), np.zeros(n), np.zeros(n)
    am.apply(x, y, t, rng)
    # distance travelled is |sampled tr|: variance k2 * tr; heading = r1 + r2 + both noises, each with the
    # translation's share k3 * (tr - k3_min_translation)
    from_tr = p.k3 * max(0.0, abs(m.tr) - p.k3_min_translation)
    assert from_tr > 0
    assert np.var(np.hypot(x, y)) == pytest.approx(p.k2 * abs(m.tr), rel=0.03)
    assert np.mean(np.hypot(x, y)) == pytest.approx(math.hypot(0.6, 0.3), rel=0.01)
    assert np.var(t) == pytest.approx(p.k1 * (abs(m.r1) + abs(m.r2)) + 2 * from_tr, rel=0.03)
    assert np.mean(t) == pytest.approx(0.9, abs=0.002)
    # the direction of travel spreads by r1's noise alone
    assert np.var(np.arctan2(y, x)) == pytest.approx(p.k1 * abs(m.r1) + from_tr, rel=0.03)


def test_heading_noise_from_translation_only_past_its_threshold():
    p = SlamParams()
    short = rtr_motion((0.0, 0.0, 0.0), (0.04, 0.0, 0.0), p)  # an MBot step: no k3 share
    assert short.r1_std == pytest.approx(0.0) and short.r2_std == pytest.approx(0.0)
    long = rtr_motion((0.0, 0.0, 0.0), (1.05, 0.0, 0.0), p)  # a sparse dataset's step
    assert long.r1_std == pytest.approx(math.sqrt(p.k3 * 1.0))


def test_action_model_backwards_and_thresholds():
    p = SlamParams()
    m = rtr_motion((1.0, 1.0, 0.3), (1.0 - 0.2 * math.cos(0.3), 1.0 - 0.2 * math.sin(0.3), 0.3), p)
    assert m.tr == pytest.approx(-0.2) and m.r1 == pytest.approx(0.0, abs=1e-9) and m.r2 == pytest.approx(0, abs=1e-9)
    am = ActionModel(p)
    assert not am.update((0.0, 0.0, 0.0))
    assert not am.update((0.001, 0.0, 0.001))  # below thresholds
    assert not am.update((0.002, 0.0, 0.002))
    assert am.update((0.003, 0.0, 0.0))  # accumulated motion counts
    assert am.motion.tr == pytest.approx(0.003)


# ---------------------------------------------------------------- mapping
def test_mapping_one_synthetic_scan():
    core = SlamCore(params(num_particles=10), mode=SlamMode.FULL_SLAM)
    scan = make_scan(1_000_000, (0.0, 0.0, 0.0))
    core.update(scan, None)
    g = core.grid
    assert core.stats["map_updates"] == 1
    # wall cells where rays end are occupied (+hit_odds), the cells near the robot are free
    hx, hy = g.world_to_cell(scan.ranges * np.cos(scan.angles), scan.ranges * np.sin(scan.angles))
    assert (g.cells[hy, hx] > 0).mean() > 0.9
    cx, cy = g.world_to_cell(0.3, 0.0)
    assert g.cells[cy, cx] < 0
    # beyond the outer wall nothing is known
    ox, oy = g.world_to_cell(2.3, 0.0)
    assert g.cells[oy, ox] == 0
    assert g.cells.max() <= 3 * 4 and g.cells.min() >= -127


def test_mapping_only_uses_reference_poses_and_moving_laser_correction():
    prm = params(num_particles=10)
    core = SlamCore(prm, mode=SlamMode.MAPPING_ONLY)
    ref = PoseBuffer()
    ref.append(0, 0.5, 0.2, 0.4)
    ref.append(2_000_000, 0.5, 0.2, 0.4)
    pose = core.update(make_scan(1_000_000, (0.5, 0.2, 0.4)), None, ref)
    assert pose == pytest.approx((0.5, 0.2, 0.4))
    occ = np.argwhere(core.grid.cells > 0)
    wx, wy = core.grid.cell_to_world(occ[:, 1], occ[:, 0])
    # every occupied cell lies on a wall of the room (within a cell diagonal)
    dist = np.min([_seg_dist(wx, wy, s) for s in ROOM], axis=0)
    assert np.percentile(dist, 95) < 0.05
    assert core.update(make_scan(1_100_000, (0.5, 0.2, 0.4)), None, None) == pose
    assert core.stats["scans_without_reference"] == 1


def _seg_dist(px, py, s):
    a, b = np.array(s[:2]), np.array(s[2:])
    ab = b - a
    t = np.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / (ab @ ab), 0, 1)
    return np.hypot(px - (a[0] + t * ab[0]), py - (a[1] + t * ab[1]))


def test_moving_laser_scan_straightens_a_scan_taken_while_turning():
    """Rays stamped across a scan while the robot turns: the corrected map is sharper."""
    grid_err = {}
    for correct in (True, False):
        core = SlamCore(params(num_particles=10), mode=SlamMode.MAPPING_ONLY)
        ref = PoseBuffer()
        odo = PoseBuffer()
        for k in range(0, 11):
            t = k * 100_000
            ref.append(t, 0.0, 0.0, 0.0)  # reference pose at scan time only matters
            odo.append(t, 0.0, 0.0, 1.0 * k / 10)  # turning 1 rad/s
        # the scan: ray i measured at time ti while the heading was 1.0 * ti
        times = np.linspace(0, 1_000_000, ANGLES.size).astype(np.int64)
        r = np.array([raycast((0.0, 0.0, 1e-6 * ti), np.array([a]))[0] for a, ti in zip(ANGLES, times)])
        scan = Scan.from_arrays(0, r, ANGLES, times if correct else None)
        core.update(scan, odo, ref)
        occ = np.argwhere(core.grid.cells > 0)
        wx, wy = core.grid.cell_to_world(occ[:, 1], occ[:, 0])
        grid_err[correct] = np.median(np.min([_seg_dist(wx, wy, s) for s in ROOM], axis=0))
    assert grid_err[True] < 0.04 < grid_err[False]


# ---------------------------------------------------------------- localization
def _drive(core, truth, odo_pose, steps, t0, rng, odo, step=(0.04, 0.0, 0.16)):
    """Move truth and odometry by the same increment (circles of 0.25 m); returns (truth, odo_pose, t)."""
    t = t0
    for _ in range(steps):
        truth = tuple(compose(truth, step))
        odo_pose = tuple(compose(odo_pose, step))
        t += 100_000
        odo.append(t, *odo_pose)
        core.update(make_scan(t, truth, rng), odo)
    return truth, odo_pose, t


def _err(core, truth):
    x, y, th = core.pose
    return math.hypot(x - truth[0], y - truth[1]), abs(angle_diff(th, truth[2]))


def test_kidnapped_robot_recovers():
    grid = room_grid()
    prm = params(num_particles=3000)
    start = (0.2, -0.6, 0.0)
    core = SlamCore(prm, mode=SlamMode.LOCALIZATION_ONLY, map_grid=grid, initial_pose=start, seed=3)
    rng = np.random.default_rng(0)
    odo = PoseBuffer()
    odo.append(0, 0.0, 0.0, 0.0)
    truth, op, t = _drive(core, start, (0.0, 0.0, 0.0), 20, 0, rng, odo)
    assert max(_err(core, truth)) < 0.03  # tracking before the kidnap
    truth = (-1.2, -0.6, 0.0)  # kidnapped: odometry knows nothing of it
    truth, op, t = _drive(core, truth, op, 60, t, rng, odo)
    d, a = _err(core, truth)
    assert core.stats["particles_injected"] > 0
    assert d < 0.03 and a < 0.03, (d, a, core.pose, truth)


def test_global_localization_over_free_space():
    grid = room_grid()
    prm = params(num_particles=5000)
    core = SlamCore(prm, mode=SlamMode.LOCALIZATION_ONLY, map_grid=grid, seed=1)
    core.global_localization()
    p = core.particles
    cx, cy = grid.world_to_cell(p.x, p.y)
    assert (grid.cells[cy, cx] < 0).all()  # every particle on a free cell
    assert np.std(p.theta) > 1.5
    rng = np.random.default_rng(1)
    odo = PoseBuffer()
    odo.append(0, 0.0, 0.0, 0.0)
    truth, _, _ = _drive(core, (0.3, 0.9, -2.5), (0.0, 0.0, 0.0), 50, 0, rng, odo)
    d, a = _err(core, truth)
    assert d < 0.03 and a < 0.03, (d, a)


def test_full_slam_beats_drifting_odometry():
    """Circles with odometry 5 % long and 10 % over-turning: SLAM stays within centimetres."""
    prm = params(num_particles=500)
    core = SlamCore(prm, mode=SlamMode.FULL_SLAM, initial_pose=(0.0, 0.0, 0.0), seed=2)
    rng = np.random.default_rng(2)
    odo = PoseBuffer()
    truth = op = (0.0, 0.0, 0.0)
    odo.append(0, *op)
    core.update(make_scan(0, truth, rng), odo)  # the map's frame is the first scan's pose
    t = 0
    worst = (0.0, 0.0)
    for _ in range(80):
        step = (0.03, 0.0, 0.12)
        truth = tuple(compose(truth, step))
        op = tuple(compose(op, (step[0] * 1.05, 0.0, step[2] * 1.1 + 0.004)))
        t += 100_000
        odo.append(t, *op)
        core.update(make_scan(t, truth, rng), odo)
        d, a = _err(core, truth)
        worst = (max(worst[0], d), max(worst[1], a))
    odo_err = math.hypot(op[0] - truth[0], op[1] - truth[1]), abs(angle_diff(op[2], truth[2]))
    assert odo_err[0] > 0.2 and odo_err[1] > 1.0
    assert worst[0] < 0.06 and worst[1] < 0.06, (worst, odo_err)
    assert core.stats["filter_updates"] == 80 and core.stats["map_updates"] == 81


# ---------------------------------------------------------------- modes and bad input
def test_action_only_follows_odometry_mean_and_spreads_particles():
    core = SlamCore(params(num_particles=200), mode=SlamMode.ACTION_ONLY, seed=0)
    odo = PoseBuffer()
    odo.append(0, 0.0, 0.0, 0.0)
    core.update(make_scan(0, (0.0, 0.0, 0.0)), odo)
    for k in range(1, 11):
        odo.append(k * 100_000, 0.1 * k, 0.0, 0.05 * k)
        core.update(make_scan(k * 100_000, (0.0, 0.0, 0.0)), odo)
    # the mean chain of RTR increments reproduces the odometry pose
    assert core.pose[0] == pytest.approx(1.0, abs=1e-9) and core.pose[2] == pytest.approx(0.5, abs=1e-9)
    assert np.std(core.particles.x) > 0.01
    assert core.stats["map_updates"] == 0


def test_bad_input_is_counted_not_fatal():
    core = SlamCore(params(num_particles=50))
    scan = make_scan(1_000_000, (0.0, 0.0, 0.0))
    assert core.update(scan, None) == (0.0, 0.0, 0.0)  # no odometry: pose held, scan still mapped
    assert core.update(make_scan(2_000_000, (0.0, 0.0, 0.0)), PoseBuffer()) == (0.0, 0.0, 0.0)
    assert core.stats["scans_without_odometry"] == 2
    few = Scan.from_arrays(3_000_000, np.ones(20), np.linspace(0, 6, 20))
    core.update(few, None)
    assert core.stats["scans_skipped_few_rays"] == 1
    core.update(make_scan(500_000, (0.0, 0.0, 0.0)), None)  # older than the last scan
    assert core.stats["scans_out_of_order"] == 1
    # a scan full of garbage: every bad ray dropped and counted, the rest used
    r = raycast((0.0, 0.0, 0.0), ANGLES)
    r[::6] = np.nan
    r[1::13] = -1.0
    r[2::17] = np.inf
    r[3::19] = 0.0
    garbage = Scan.from_arrays(4_000_000, r, ANGLES, None)
    core.update(garbage, None)
    assert core.stats["rays_dropped"] == garbage.num_dropped > 40
    assert np.isfinite(core.grid.cells).all() and core.stats["scans_processed"] == 3


def test_set_mode_switches_and_resets():
    grid = room_grid()
    core = SlamCore(params(num_particles=100), mode=SlamMode.FULL_SLAM, initial_pose=(0.5, 0.5, 1.0))
    core.set_mode(SlamMode.LOCALIZATION_ONLY, map_grid=grid, retain_pose=True)
    assert core.mode == SlamMode.LOCALIZATION_ONLY and core.pose == (0.5, 0.5, 1.0)
    assert np.array_equal(core.grid.cells, grid.cells) and core.grid is not grid
    core.set_mode(SlamMode.FULL_SLAM, retain_pose=False)
    assert core.pose == (0.0, 0.0, 0.0) and not core.grid.cells.any()
    assert int(SlamMode.FULL_SLAM) == 3 and int(SlamMode.MAPPING_ONLY) == 0


def test_max_range_rays_skipped_or_cleared():
    """Rays at max_laser_distance: skipped (the original), or clearing cells without a hit."""
    angles = np.linspace(-0.2, 0.2, 120)
    ranges = np.full(angles.size, 6.0)  # beyond the 5 m maximum: no obstacle seen
    ranges[:60] = 1.0
    scan = Scan.from_arrays(0, ranges, angles, None)
    skip = SlamCore(params(num_particles=10))
    skip.update(scan, None)
    g = skip.grid
    cx, cy = g.world_to_cell(3.0, 0.15)
    assert g.cells[cy, cx] == 0 and (g.cells > 0).sum() > 0
    clear = SlamCore(params(num_particles=10, mark_free_on_max_range=True))
    clear.update(scan, None)
    g = clear.grid
    assert g.cells[cy, cx] < 0  # cleared along the long rays
    fx, fy = g.world_to_cell(4.99 * np.cos(0.15), 4.99 * np.sin(0.15))
    assert g.cells[fy, fx] <= 0  # no hit at their end
    assert (g.cells > 0).sum() == (skip.grid.cells > 0).sum()


def test_ray_stride_scores_fewer_rays():
    grid = room_grid()
    counts = {}
    for stride in (1, 4):
        core = SlamCore(params(num_particles=100, ray_stride=stride), mode=SlamMode.LOCALIZATION_ONLY,
                        map_grid=grid, initial_pose=(0.2, -0.6, 0.0))
        odo = PoseBuffer()
        odo.append(0, 0.0, 0.0, 0.0)
        core.update(make_scan(0, (0.2, -0.6, 0.0)), odo)
        odo.append(100_000, 0.05, 0.0, 0.0)
        core.update(make_scan(100_000, (0.25, -0.6, 0.0)), odo)
        counts[stride] = core.stats["rays_used_sensor"]
        assert _err(core, (0.25, -0.6, 0.0))[0] < 0.05
    assert counts[1] == 180 and counts[4] == 45


def test_garbage_scans_never_crash():
    """Random ranges/angles/times, NaN and inf included: a Scan or a ScanError, and the core copes."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
    core = SlamCore(params(num_particles=20, min_rays_per_scan=1))

    @settings(max_examples=150, deadline=None)
    @given(st.lists(floats, max_size=40), st.lists(floats, max_size=40), st.booleans())
    def check(ranges, angles, clockwise):
        n = min(len(ranges), len(angles))
        try:
            scan = Scan.from_arrays(core.stats["scans_received"] + 10**6, ranges, angles[: n if clockwise else None],
                                    None, clockwise=clockwise)
        except ScanError:
            assert len(ranges) != len(angles[: n if clockwise else None])
            return
        assert scan.num_rays + scan.num_dropped == len(ranges)
        assert np.isfinite(scan.ranges).all() and np.isfinite(scan.angles).all()
        assert (np.abs(scan.angles) <= np.pi).all()
        pose = core.update(scan, None)
        assert all(math.isfinite(v) for v in pose)

    check()


def test_bad_parameters_are_a_clear_error():
    from botlab.errors import BotlabError

    with pytest.raises(BotlabError, match="num_particles"):
        SlamCore(SlamParams(num_particles=0))
    with pytest.raises(ValueError, match="ray_stride"):
        SlamParams(ray_stride=0).validate()
