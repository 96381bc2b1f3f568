"""A path to follow as structure-of-arrays (xs, ys, thetas, cumulative length), from path2D_t or arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Path:
    """Vertices of a polyline with the heading wanted at each; `cum[i]` is the arc length to vertex i."""

    xs: np.ndarray
    ys: np.ndarray
    thetas: np.ndarray
    cum: np.ndarray

    @classmethod
    def from_arrays(cls, xs, ys, thetas=None) -> Path:
        """Build from coordinates; repeated vertices are merged (the last heading wins). NaN raises ValueError."""
        xs = np.asarray(xs, dtype=np.float64).ravel()
        ys = np.asarray(ys, dtype=np.float64).ravel()
        thetas = np.zeros_like(xs) if thetas is None else np.asarray(thetas, dtype=np.float64).ravel()
        if not (xs.size == ys.size == thetas.size):
            raise ValueError("path arrays differ in length")
        if not (np.isfinite(xs).all() and np.isfinite(ys).all() and np.isfinite(thetas).all()):
            raise ValueError("path has non-finite coordinates")
        if xs.size > 1:
            step = np.hypot(np.diff(xs), np.diff(ys))
            keep = np.append(step > 1e-9, True)  # drop a vertex equal to its successor
            xs, ys, thetas = xs[keep], ys[keep], thetas[keep]
        cum = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys))))) if xs.size else np.zeros(0)
        return cls(xs, ys, thetas, cum)

    @classmethod
    def from_message(cls, msg) -> Path:
        """From a path2D_t / robot_path_t (only the first path_length poses count)."""
        poses = list(msg.path)[: max(0, int(msg.path_length))]
        return cls.from_arrays([p.x for p in poses], [p.y for p in poses], [p.theta for p in poses])

    def __len__(self) -> int:
        return int(self.xs.size)

    @property
    def length(self) -> float:
        return float(self.cum[-1]) if self.cum.size else 0.0

    def arc_length_at(self, seg: int, t: float) -> float:
        return float(self.cum[seg] + t * (self.cum[seg + 1] - self.cum[seg])) if len(self) > 1 else 0.0


def to_message(xs, ys, thetas, utime: int = 0):
    """A path2D_t carrying the given vertices (what the planner publishes on CONTROLLER_PATH)."""
    from botlab.msgs.mbot_lcm_msgs import path2D_t, pose2D_t

    msg = path2D_t()
    msg.utime = int(utime)
    for x, y, th in zip(xs, ys, thetas):
        p = pose2D_t()
        p.utime = int(utime)
        p.x, p.y, p.theta = float(x), float(y), float(th)
        msg.path.append(p)
    msg.path_length = len(msg.path)
    return msg


def square_path(size: float = 1.0, loops: int = 1, start=(0.0, 0.0, 0.0)):
    """The drive-square checkpoint: corners of a `size` square, counter-clockwise, `loops` times.

    Starts at `start` (x, y, heading along the first edge) and ends there; every
    vertex's heading is the direction of the edge leaving it, the last one the
    start heading. Returns (xs, ys, thetas).
    """
    x0, y0, th0 = start
    corners = [(0.0, 0.0), (size, 0.0), (size, size), (0.0, size)]
    c, s = np.cos(th0), np.sin(th0)
    xs, ys, ths = [], [], []
    for _ in range(loops):
        for k, (u, v) in enumerate(corners):
            xs.append(x0 + c * u - s * v)
            ys.append(y0 + s * u + c * v)
            ths.append(float(np.arctan2(np.sin(th0 + k * np.pi / 2), np.cos(th0 + k * np.pi / 2))))
    xs.append(x0)
    ys.append(y0)
    ths.append(th0)
    return np.array(xs), np.array(ys), np.array(ths)
