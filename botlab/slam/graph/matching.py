"""Scan-to-submap matching: build a matching grid from some nodes' scans, search a window, refine.

Orchestration around matching_kernels: validates shapes, sizes the grid, and turns a
search plus refinement into a Match (the pose and how well the scan fits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from botlab.slam.graph.matching_kernels import bnb_search, pyramid, refine_pose, splat_segments
from botlab.slam.graph.params import GraphParams

LEVELS = 4  # branch and bound from blocks of 2**LEVELS cells (16: 0.48 m at 3 cm)


@dataclass
class ScanPoints:
    """A scan's points in the robot frame, and which neighbours join into wall segments."""

    x: np.ndarray
    y: np.ndarray
    joined: np.ndarray  # bool: point i and i+1 form a segment

    @property
    def size(self) -> int:
        return int(self.x.size)


def scan_points(ranges, angles, mount, min_range: float, max_range: float, segment_gap: float) -> ScanPoints:
    """Robot-frame points of the valid rays (min_range <= r < max_range), the lidar at `mount` (x, y, yaw)."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    ok = np.isfinite(r) & (r >= min_range) & (r < max_range)
    r, a = r[ok], a[ok]
    order = np.argsort(a, kind="stable")
    r, a = r[order], a[order]
    lx, ly = r * np.cos(a), r * np.sin(a)
    c, s = math.cos(mount[2]), math.sin(mount[2])
    x = mount[0] + c * lx - s * ly
    y = mount[1] + s * lx + c * ly
    joined = np.zeros(x.size, dtype=np.bool_)
    if x.size > 1:
        gap = np.hypot(np.diff(x), np.diff(y))
        da = np.diff(a)
        # neighbours on one wall are about r * dtheta apart, more when the wall is seen at a slant
        limit = np.minimum(np.maximum(segment_gap, 4.0 * np.minimum(r[:-1], r[1:]) * da), 3 * segment_gap)
        joined[:-1] = (gap < limit) & (da < 3.0 * np.median(da) + 1e-9)
    return ScanPoints(x, y, joined)


def within(points: ScanPoints, max_range: float) -> ScanPoints:
    """The points nearer than max_range to the robot (segments kept where both ends stay)."""
    keep = np.hypot(points.x, points.y) < max_range
    if keep.all():
        return points
    joined = points.joined & keep & np.roll(keep, -1)
    return ScanPoints(points.x[keep], points.y[keep], joined[keep])


def region_of(points: ScanPoints, pose, margin: float) -> tuple[float, float, float, float]:
    """Bounding box of the points at pose, grown by margin."""
    wx, wy = world_points(points, pose)
    if wx.size == 0:
        return (pose[0] - margin, pose[0] + margin, pose[1] - margin, pose[1] + margin)
    return (float(wx.min()) - margin, float(wx.max()) + margin, float(wy.min()) - margin, float(wy.max()) + margin)


def world_points(points: ScanPoints, pose) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[0] + c * points.x - s * points.y, pose[1] + s * points.x + c * points.y


@dataclass
class MatchGrid:
    """A submap's matching grid and its max pyramid, with the grid's frame."""

    pyramid: np.ndarray  # float32 (LEVELS + 1, h, w): [0] the grid, [h] its maxima over 2**h blocks
    origin_x: float
    origin_y: float
    resolution: float


def build_grid(scans: list[ScanPoints], poses, params: GraphParams, margin: float,
               region: tuple[float, float, float, float] | None = None) -> MatchGrid | None:
    """The matching grid of these scans at these poses, `margin` (m) beyond their points, cut to
    `region` (xmin, xmax, ymin, ymax) when given: where the scan to match can land."""
    xs, ys, js = [], [], []
    for pts, pose in zip(scans, poses):
        if pts.size == 0:
            continue
        wx, wy = world_points(pts, pose)
        xs.append(wx); ys.append(wy); js.append(pts.joined)
    if not xs:
        return None
    x = np.concatenate(xs); y = np.concatenate(ys); j = np.concatenate(js)
    res = params.resolution
    lo_x, hi_x, lo_y, hi_y = x.min() - margin, x.max() + margin, y.min() - margin, y.max() + margin
    if region is not None:
        lo_x, hi_x = max(lo_x, region[0]), min(hi_x, region[1])
        lo_y, hi_y = max(lo_y, region[2]), min(hi_y, region[3])
        if lo_x >= hi_x or lo_y >= hi_y:
            return None
    ox = float(np.floor(lo_x / res) * res)
    oy = float(np.floor(lo_y / res) * res)
    w = int(np.ceil((hi_x - ox) / res)) + 1
    h = int(np.ceil((hi_y - oy) / res)) + 1
    grid = np.zeros((h, w), dtype=np.float32)
    splat_segments(grid, ox, oy, res, x, y, j, params.sigma, 3.0 * params.sigma)
    return MatchGrid(pyramid(grid, LEVELS), ox, oy, res)


@dataclass
class Match:
    pose: tuple[float, float, float]
    score: float  # mean grid value at the scan's points after refinement (0..1)
    search_score: float  # the same from the correlative search alone
    candidates: int


def match(mg: MatchGrid, points: ScanPoints, guess, window_xy: float, window_theta: float,
          params: GraphParams) -> Match | None:
    """Best pose of `points` in the window about `guess`, refined; None when the scan has no point."""
    if points.size == 0:
        return None
    res = mg.resolution
    w = int(math.ceil(window_xy / res))
    na = int(math.ceil(window_theta / params.angle_step))
    angles = params.angle_step * np.arange(-na, na + 1, dtype=np.float64)
    best, dx, dy, da, scored = bnb_search(mg.pyramid, mg.origin_x, mg.origin_y, res,
                                          points.x, points.y, float(guess[0]), float(guess[1]), float(guess[2]),
                                          angles, w, w)
    x, y, th, score = refine_pose(mg.pyramid[0], mg.origin_x, mg.origin_y, res, points.x, points.y,
                                  float(guess[0]) + dx, float(guess[1]) + dy, float(guess[2]) + da,
                                  params.refine_iterations)
    return Match((float(x), float(y), float(math.remainder(th, math.tau))), float(score),
                 float(best) / points.size, int(scored))
