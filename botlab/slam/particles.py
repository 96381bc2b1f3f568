"""Particles as structure-of-arrays, normalised log-weights, resampling and the pose estimate."""

from __future__ import annotations

import numpy as np

from botlab.slam.resampling_kernels import gather, low_variance_indices


class Particles:
    """x, y, theta, weight arrays (float64, length n); weights always sum to 1."""

    def __init__(self, n: int):
        self.x = np.zeros(n)
        self.y = np.zeros(n)
        self.theta = np.zeros(n)
        self.weight = np.full(n, 1.0 / n)
        self._bx = np.empty(n)
        self._by = np.empty(n)
        self._bt = np.empty(n)

    def __len__(self) -> int:
        return self.x.size

    def set_all(self, pose, rng: np.random.Generator | None = None, spread_xy=0.0, spread_theta=0.0) -> None:
        n = self.x.size
        self.x[:] = pose[0]
        self.y[:] = pose[1]
        self.theta[:] = pose[2]
        if rng is not None and (spread_xy > 0 or spread_theta > 0):
            self.x += rng.normal(0.0, spread_xy, n)
            self.y += rng.normal(0.0, spread_xy, n)
            t = self.theta + rng.normal(0.0, spread_theta, n)
            self.theta[:] = np.arctan2(np.sin(t), np.cos(t))
        self.weight[:] = 1.0 / n

    def set_log_weights(self, log_w: np.ndarray) -> None:
        """Normalised weights from unnormalised log-weights (max subtracted: no underflow to all-zero)."""
        w = np.exp(log_w - np.max(log_w))
        self.weight[:] = w / w.sum()

    def effective_size(self) -> float:
        return float(1.0 / np.sum(self.weight * self.weight))

    def resample(self, rng: np.random.Generator) -> None:
        idx = low_variance_indices(self.weight, float(rng.random()))
        for arr, buf in ((self.x, self._bx), (self.y, self._by), (self.theta, self._bt)):
            gather(arr, idx, buf)
        self.x, self._bx = self._bx, self.x
        self.y, self._by = self._by, self.y
        self.theta, self._bt = self._bt, self.theta
        self.weight[:] = 1.0 / self.x.size

    def estimate(self, top_fraction: float = 0.1) -> tuple[float, float, float]:
        """Weighted mean of the best top_fraction of particles; circular mean for theta."""
        n = self.x.size
        k = max(1, int(np.ceil(n * top_fraction)))
        if k >= n:
            idx = np.arange(n)
        else:
            idx = np.argpartition(self.weight, n - k)[n - k :]
        w = self.weight[idx]
        total = w.sum()
        w = w / total if total > 0 else np.full(idx.size, 1.0 / idx.size)
        x = float(np.dot(w, self.x[idx]))
        y = float(np.dot(w, self.y[idx]))
        t = float(np.arctan2(np.dot(w, np.sin(self.theta[idx])), np.dot(w, np.cos(self.theta[idx]))))
        return x, y, t
