"""Plots of a sweep: for each job kind, its main metric against each swept parameter (PNG).

Each panel shows every job (small grey dots) and, for each input, the mean over the other
parameters' values at each value of this one (a line per input, up to MAX_LINES inputs; past
that, one line over all inputs): inputs differ more than settings, so one mean would hide the trend.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from botlab.batch.kinds import KINDS
from botlab.batch.table import Table, parse_value

MAX_LINES = 8


def _x(values: list) -> tuple[np.ndarray, list[str] | None]:
    """Numeric positions for parameter values; categories (bools, strings) get ticks."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float), None
    labels = sorted({json_label(v) for v in values})
    return np.asarray([labels.index(json_label(v)) for v in values], dtype=float), labels


def json_label(v) -> str:
    return str(v).lower() if isinstance(v, bool) else str(v)


def plot_sweep(table: Table, spec, out: Path) -> dict[str, Path]:
    """One PNG per job kind (its primary metric, or the spec's python metric) with a panel per swept key."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    swept = [k for k in spec.space.swept]
    written: dict[str, Path] = {}
    if not swept:
        return written
    for kind_name in dict.fromkeys(r["kind"] for r in table.job_rows()):
        kind = KINDS[kind_name]
        jobs = [r for r in table.job_rows() if r["kind"] == kind_name and r["status"] == "ok"]
        metric = kind.primary or next((c for c in table.metric_columns if any(r.get(c) for r in jobs)), "")
        if not metric or not jobs:
            continue
        inputs = list(dict.fromkeys(r["input"] for r in jobs))
        groups = {label: [k for k, r in enumerate(jobs) if r["input"] == label] for label in inputs}
        if len(groups) > MAX_LINES:
            groups = {f"all {len(inputs)} inputs": list(range(len(jobs)))}
        fig, axes = plt.subplots(1, len(swept), figsize=(4.2 * len(swept), 3.6), squeeze=False)
        for ax, key in zip(axes[0], swept):
            xs, labels = _x([parse_value(r[key], key) for r in jobs])
            ys = np.array([float(r[metric]) if r[metric] else math.nan for r in jobs])
            ax.scatter(xs, ys, s=8, color="0.6", label="jobs")
            levels = np.unique(xs)
            for label, members in groups.items():
                gx, gy = xs[members], ys[members]
                line = [np.nanmean(gy[gx == v]) if np.any(~np.isnan(gy[gx == v])) else math.nan for v in levels]
                ax.plot(levels, line, marker="o", markersize=3, label=Path(label).name or label)
            if labels:
                ax.set_xticks(range(len(labels)), labels)
            elif levels.size > 2 and levels.min() > 0 and levels.max() / levels.min() >= 20:
                ax.set_xscale("log")
            ax.set_xlabel(key)
            ax.set_ylabel(metric)
            ax.grid(alpha=0.3)
        axes[0][0].legend(fontsize=7)
        better = "higher" if kind.metric(metric).higher_is_better else "lower"
        fig.suptitle(f"{spec.name}: {kind_name} {metric} ({better} is better)")
        fig.tight_layout()
        path = out / f"plot_{kind_name}_{metric}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written[f"plot {kind_name}"] = path
    return written
