"""Each SLAM kernel against a slow, obviously-correct Python reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.slam.mapping_kernels import bresenham_cells, update_map
from botlab.slam.params import SlamParams
from botlab.slam.resampling_kernels import apply_rtr, low_variance_indices
from botlab.slam.sensor_kernels import (
    score_particles, score_particles_bilinear, score_particles_bilinear_serial, score_particles_serial,
)
from botlab.slam.sensor_model import LikelihoodField
from botlab.maps import OccupancyGrid


def ref_bresenham(x0, y0, x1, y1):
    """Textbook Bresenham (all octants) via the symmetric integer error form."""
    cells = []
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx, sy = (1 if x1 > x0 else -1), (1 if y1 > y0 else -1)
    x, y = x0, y0
    if dx >= dy:
        err = dx / 2.0
        while x != x1:
            cells.append((x, y))
            err -= dy
            if err < 0:
                y += sy
                err += dx
            x += sx
    else:
        err = dy / 2.0
        while y != y1:
            cells.append((x, y))
            err -= dx
            if err < 0:
                x += sx
                err += dy
            y += sy
    cells.append((x1, y1))
    return cells


def test_bresenham_matches_reference_shape_and_ends():
    rng = np.random.default_rng(1)
    for _ in range(300):
        x0, y0, x1, y1 = (int(v) for v in rng.integers(-40, 40, 4))
        got = [tuple(c) for c in bresenham_cells(x0, y0, x1, y1)]
        ref = ref_bresenham(x0, y0, x1, y1)
        assert got[0] == (x0, y0) and got[-1] == (x1, y1)
        assert len(got) == len(ref) == max(abs(x1 - x0), abs(y1 - y0)) + 1
        steps = np.abs(np.diff(np.array(got), axis=0)) if len(got) > 1 else np.zeros((0, 2))
        assert (steps <= 1).all() and (steps.sum(axis=1) >= 1).all()  # 8-connected, no repeats
        # every cell lies within half a cell (in the minor axis) of the ideal line
        for (x, y) in got:
            num = abs((y1 - y0) * x - (x1 - x0) * y + x1 * y0 - y1 * x0)
            den = max(abs(x1 - x0), abs(y1 - y0)) or 1
            assert num / den <= 0.5 + 1e-9
        # and it agrees with the textbook form cell for cell except at exact ties
        diff = sum(a != b for a, b in zip(got, ref))
        assert diff <= len(got) // 2


def test_bresenham_exact_small_cases():
    assert [tuple(c) for c in bresenham_cells(0, 0, 3, 0)] == [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert [tuple(c) for c in bresenham_cells(0, 0, 0, -2)] == [(0, 0), (0, -1), (0, -2)]
    assert [tuple(c) for c in bresenham_cells(0, 0, 2, 2)] == [(0, 0), (1, 1), (2, 2)]
    assert [tuple(c) for c in bresenham_cells(5, 5, 5, 5)] == [(5, 5)]


def ref_update_map(cells, ox, oy, res, x0, y0, x1, y1, hit, hit_odds, miss_odds):
    out = cells.astype(np.int32)
    h, w = cells.shape
    for k in range(len(x0)):
        a = (int((x0[k] - ox) / res), int((y0[k] - oy) / res))
        b = (int((x1[k] - ox) / res), int((y1[k] - oy) / res))
        line = [tuple(c) for c in bresenham_cells(a[0], a[1], b[0], b[1])]
        for (cx, cy) in line[:-1]:
            if 0 <= cx < w and 0 <= cy < h:
                out[cy, cx] = max(-127, min(127, out[cy, cx] - miss_odds))
        cx, cy = line[-1]
        if 0 <= cx < w and 0 <= cy < h:
            d = hit_odds if hit[k] else -miss_odds
            out[cy, cx] = max(-127, min(127, out[cy, cx] + d))
    return out.astype(np.int8)


def test_update_map_matches_reference_and_clamps():
    rng = np.random.default_rng(2)
    cells = rng.integers(-127, 128, (40, 50)).astype(np.int8)
    cells[0, :5] = 126
    cells[1, :5] = -126
    res, ox, oy = 0.05, -1.0, -1.0
    n = 400
    x0 = rng.uniform(-1.2, 1.6, n)
    y0 = rng.uniform(-1.2, 1.2, n)
    x1 = x0 + rng.normal(0, 0.8, n)
    y1 = y0 + rng.normal(0, 0.8, n)
    hit = rng.random(n) < 0.8
    ref = ref_update_map(cells, ox, oy, res, x0, y0, x1, y1, hit, 3, 1)
    got = cells.copy()
    box = np.array([2**31 - 1, 2**31 - 1, -1, -1], dtype=np.int64)
    update_map(got, ox, oy, 1 / res, x0, y0, x1, y1, hit, 3, 1, 0, box)
    assert np.array_equal(got, ref)
    assert got.min() >= -127 and got.max() <= 127
    flipped = np.argwhere((cells > 0) != (got > 0))
    assert flipped.size
    assert box[0] <= flipped[:, 1].min() and box[2] >= flipped[:, 1].max()
    assert box[1] <= flipped[:, 0].min() and box[3] >= flipped[:, 0].max()


def ref_table(cells, res, sigma, dmax, thr):
    occ = np.argwhere(cells > thr)
    h, w = cells.shape
    out = np.empty((h, w))
    for y in range(h):
        for x in range(w):
            d = np.sqrt(((occ - (y, x)) ** 2).sum(axis=1)).min() * res if occ.size else np.inf
            d = min(d, dmax)
            out[y, x] = -0.5 * (d / sigma) ** 2
    return out


def test_likelihood_table_matches_brute_force_and_incremental_update():
    p = SlamParams(sensor_sigma=0.05, sensor_max_distance=0.2, subcell_likelihood=False)  # the cell-centre model
    rng = np.random.default_rng(3)
    cells = np.where(rng.random((30, 36)) < 0.03, 50, -20).astype(np.int8)
    grid = OccupancyGrid(cells.copy(), -0.9, -0.75, 0.05)
    field = LikelihoodField(p)
    field.rebuild(grid)
    np.testing.assert_allclose(field.table, ref_table(cells, 0.05, 0.05, 0.2, 0), atol=1e-4)
    # change a few cells, update incrementally, compare with the brute force again
    grid.cells[10:12, 5] = 60
    ys, xs = np.nonzero(grid.cells > 0)
    grid.cells[ys[0], xs[0]] = -60
    changed = np.argwhere((cells > 0) != (grid.cells > 0))
    box = (changed[:, 1].min(), changed[:, 0].min(), changed[:, 1].max(), changed[:, 0].max())
    field.update(grid, box)
    np.testing.assert_allclose(field.table, ref_table(grid.cells, 0.05, 0.05, 0.2, 0), atol=1e-4)


def ref_scores(px, py, pt, ex, ey, table, ox, oy, res, floor):
    out = np.zeros(px.size)
    h, w = table.shape
    for i in range(px.size):
        for j in range(ex.size):
            wx = px[i] + math.cos(pt[i]) * ex[j] - math.sin(pt[i]) * ey[j]
            wy = py[i] + math.sin(pt[i]) * ex[j] + math.cos(pt[i]) * ey[j]
            fx, fy = (wx - ox) / res, (wy - oy) / res
            out[i] += table[int(math.floor(fy)), int(math.floor(fx))] if 0 <= fx < w and 0 <= fy < h else floor
    return out


def ref_scores_bilinear(px, py, pt, ex, ey, table, ox, oy, res, floor):
    out = np.zeros(px.size)
    h, w = table.shape
    for i in range(px.size):
        for j in range(ex.size):
            wx = px[i] + math.cos(pt[i]) * ex[j] - math.sin(pt[i]) * ey[j]
            wy = py[i] + math.sin(pt[i]) * ex[j] + math.cos(pt[i]) * ey[j]
            fx, fy = (wx - ox) / res - 0.5, (wy - oy) / res - 0.5
            if 0 <= fx < w - 1 and 0 <= fy < h - 1:
                ix, iy = int(fx), int(fy)
                ax, ay = fx - ix, fy - iy
                out[i] += (table[iy, ix] * (1 - ax) * (1 - ay) + table[iy, ix + 1] * ax * (1 - ay)
                           + table[iy + 1, ix] * (1 - ax) * ay + table[iy + 1, ix + 1] * ax * ay)
            else:
                out[i] += floor
    return out


@pytest.mark.parametrize("kernel,ref", [
    (score_particles, ref_scores), (score_particles_serial, ref_scores),
    (score_particles_bilinear, ref_scores_bilinear), (score_particles_bilinear_serial, ref_scores_bilinear),
])
def test_particle_scores_match_reference(kernel, ref):
    rng = np.random.default_rng(4)
    table = -rng.random((40, 30)).astype(np.float32) * 4.5
    n, m = 64, 50
    px, py = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    pt = rng.uniform(-np.pi, np.pi, n)
    ang = rng.uniform(-np.pi, np.pi, m)
    r = rng.uniform(0.1, 1.5, m)
    ex, ey = r * np.cos(ang), r * np.sin(ang)
    out = np.empty(n)
    kernel(px, py, pt, ex, ey, table, -0.75, -1.0, 1 / 0.05, -4.5, out)
    np.testing.assert_allclose(out, ref(px, py, pt, ex, ey, table.astype(np.float64), -0.75, -1.0, 0.05, -4.5),
                               rtol=1e-4, atol=1e-3)


def test_low_variance_expected_counts():
    rng = np.random.default_rng(5)
    n = 50
    w = rng.random(n) ** 3
    w /= w.sum()
    counts = np.zeros(n)
    trials = 4000
    for _ in range(trials):
        idx = low_variance_indices(w, rng.random())
        c = np.bincount(idx, minlength=n)
        # low variance: every particle is drawn floor or ceil of n * w_i times
        assert np.all(c >= np.floor(n * w) - 1e-9) and np.all(c <= np.ceil(n * w) + 1e-9)
        assert idx.size == n and np.all(np.diff(idx) >= 0)
        counts += c
    # expected count of each particle is n * w_i (unbiased)
    np.testing.assert_allclose(counts / trials, n * w, atol=0.05)


def test_low_variance_degenerate_weights():
    w = np.zeros(10)
    w[7] = 1.0
    assert np.all(low_variance_indices(w, 0.3) == 7)
    w = np.full(10, 0.1)
    assert sorted(low_variance_indices(w, 0.999)) == list(range(10))


def test_apply_rtr_matches_reference():
    rng = np.random.default_rng(6)
    n = 100
    x, y, t = rng.normal(size=n), rng.normal(size=n), rng.uniform(-3, 3, n)
    noise = rng.standard_normal((3, n))
    args = (0.3, -0.2, 2.9, 0.05, 0.1, 0.02)
    ex, ey, et = x.copy(), y.copy(), t.copy()
    for i in range(n):
        r1 = args[0] + args[3] * noise[0, i]
        tr = args[1] + args[4] * noise[1, i]
        r2 = args[2] + args[5] * noise[2, i]
        ex[i] += tr * math.cos(t[i] + r1)
        ey[i] += tr * math.sin(t[i] + r1)
        et[i] = math.atan2(math.sin(t[i] + r1 + r2), math.cos(t[i] + r1 + r2))
    apply_rtr(x, y, t, noise, *args)
    np.testing.assert_allclose(x, ex, atol=1e-12)
    np.testing.assert_allclose(y, ey, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (t - et))), 0, atol=1e-9)
    assert np.all((t >= -np.pi) & (t < np.pi))


def ref_scores_subcell(px, py, pt, ex, ey, nearest, mx, my, tx, ty, half, ox, oy, res, sigma, dmax):
    """Slow sub-cell score: exact distance from each ray end to its nearest occupied cell's wall piece."""
    out = np.zeros(px.size)
    h, w = nearest.shape
    floor = -0.5 * (dmax / sigma) ** 2
    for i in range(px.size):
        for j in range(ex.size):
            wx = px[i] + math.cos(pt[i]) * ex[j] - math.sin(pt[i]) * ey[j]
            wy = py[i] + math.sin(pt[i]) * ex[j] + math.cos(pt[i]) * ey[j]
            fx, fy = (wx - ox) / res, (wy - oy) / res
            if not (0 <= fx < w and 0 <= fy < h) or nearest[int(fy), int(fx)] < 0:
                out[i] += floor
                continue
            k = nearest[int(fy), int(fx)]
            d = np.array([fx - mx[k], fy - my[k]])
            t = np.array([tx[k], ty[k]])
            along, across = float(d @ t), float(d[1] * t[0] - d[0] * t[1])
            beyond = max(abs(along) - half[k], 0.0)
            dist = min(math.hypot(across, beyond) * res, dmax)
            out[i] += -0.5 * (dist / sigma) ** 2
    return out


@pytest.mark.parametrize("parallel", [True, False])
def test_subcell_scores_match_reference(parallel):
    from botlab.slam.sensor_kernels import score_particles_subcell, score_particles_subcell_serial

    rng = np.random.default_rng(8)
    h, w = 40, 30
    nearest = rng.integers(-1, h * w, size=(h, w)).astype(np.int32)
    cy, cx = np.divmod(np.arange(h * w), w)
    mx = (cx + rng.random(h * w)).astype(np.float32)
    my = (cy + rng.random(h * w)).astype(np.float32)
    a = rng.uniform(-np.pi, np.pi, h * w)
    tx, ty = np.cos(a).astype(np.float32), np.sin(a).astype(np.float32)
    half = np.where(rng.random(h * w) < 0.5, 0.0, rng.uniform(0.2, 1.7, h * w)).astype(np.float32)
    n, m = 64, 50
    px, py, pt = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-np.pi, np.pi, n)
    ang, r = rng.uniform(-np.pi, np.pi, m), rng.uniform(0.1, 1.2, m)
    ex, ey = r * np.cos(ang), r * np.sin(ang)
    res, sigma, dmax = 0.05, 0.1, 0.3
    kernel = score_particles_subcell if parallel else score_particles_subcell_serial
    out = np.empty(n)
    clip = dmax / res
    pieces = np.column_stack([mx, my, tx, ty, half]).astype(np.float32)
    kernel(px, py, pt, ex, ey, nearest, pieces, -0.75, -1.0, 1 / res,
           -0.5 * (res / sigma) ** 2, clip * clip, -0.5 * (dmax / sigma) ** 2, out)
    want = ref_scores_subcell(px, py, pt, ex, ey, nearest, mx.astype(float), my.astype(float), tx.astype(float),
                              ty.astype(float), half.astype(float), -0.75, -1.0, res, sigma, dmax)
    np.testing.assert_allclose(out, want, rtol=1e-4, atol=1e-3)


def test_subcell_field_learns_wall_pieces_and_labels_match_a_rebuild():
    """Hits along a wall: its cells hold pieces along it; incremental labels equal a full rebuild."""
    p = SlamParams(sensor_sigma=0.05, sensor_max_distance=0.2)
    grid = OccupancyGrid(np.full((40, 40), -10, dtype=np.int8), 0.0, 0.0, 0.05)
    field = LikelihoodField(p)
    field.rebuild(grid)
    rng = np.random.default_rng(9)
    y = rng.uniform(0.3, 1.7, 400)
    x = 1.0 + rng.normal(0.0, 0.005, 400)  # a wall x = 1.0 (inside the cells of column 19 and 20)
    grid.cells[6:34, 19:21] = 50
    field.add_hits(grid, x, y)
    field.update(grid, (19, 6, 20, 33))
    k = 20 * 40 + 19
    assert abs(field.mean_x[k] - 20.0) < 0.03  # on the wall (x = 1.0 = cell 20.0), not at the cell centre 19.5
    assert field.half[k] > 0.4 and abs(field.tan_x[k]) < 0.1  # a piece along y
    k5 = 20 * 40 + 20  # a cell with only 5 hits: its piece comes from its neighbours' too
    assert field._hit_n[k5] <= 6 and abs(field.mean_x[k5] - 20.0) < 0.03 and abs(field.tan_x[k5]) < 0.05
    fresh = LikelihoodField(p)
    fresh.rebuild(grid)
    np.testing.assert_array_equal(field.nearest, fresh.nearest)
    # a particle whose rays end on the wall scores ~0, one 2 cm off 3 x -0.5 (0.02 / 0.05)^2 = -0.24
    # (the cell-centre table gives both the same score: their rays end in the same cells)
    sx, sy = np.array([0.5, 0.5, 0.5]), np.array([0.0, 0.1, -0.1])
    s = field.score(np.array([0.5, 0.52]), np.array([1.0, 1.0]), np.zeros(2), sx, sy)
    assert s[0] > -0.02 and -0.3 < s[1] < -0.18
    table = LikelihoodField(SlamParams(sensor_sigma=0.05, sensor_max_distance=0.2, subcell_likelihood=False))
    table.rebuild(grid)
    t = table.score(np.array([0.5, 0.52]), np.array([1.0, 1.0]), np.zeros(2), sx, sy)
    assert t[0] == t[1]
