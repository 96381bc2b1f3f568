"""ParticleFilter: Monte Carlo localization on a likelihood field, apart from the mapping orchestration.

It owns the particles, their random stream, the action model that moves them, and the augmented-MCL
likelihood averages; SlamCore decides when each step runs (mode, motion thresholds, map state) and
times it. The per-particle work is in the kernels behind ActionModel, LikelihoodField and Particles.
"""

from __future__ import annotations

import math

import numpy as np

from botlab.maps import OccupancyGrid
from botlab.slam.action_model import ActionModel
from botlab.slam.params import SlamParams
from botlab.slam.particles import Particles
from botlab.slam.sensor_model import LikelihoodField

Pose = tuple[float, float, float]


class ParticleFilter:
    """Particles moved by the action model, weighted by a likelihood field, resampled; estimate() is the pose."""

    def __init__(self, params: SlamParams, field: LikelihoodField, seed: int = 0):
        self.params = params
        self.field = field
        self.rng = np.random.default_rng(seed)
        self.action = ActionModel(params)
        self.particles = Particles(params.num_particles)
        self.last_scores: np.ndarray | None = None
        # augmented MCL: short- and long-term averages of the per-ray likelihood (0: none yet)
        self.w_slow = 0.0
        self.w_fast = 0.0

    def __len__(self) -> int:
        return len(self.particles)

    # ------------------------------------------------------------------ (re)starts
    def reset(self, pose: Pose) -> None:
        """Every particle near `pose` (the configured initial spread), a new odometry increment, no history."""
        p = self.params
        self.particles.set_all(pose, self.rng, p.initial_spread_xy, p.initial_spread_theta)
        self.action.reset()
        self.w_slow = self.w_fast = 0.0

    def hold(self, pose: Pose) -> None:
        """Every particle exactly at `pose` and a new odometry increment (a mode switch keeping the pose)."""
        self.action.reset()
        self.particles.set_all(pose)

    def spread_over_free(self, grid: OccupancyGrid) -> Pose:
        """Global localization: particles uniform over the free cells of `grid`, random headings, equal
        weights; returns the (uninformative) estimate over all of them."""
        n = len(self.particles)
        self._sample_free(grid, np.arange(n))
        self.particles.weight[:] = 1.0 / n
        self.action.reset()
        return self.particles.estimate(1.0)

    def _sample_free(self, grid: OccupancyGrid, idx: np.ndarray) -> None:
        free_y, free_x = np.nonzero(grid.cells < 0)
        if free_x.size == 0:
            return
        pick = self.rng.integers(0, free_x.size, idx.size)
        res = grid.meters_per_cell
        p = self.particles
        p.x[idx] = grid.origin_x + (free_x[pick] + self.rng.random(idx.size)) * res
        p.y[idx] = grid.origin_y + (free_y[pick] + self.rng.random(idx.size)) * res
        p.theta[idx] = self.rng.uniform(-math.pi, math.pi, idx.size)

    # ------------------------------------------------------------------ one filter update
    def predict(self) -> None:
        """Move every particle by the action model's last odometry increment (sampled noise)."""
        parts = self.particles
        self.action.apply(parts.x, parts.y, parts.theta, self.rng)

    def estimate(self) -> Pose:
        """Weighted mean of the best `estimate_top_fraction` of the particles."""
        return self.particles.estimate(self.params.estimate_top_fraction)

    def weigh(self, sx: np.ndarray, sy: np.ndarray) -> Pose:
        """Weight the particles by the scan's end points (robot frame, at least one) and return the estimate."""
        parts = self.particles
        scores = self.field.score(parts.x, parts.y, parts.theta, sx, sy)
        self.last_scores = scores
        log_w = np.log(np.maximum(parts.weight, 1e-300)) + self.params.beam_weight * scores
        parts.set_log_weights(log_w)
        return self.estimate()

    def track_likelihood(self, rays: int) -> None:
        """Update the short- and long-term averages of the last weighing's per-ray likelihood."""
        if self.last_scores is None or rays <= 0:
            return
        p = self.params
        w_avg = float(np.mean(np.exp(self.last_scores / rays)))
        if self.w_slow == 0.0:
            self.w_slow = self.w_fast = w_avg
        else:
            self.w_slow += p.alpha_slow * (w_avg - self.w_slow)
            self.w_fast += p.alpha_fast * (w_avg - self.w_fast)

    def resample_if_degenerate(self) -> bool:
        """Low-variance resampling when the effective sample size is below resample_neff_ratio of n."""
        parts = self.particles
        if parts.effective_size() < self.params.resample_neff_ratio * len(parts):
            parts.resample(self.rng)
            return True
        return False

    def inject_random(self, grid: OccupancyGrid) -> int:
        """Augmented MCL: replace a share of the particles (the short-term likelihood falling behind the
        long-term one, at most max_injection_fraction) by random free-space ones; returns how many."""
        if self.w_slow <= 0.0:
            return 0
        parts = self.particles
        frac = min(max(0.0, 1.0 - self.w_fast / self.w_slow), self.params.max_injection_fraction)
        k = int(frac * len(parts))
        if k > 0:
            idx = self.rng.choice(len(parts), k, replace=False)
            self._sample_free(grid, idx)
            parts.weight[:] = 1.0 / len(parts)
        return k
