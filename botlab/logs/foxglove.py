"""botlab's messages as Foxglove's well-known schemas, so Foxglove / Lichtblick draw them without set-up.

- a scan (lidar_t) -> foxglove.LaserScan in frame `base_link` (counter-clockwise, evenly spaced: rays
  are binned onto the scan's median angular step, empty bins range 0; W20's clockwise thetas are turned around);
- an occupancy grid -> foxglove.Grid in frame `map` (one int8 field, the log-odds), row 0 at the origin;
- a pose (pose2D_t and its aliases) -> foxglove.PoseInFrame in `map`; the SLAM pose (or the true pose
  when there is no SLAM) also -> foxglove.FrameTransform map -> base_link on /tf, which places the scans;
- a path -> foxglove.PosesInFrame in `map`.

The schemas are JSON Schema (`jsonschema` encoding) with the field names of Foxglove's schemas.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

MAP_FRAME = "map"
ROBOT_FRAME = "base_link"

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_VEC2 = {"type": "object", "properties": {k: {"type": "number"} for k in "xy"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_FIELD = {"type": "object", "properties": {"name": {"type": "string"}, "offset": {"type": "integer"},
                                           "type": {"type": "integer"}}}
_NUMBERS = {"type": "array", "items": {"type": "number"}}


def _schema(title: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "properties": props}


SCHEMAS = {
    "foxglove.LaserScan": _schema("foxglove.LaserScan", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE, "start_angle": {"type": "number"},
        "end_angle": {"type": "number"}, "ranges": _NUMBERS, "intensities": _NUMBERS}),
    "foxglove.Grid": _schema("foxglove.Grid", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE, "column_count": {"type": "integer"},
        "cell_size": _VEC2, "row_stride": {"type": "integer"}, "cell_stride": {"type": "integer"},
        "fields": {"type": "array", "items": _FIELD},
        "data": {"type": "string", "contentEncoding": "base64"}}),
    "foxglove.PoseInFrame": _schema("foxglove.PoseInFrame", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}),
    "foxglove.PosesInFrame": _schema("foxglove.PosesInFrame", {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "poses": {"type": "array", "items": _POSE}}),
    "foxglove.FrameTransform": _schema("foxglove.FrameTransform", {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}),
}
INT8 = 2  # foxglove.NumericType


def stamp(utime: int) -> dict[str, int]:
    utime = max(0, int(utime))
    return {"sec": utime // 1_000_000, "nsec": (utime % 1_000_000) * 1000}


def planar_pose(x: float, y: float, theta: float) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)}}


_IDENTITY = planar_pose(0.0, 0.0, 0.0)


def kind_of(msg: Any) -> str | None:
    """Which well-known schema a message fits: scan, grid, pose, path, or None."""
    if hasattr(msg, "ranges") and hasattr(msg, "thetas"):
        return "scan"
    if hasattr(msg, "cells") and hasattr(msg, "meters_per_cell"):
        return "grid"
    if hasattr(msg, "path") and hasattr(msg, "path_length"):
        return "path"
    if all(hasattr(msg, f) for f in ("x", "y", "theta", "utime")):
        return "pose"
    return None


def laser_scan(msg: Any, clockwise: bool) -> dict[str, Any]:
    thetas = np.asarray(msg.thetas, dtype=np.float64)
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    intens = np.asarray(msg.intensities, dtype=np.float64) if len(msg.intensities) == len(ranges) \
        else np.zeros(len(ranges))
    out = {"timestamp": stamp(msg.utime), "frame_id": ROBOT_FRAME, "pose": _IDENTITY,
           "start_angle": 0.0, "end_angle": 0.0, "ranges": [], "intensities": []}
    if len(thetas) == 0:
        return out
    angles = np.mod(-thetas if clockwise else thetas, 2 * math.pi)
    steps = np.abs(np.diff(np.sort(angles)))
    steps = steps[steps > 1e-6]
    step = float(np.median(steps)) if steps.size else 2 * math.pi
    bins = max(1, int(round(2 * math.pi / step)))
    step = 2 * math.pi / bins
    idx = np.round(angles / step).astype(np.int64) % bins
    binned = np.zeros(bins)  # empty bins: range 0, this stack's 'no return'
    binned_i = np.zeros(bins)
    valid = np.isfinite(ranges) & (ranges > 0)
    binned[idx[valid]] = ranges[valid]
    binned_i[idx[valid]] = intens[valid]
    out.update(start_angle=0.0, end_angle=step * (bins - 1), ranges=binned.tolist(), intensities=binned_i.tolist())
    return out


def grid(msg: Any) -> dict[str, Any]:
    cells = np.asarray(msg.cells, dtype=np.int8)
    return {"timestamp": stamp(msg.utime), "frame_id": MAP_FRAME,
            "pose": planar_pose(msg.origin_x, msg.origin_y, 0.0), "column_count": int(msg.width),
            "cell_size": {"x": float(msg.meters_per_cell), "y": float(msg.meters_per_cell)},
            "row_stride": int(msg.width), "cell_stride": 1,
            "fields": [{"name": "log_odds", "offset": 0, "type": INT8}],
            "data": base64.b64encode(cells.tobytes()).decode("ascii")}


def pose_in_frame(msg: Any) -> dict[str, Any]:
    return {"timestamp": stamp(msg.utime), "frame_id": MAP_FRAME, "pose": planar_pose(msg.x, msg.y, msg.theta)}


def frame_transform(msg: Any) -> dict[str, Any]:
    pose = planar_pose(msg.x, msg.y, msg.theta)
    return {"timestamp": stamp(msg.utime), "parent_frame_id": MAP_FRAME, "child_frame_id": ROBOT_FRAME,
            "translation": pose["position"], "rotation": pose["orientation"]}


def poses_in_frame(msg: Any) -> dict[str, Any]:
    return {"timestamp": stamp(msg.utime), "frame_id": MAP_FRAME,
            "poses": [planar_pose(p.x, p.y, p.theta) for p in msg.path[:msg.path_length]]}
