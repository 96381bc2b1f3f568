"""PNG figures of simulated runs: path vs trajectory, and commanded v and w over time (report Fig. 5/6)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path as FsPath

import numpy as np

from botlab.experiments.simrun import RunResult

_NAMES = {"pp": "pure pursuit", "rtr": "RTR"}


def _figure_module():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _title(r: RunResult) -> str:
    t = "timeout" if r.completion_time is None else f"{r.completion_time:.1f} s"
    pose = "" if r.extra.get("pose_source", "true") == "true" else ", pose from odometry"
    return (f"{r.label}: {_NAMES.get(r.controller, r.controller)} ({r.backend}{pose}) - {t}, "
            f"cross-track RMS {100 * r.cross_track_rms:.1f} cm")


def _draw_xy(ax, r: RunResult, color: str, label: str) -> None:
    if r.segments is not None:
        for x1, y1, x2, y2 in r.segments:
            ax.plot([x1, x2], [y1, y2], color="0.3", lw=1.5)
    ax.plot(r.ref[:, 0], r.ref[:, 1], "--", color="tab:green", lw=1.2, label="path")
    ax.plot(r.ref[:, 0], r.ref[:, 1], ".", color="tab:green", ms=4)
    ax.plot(r.poses[:, 0], r.poses[:, 1], color=color, lw=1.0, label=label)
    ax.plot(r.poses[-1, 0], r.poses[-1, 1], "o", color=color, ms=4)

    pts = np.vstack([r.ref[:, :2], r.poses[:, :2]])
    lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3  # the run, not the whole world
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_runs(results: Sequence[RunResult], out: str | FsPath) -> FsPath:
    """One PNG: a row per run, with the path and trajectory on the left, v(t) and w(t) on the right."""
    plt = _figure_module()
    out = FsPath(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = len(results)
    fig = plt.figure(figsize=(12, 5 * n))
    grid = fig.add_gridspec(2 * n, 2, width_ratios=(1, 1.4))
    colors = ("tab:blue", "tab:red", "tab:purple", "tab:orange")
    for k, r in enumerate(results):
        color = colors[k % len(colors)]
        ax = fig.add_subplot(grid[2 * k: 2 * k + 2, 0])
        _draw_xy(ax, r, color, "trajectory (TRUE_POSE)")
        ax.set_title(_title(r), fontsize=9)
        ax.legend(loc="best", fontsize=8)
        av = fig.add_subplot(grid[2 * k, 1])
        av.plot(r.cmd_times, r.cmd_v, color=color, lw=1.0)
        av.set_ylabel("v (m/s)")
        av.grid(alpha=0.3)
        av.set_title("commanded velocities", fontsize=9)
        aw = fig.add_subplot(grid[2 * k + 1, 1], sharex=av)
        aw.plot(r.cmd_times, r.cmd_w, color=color, lw=1.0)
        aw.set_ylabel("w (rad/s)")
        aw.set_xlabel("time since the path was sent (s)")
        aw.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
