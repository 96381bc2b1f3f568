"""Path kernels (closest point, lookahead point, distance to polyline) against slow obvious references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from botlab.control.kernels import closest_point, distances_to_polyline, lookahead_point
from botlab.control.path import Path


def ref_point_on(xs, ys, seg, t):
    return xs[seg] + t * (xs[seg + 1] - xs[seg]), ys[seg] + t * (ys[seg + 1] - ys[seg])


def ref_closest(xs, ys, cum, px, py, seg0, t0, window):
    """Dense sampling of every segment in the window, never before (seg0, t0)."""
    s0 = cum[seg0] + t0 * (cum[seg0 + 1] - cum[seg0])
    best = (math.inf, seg0, t0)
    for i in range(len(xs) - 1):
        if i < seg0 or (i > seg0 and cum[i] > s0 + window):
            continue
        for t in np.linspace(t0 if i == seg0 else 0.0, 1.0, 4001):
            x, y = ref_point_on(xs, ys, i, t)
            d = math.hypot(x - px, y - py)
            if d < best[0] - 1e-12:
                best = (d, i, t)
    return best


def ref_lookahead(xs, ys, seg, t, px, py, L):
    """Walk the path from (seg, t) in tiny steps; the first sample at distance >= L."""
    x0, y0 = ref_point_on(xs, ys, seg, t)
    if math.hypot(x0 - px, y0 - py) >= L:
        return x0, y0, True
    for i in range(seg, len(xs) - 1):
        for u in np.linspace(t if i == seg else 0.0, 1.0, 20001):
            x, y = ref_point_on(xs, ys, i, u)
            if math.hypot(x - px, y - py) >= L:
                return x, y, True
    return xs[-1], ys[-1], False


def random_path(rng, n):
    pts = np.cumsum(rng.normal(0, 0.5, size=(n, 2)), axis=0)
    return Path.from_arrays(pts[:, 0], pts[:, 1])


@pytest.mark.parametrize("seed", range(12))
def test_closest_point_matches_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    path = random_path(rng, 8)
    px, py = rng.normal(0, 1.5, 2)
    seg0 = int(rng.integers(0, len(path) - 1))
    t0 = float(rng.uniform(0, 1))
    window = float(rng.uniform(0.2, 3.0))
    seg, t, d = closest_point(path.xs, path.ys, path.cum, px, py, seg0, t0, window)
    d_ref, _, _ = ref_closest(path.xs, path.ys, path.cum, px, py, seg0, t0, window)
    assert d == pytest.approx(d_ref, abs=2e-3)
    x, y = ref_point_on(path.xs, path.ys, seg, t)
    assert math.hypot(x - px, y - py) == pytest.approx(d, abs=1e-9)
    assert (seg, t) >= (seg0, t0 - 1e-12)  # never backwards


def test_closest_point_follows_a_path_that_crosses_itself_loop_by_loop():
    from botlab.control.path import square_path

    path = Path.from_arrays(*square_path(1.0, 3))
    # standing at the start corner: from the start it is segment 0, from the middle of loop 2 it is loop 2's end
    seg, t, d = closest_point(path.xs, path.ys, path.cum, 0.0, 0.0, 0, 0.0, 0.6)
    assert (seg, d) == (0, 0.0)
    seg, t, d = closest_point(path.xs, path.ys, path.cum, 0.0, 0.05, 6, 0.5, 0.6)
    assert seg == 7 and d == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_lookahead_point_matches_walking_the_path(seed):
    rng = np.random.default_rng(100 + seed)
    path = random_path(rng, 6)
    seg = int(rng.integers(0, len(path) - 1))
    t = float(rng.uniform(0, 1))
    x0, y0 = ref_point_on(path.xs, path.ys, seg, t)
    px, py = x0 + rng.normal(0, 0.05), y0 + rng.normal(0, 0.05)
    L = float(rng.uniform(0.1, 1.5))
    x, y, lseg, lt, found = lookahead_point(path.xs, path.ys, seg, t, px, py, L)
    xr, yr, found_ref = ref_lookahead(path.xs, path.ys, seg, t, px, py, L)
    assert found == found_ref
    assert math.hypot(x - xr, y - yr) < 2e-3
    if found:
        assert math.hypot(x - px, y - py) == pytest.approx(max(L, math.hypot(x0 - px, y0 - py)), abs=1e-9)
    assert ref_point_on(path.xs, path.ys, lseg, lt) == pytest.approx((x, y), abs=1e-9)


def test_distances_to_polyline_matches_brute_force():
    rng = np.random.default_rng(7)
    path = random_path(rng, 9)
    q = rng.normal(0, 2, size=(50, 2))
    got = distances_to_polyline(path.xs, path.ys, q[:, 0].copy(), q[:, 1].copy())
    for k in range(len(q)):
        ref = min(ref_closest(path.xs, path.ys, path.cum, q[k, 0], q[k, 1], 0, 0.0, math.inf)[0], math.inf)
        assert got[k] == pytest.approx(ref, abs=2e-3)


def test_path_from_arrays_merges_repeats_and_rejects_nan():
    p = Path.from_arrays([0, 1, 1, 2], [0, 0, 0, 0], [0, 0.5, 1.0, 0])
    assert len(p) == 3 and p.thetas[1] == 1.0 and p.length == 2.0
    with pytest.raises(ValueError):
        Path.from_arrays([0, np.nan], [0, 0])
