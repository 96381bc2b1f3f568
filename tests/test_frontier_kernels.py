"""Frontier kernels against slow references: frontier regions, safe-cell runs and their regions, targets."""

from __future__ import annotations

import numpy as np
import pytest

from botlab.planning import frontier_kernels as fk
from botlab.planning import grid_kernels as gk
from botlab.planning.frontier_view import padded_width


def reference_frontier_cells(cells):
    h, w = cells.shape
    out = []
    for y in range(h):
        for x in range(w):
            if cells[y, x] < 0 and any(0 <= y + dy < h and 0 <= x + dx < w and cells[y + dy, x + dx] == 0
                                       for dy in (-1, 0, 1) for dx in (-1, 0, 1)):
                out.append((x, y))
    return out


def flood_regions(cells_xy, connectivity):
    """Partition of a set of (x, y) cells into touching groups (flood fill): a set of frozensets."""
    left = set(cells_xy)
    steps = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)
             and (connectivity == 8 or dx == 0 or dy == 0)]
    out = set()
    while left:
        seed = left.pop()
        stack, region = [seed], {seed}
        while stack:
            x, y = stack.pop()
            for dx, dy in steps:
                c = (x + dx, y + dy)
                if c in left:
                    left.remove(c)
                    region.add(c)
                    stack.append(c)
        out.add(frozenset(region))
    return out


def random_cells(rng, h, w):
    cells = np.where(rng.random((h, w)) < 0.5, -40, 0).astype(np.int8)
    cells[rng.random((h, w)) < 0.1] = 60
    return cells


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("connectivity", [4, 8])
def test_frontier_regions_match_flood_fill(seed, connectivity):
    rng = np.random.default_rng(seed)
    cells = random_cells(rng, int(rng.integers(5, 40)), int(rng.integers(5, 40)))
    x0, y0, x1, y1 = gk.known_bbox(cells)
    xs, ys, labels, stats = fk.frontier_regions(cells, x0, y0, x1, y1, connectivity)
    ref = reference_frontier_cells(cells)
    assert list(zip(xs.tolist(), ys.tolist())) == sorted(ref, key=lambda c: (c[1], c[0]))  # raster order
    ours = {}
    for x, y, k in zip(xs.tolist(), ys.tolist(), labels.tolist()):
        ours.setdefault(k, set()).add((x, y))
    assert {frozenset(v) for v in ours.values()} == flood_regions(ref, connectivity)
    # labels 1.. in the raster order of each region's first cell
    firsts = [labels[np.flatnonzero(labels == k)[0]] for k in range(1, len(stats))]
    assert firsts == list(range(1, len(stats))) and sorted(set(labels.tolist())) == firsts
    for k, region in ours.items():
        rx = np.array([c[0] for c in region])
        ry = np.array([c[1] for c in region])
        assert stats[k].tolist() == [len(region), rx.sum(), ry.sum(), rx.min(), ry.min(), rx.max() + 1, ry.max() + 1]


def test_frontier_regions_of_a_box_see_unknown_cells_outside_it():
    cells = np.zeros((12, 12), np.int8)
    cells[3:8, 4:9] = -50  # a known square in unknown space: its rim is the frontier
    x0, y0, x1, y1 = gk.known_bbox(cells)
    xs, ys, labels, stats = fk.frontier_regions(cells, x0, y0, x1, y1, 8)
    assert len(xs) == 16 and len(stats) == 2 and stats[1, 0] == 16
    xs, ys, labels, stats = fk.frontier_regions(np.zeros((4, 4), np.int8), 0, 0, 0, 0, 8)
    assert len(xs) == 0 and stats.shape == (1, 7)


@pytest.mark.parametrize("seed", range(10))
def test_safe_runs_give_the_8_connected_regions(seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 30)), int(rng.integers(1, 45))
    mask = (rng.random((h, w)) < rng.uniform(0.3, 0.8)).astype(np.uint8)
    safe = np.zeros((h, padded_width(w)), np.uint8)
    safe[:, :w] = mask
    row_start, rx0, rx1, roots = fk.safe_run_regions(safe, w)
    groups = {}
    for y in range(h):
        runs = range(row_start[y], row_start[y + 1])
        covered = np.zeros(w, bool)
        for i in runs:
            assert mask[y, rx0[i]:rx1[i]].all() and rx1[i] > rx0[i]
            covered[rx0[i]:rx1[i]] = True
            groups.setdefault(roots[i], set()).update((x, y) for x in range(rx0[i], rx1[i]))
        assert (covered == mask[y].astype(bool)).all()
        for x in range(w):  # run_at finds the run of every cell, -1 off the safe cells
            i = fk.run_at(row_start, rx0, rx1, x, y)
            assert (i >= 0) == bool(mask[y, x]) and (i < 0 or rx0[i] <= x < rx1[i])
    cells = [(int(x), int(y)) for y, x in zip(*np.nonzero(mask))]
    assert {frozenset(g) for g in groups.values()} == flood_regions(cells, 8)
    root = roots[0] if len(roots) else -1
    np.testing.assert_array_equal(fk.region_mask(row_start, rx0, rx1, roots, root, w),
                                  np.isin(np.arange(h * w).reshape(h, w), [y * w + x for x, y in groups.get(root, ())]))


def reference_targets(xs, ys, labels, keep, fx, fy, reached):
    """The rule in plain Python: centroid cell if in the region and reached, else the reached region cell
    nearest the centroid (first in raster order on ties), else None."""
    out = {}
    cells = list(zip(xs.tolist(), ys.tolist(), labels.tolist()))
    for k in np.flatnonzero(keep):
        cx, cy = int(fx[k]), int(fy[k])
        if (cx, cy, k) in cells and reached(cx, cy):
            out[k] = (cx, cy)
            continue
        best = None
        for x, y, lab in cells:
            if lab == k and reached(x, y):
                d2 = (x - fx[k]) ** 2 + (y - fy[k]) ** 2
                if best is None or d2 < best[0]:
                    best = (d2, (x, y))
        out[k] = None if best is None else best[1]
    return out


@pytest.mark.parametrize("seed", range(8))
def test_region_targets_follow_the_rule(seed):
    rng = np.random.default_rng(seed)
    cells = random_cells(rng, 40, 50)
    x0, y0, x1, y1 = gk.known_bbox(cells)
    xs, ys, labels, stats = fk.frontier_regions(cells, x0, y0, x1, y1, 8)
    keep = stats[:, 0] >= 2
    keep[0] = False
    with np.errstate(divide="ignore", invalid="ignore"):
        fx, fy = stats[:, 1] / stats[:, 0], stats[:, 2] / stats[:, 0]
    # "safe": any free cell, in the box; the robot's region is that of a random free cell
    bw = x1 - x0
    safe = np.zeros((y1 - y0, padded_width(bw)), np.uint8)
    safe[:, :bw] = cells[y0:y1, x0:x1] < 0
    runs = fk.safe_run_regions(safe, bw)
    fy_free, fx_free = np.nonzero(cells < 0)
    j = int(rng.integers(len(fx_free)))
    start_root = runs[3][fk.run_at(runs[0], runs[1], runs[2], fx_free[j] - x0, fy_free[j] - y0)]
    mask = fk.region_mask(*runs, start_root, bw)

    def reached(x, y):
        return 0 <= x - x0 < bw and 0 <= y - y0 < y1 - y0 and bool(mask[y - y0, x - x0])

    pw = cells.shape[1] + 2
    got = fk.region_targets(xs, ys, labels, cells.shape[1], keep, fx, fy, *runs, start_root, x0, y0, pw)
    ref = reference_targets(xs, ys, labels, keep, fx, fy, reached)
    for k, cell in ref.items():
        assert got[k] == (-1 if cell is None else (cell[1] + 1) * pw + cell[0] + 1)
    assert (got[~keep] == -1).all()


def test_known_bbox_matches_numpy():
    rng = np.random.default_rng(0)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 30, 2))
        cells = np.zeros((h, w), np.int8)
        for _ in range(int(rng.integers(0, 4))):
            cells[rng.integers(0, h), rng.integers(0, w)] = rng.choice([-5, 7])
        rows = np.flatnonzero(cells.any(axis=1))
        if rows.size == 0:
            expected = (0, 0, 0, 0)
        else:
            cols = np.flatnonzero(cells.any(axis=0))
            expected = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
        assert tuple(gk.known_bbox(cells)) == expected
