"""ParticleFilter on its own: (re)starts, weighting by the likelihood field, resampling, injection."""

from __future__ import annotations

import numpy as np

from botlab.slam.particle_filter import ParticleFilter
from botlab.slam.sensor_model import LikelihoodField
from tests.test_slam_core import ANGLES, params, raycast, room_grid


def make_filter(n=200, seed=0, grid=None, **kw):
    prm = params(num_particles=n, **kw)
    field = LikelihoodField(prm)
    field.rebuild(grid if grid is not None else room_grid())
    return ParticleFilter(prm, field, seed)


def robot_frame_end_points(pose):
    r = raycast(pose, ANGLES)
    keep = r < 5.0
    return (np.ascontiguousarray(r[keep] * np.cos(ANGLES[keep])),
            np.ascontiguousarray(r[keep] * np.sin(ANGLES[keep])))


def test_reset_spreads_around_the_pose_and_hold_pins_it():
    pf = make_filter(500, initial_spread_xy=0.05, initial_spread_theta=0.02)
    pf.w_slow = pf.w_fast = 0.5
    pf.reset((1.0, -0.5, 0.3))
    p = pf.particles
    assert abs(np.mean(p.x) - 1.0) < 0.01 and abs(np.mean(p.y) + 0.5) < 0.01
    assert 0.03 < np.std(p.x) < 0.07
    assert np.allclose(p.weight, 1.0 / 500)
    assert pf.w_slow == pf.w_fast == 0.0
    pf.hold((0.2, 0.1, -1.0))
    assert (p.x == 0.2).all() and (p.y == 0.1).all() and (p.theta == -1.0).all()
    assert np.allclose(pf.estimate(), (0.2, 0.1, -1.0), atol=1e-12)


def test_same_seed_same_stream():
    a, b = make_filter(seed=7), make_filter(seed=7)
    for pf in (a, b):
        pf.reset((0.0, 0.0, 0.0))
    assert np.array_equal(a.particles.x, b.particles.x)


def test_weigh_prefers_the_true_pose():
    pf = make_filter(2)
    truth, off = (0.2, -0.6, 0.0), (0.5, -0.3, 0.4)
    p = pf.particles
    p.x[:], p.y[:], p.theta[:] = [truth[0], off[0]], [truth[1], off[1]], [truth[2], off[2]]
    sx, sy = robot_frame_end_points(truth)
    est = pf.weigh(sx, sy)
    assert p.weight[0] > 0.99 and abs(p.weight.sum() - 1.0) < 1e-12
    assert np.allclose(est, truth, atol=1e-6)
    assert pf.last_scores is not None and pf.last_scores[0] > pf.last_scores[1]


def test_resample_only_when_degenerate():
    pf = make_filter(100)
    pf.reset((0.0, 0.0, 0.0))
    assert not pf.resample_if_degenerate()  # equal weights: effective size n
    p = pf.particles
    p.x[:] = np.arange(100.0)
    p.weight[:] = 1e-9
    p.weight[42] = 1.0
    p.weight /= p.weight.sum()
    assert pf.resample_if_degenerate()
    assert (p.x == 42.0).all() and np.allclose(p.weight, 0.01)


def test_likelihood_averages_and_injection():
    grid = room_grid()
    pf = make_filter(100, grid=grid, max_injection_fraction=0.3)
    pf.hold((0.0, 0.0, 0.0))
    assert pf.inject_random(grid) == 0  # no likelihood history yet
    pf.last_scores = np.full(100, np.log(0.5) * 10)
    pf.track_likelihood(10)
    assert abs(pf.w_slow - 0.5) < 1e-12 and pf.w_fast == pf.w_slow
    pf.w_fast = 0.1 * pf.w_slow  # the short-term likelihood collapsed: a kidnap
    k = pf.inject_random(grid)
    assert k == 30
    p = pf.particles
    moved = (p.x != 0.0) | (p.y != 0.0)
    assert int(moved.sum()) == 30
    cx, cy = grid.world_to_cell(p.x[moved], p.y[moved])
    assert (grid.cells[cy, cx] < 0).all()


def test_spread_over_free_covers_the_free_cells():
    grid = room_grid()
    pf = make_filter(3000, grid=grid)
    pf.spread_over_free(grid)
    p = pf.particles
    cx, cy = grid.world_to_cell(p.x, p.y)
    assert (grid.cells[cy, cx] < 0).all()
    assert np.ptp(p.x) > 3.5 and np.std(p.theta) > 1.5
    assert np.allclose(p.weight, 1.0 / 3000)
