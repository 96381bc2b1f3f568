"""Every conversion between LCM messages and what goes over the page's WebSocket, in one place.

To the page: small things as JSON objects (a type `t` and fields); bulky ones (map,
particles, lidar, frontiers) as binary frames: a little-endian uint32 header length,
the JSON header, zero padding to a multiple of 4 bytes, then the payload, so the page
reads float32 arrays straight out of it. The map goes whole once, then as deltas
(indices and values of the cells that changed).
From the page: commands (botlab.gui.commands) become LCM messages in the profile's types.
"""

from __future__ import annotations

import json
import math
import struct

import numpy as np

from botlab.channels import ChannelProfile
from botlab.msgs.mbot_lcm_msgs.timestamp_t import timestamp_t
from botlab.wire.generations import generation

_HEADER_LEN = struct.Struct("<I")
Frame = tuple[dict, bytes]  # a binary frame before encoding: (header, payload)


# ---- frame encoding ----------------------------------------------------------------------------
def text_frame(frame: dict) -> str:
    return json.dumps(frame, separators=(",", ":"), allow_nan=False)


def binary_frame(header: dict, payload: bytes | np.ndarray = b"") -> bytes:
    """uint32 header length + JSON header + padding to 4 bytes + payload."""
    head = json.dumps(header, separators=(",", ":"), allow_nan=False).encode()
    pad = (-(_HEADER_LEN.size + len(head))) % 4
    body = payload.tobytes() if isinstance(payload, np.ndarray) else bytes(payload)
    return _HEADER_LEN.pack(len(head)) + head + b" " * pad + body


def split_binary_frame(data: bytes) -> tuple[dict, bytes]:
    """The inverse of binary_frame (for tests and tools)."""
    (n,) = _HEADER_LEN.unpack_from(data)
    start = _HEADER_LEN.size + n
    start += (-start) % 4
    return json.loads(data[_HEADER_LEN.size:_HEADER_LEN.size + n]), data[start:]


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


# ---- LCM -> page ---------------------------------------------------------------------------------
def pose_frame(role: str, channel: str, msg) -> dict | None:
    x, y, theta = float(msg.x), float(msg.y), float(msg.theta)
    if not _finite(x, y, theta):
        return None
    return {"t": "pose", "role": role, "ch": channel, "utime": int(msg.utime), "x": x, "y": y, "theta": theta}


def path_poses(msg) -> np.ndarray:
    """(n, 3) float64 poses of a path2D_t / robot_path_t, non-finite rows dropped."""
    n = min(int(msg.path_length), len(msg.path))
    poses = np.array([(p.x, p.y, p.theta) for p in msg.path[:max(n, 0)]], dtype=np.float64).reshape(-1, 3)
    return poses[np.isfinite(poses).all(axis=1)]


def path_frame(channel: str, poses: np.ndarray, utime: int) -> dict:
    return {"t": "path", "ch": channel, "utime": int(utime), "poses": np.round(poses, 4).tolist()}


def particles_frame(msg, max_particles: int) -> Frame:
    """float32 (x, y, theta, weight) per particle, evenly sub-sampled to max_particles."""
    n = min(int(msg.num_particles), len(msg.particles))
    step = max(1, math.ceil(n / max_particles))
    chosen = msg.particles[:n:step]
    data = np.array([(p.pose.x, p.pose.y, p.pose.theta, p.weight) for p in chosen], dtype=np.float32).reshape(-1, 4)
    data = data[np.isfinite(data).all(axis=1)]
    return {"t": "particles", "utime": int(msg.utime), "n": int(len(data)), "total": n}, data.tobytes()


def lidar_frame(msg, pose: tuple[float, float, float] | None, clockwise: bool) -> Frame | None:
    """The ray end points as float32 (x, y) pairs: in the world from `pose` (the latest SLAM pose), else in
    the robot frame (header frame='robot'). clockwise: the W20 / 2017 thetas (ray angle = theta - thetas)."""
    n = int(msg.num_ranges)
    if n < 0 or len(msg.ranges) != n or len(msg.thetas) != n:
        return None
    r = np.asarray(msg.ranges, dtype=np.float64)
    a = np.asarray(msg.thetas, dtype=np.float64)
    if clockwise:
        a = -a
    ok = np.isfinite(r) & np.isfinite(a) & (r > 0.0)
    r, a = r[ok], a[ok]
    header = {"t": "lidar", "utime": int(msg.utime), "n": int(r.size), "frame": "robot"}
    if pose is not None:
        x, y, theta = pose
        a = a + theta
        pts = np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)
        header.update(frame="world", origin=[x, y, theta])
    else:
        pts = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return header, pts.astype(np.float32).tobytes()


def map_full_frame(cells: np.ndarray, origin: tuple[float, float], meters_per_cell: float, utime: int) -> Frame:
    """The whole grid: int8 log-odds, row y=0 (the bottom of the world) first."""
    h, w = cells.shape
    header = {"t": "map", "full": True, "utime": int(utime), "width": int(w), "height": int(h),
              "origin": [float(origin[0]), float(origin[1])], "res": float(meters_per_cell)}
    return header, np.ascontiguousarray(cells, dtype=np.int8).tobytes()


def map_delta_frame(before: np.ndarray, after: np.ndarray, utime: int) -> Frame | None:
    """The cells that changed between two grids of one shape: uint32 indices then int8 values; None if none."""
    changed = np.flatnonzero(before.ravel() != after.ravel()).astype(np.uint32)
    if changed.size == 0:
        return None
    values = after.ravel()[changed].astype(np.int8)
    pad = np.zeros((-values.size) % 4, np.int8)
    header = {"t": "map", "full": False, "utime": int(utime), "n": int(changed.size)}
    return header, changed.tobytes() + values.tobytes() + pad.tobytes()


def frontiers_frame(cells: np.ndarray, origin: tuple[float, float], meters_per_cell: float, utime: int) -> Frame:
    """Frontier cells (free cells that touch unknown ones) as float32 (x, y) cell centres in the world."""
    from botlab.planning.frontiers import frontier_mask

    ys, xs = np.nonzero(frontier_mask(cells))
    pts = np.stack([origin[0] + (xs + 0.5) * meters_per_cell, origin[1] + (ys + 0.5) * meters_per_cell], axis=1)
    return {"t": "frontiers", "utime": int(utime), "n": int(len(pts))}, pts.astype(np.float32).tobytes()


def exploration_frame(msg) -> dict:
    from botlab.planning.explorer import STATE_NAMES, STATUS_NAMES

    state, status = int(msg.state), int(msg.status)
    return {"t": "explore", "utime": int(msg.utime), "state": STATE_NAMES.get(state, str(state)),
            "status": STATUS_NAMES.get(status, str(status))}


SLAM_MODE_NAMES = {0: "mapping only", 1: "action only", 2: "localization only", 3: "full SLAM", 99: "idle",
                   -1: "invalid"}


def slam_status_frame(msg) -> dict:
    mode = int(msg.slam_mode)
    return {"t": "slam", "utime": int(msg.utime), "mode": SLAM_MODE_NAMES.get(mode, str(mode)),
            "map_path": str(msg.map_path)[:512]}


def drive_values(msg) -> tuple[float, float]:
    """(vx, wz) of a twist2D_t (F24) or an mbot_motor_command_t (W20)."""
    if hasattr(msg, "trans_v"):
        return float(msg.trans_v), float(msg.angular_v)
    return float(msg.vx), float(msg.wz)


def drive_frame(msg, source: str) -> dict | None:
    vx, wz = drive_values(msg)
    if not _finite(vx, wz):
        return None
    return {"t": "drive", "utime": int(msg.utime), "vx": vx, "wz": wz, "source": source}


def analog_frame(msg) -> dict:
    volts = [float(v) if math.isfinite(v) else None for v in msg.volts]
    return {"t": "board", "utime": int(msg.utime), "volts": volts}


def apriltags_frame(msg, frame: str) -> dict:
    """Tag ids and positions; frame 'camera' (as detected) or 'world' (placed through the SLAM pose)."""
    tags = []
    for det in msg.detections[:max(0, min(int(msg.array_size), 64))]:
        p = det.pose
        if _finite(p.x, p.y, p.z):
            tags.append({"id": int(det.tag_id), "x": float(p.x), "y": float(p.y), "z": float(p.z)})
    return {"t": "tags", "frame": frame, "utime": int(msg.utime), "tags": tags}


MAX_CAMERA_BYTES = 1 << 20  # a JPEG larger than this is not forwarded (a viewer's stream is far smaller)


def camera_frame(msg) -> Frame | None:
    """A camera_jpeg_t's JPEG as it is (the page decodes it); None when it is not a JPEG or too large."""
    data = bytes(msg.data)
    if not (2 < len(data) <= MAX_CAMERA_BYTES) or data[:2] != b"\xff\xd8" or int(msg.size) != len(data):
        return None
    header = {"t": "camera", "utime": int(msg.utime), "width": int(msg.width), "height": int(msg.height)}
    return header, data


# ---- page -> LCM ---------------------------------------------------------------------------------
def drive_message(profile: ChannelProfile, utime: int, vx: float, wz: float):
    """The drive command in the profile's own type (twist2D_t for F24, mbot_motor_command_t for W20)."""
    return generation(profile).drive_command(utime, vx, wz)


def stamp_message(utime: int):
    """A bare timestamp_t: what EXPLORATION_PAUSE and EXPLORATION_RESUME carry."""
    msg = timestamp_t()
    msg.utime = int(utime)
    return msg


def goal_message(profile: ChannelProfile, utime: int, x: float, y: float, theta: float | None):
    """PATH_REQUEST (planner_request_t, planned) for F24; BOTGUI_GOAL (a bare pose) for W20."""
    return generation(profile).goal_request(utime, x, y, theta)


def path_message(profile: ChannelProfile, utime: int, poses: np.ndarray):
    """A CONTROLLER_PATH of the given (n, 3) poses; one pose means "no path": the controller stops."""
    return generation(profile).path(utime, np.asarray(poses, dtype=np.float64).reshape(-1, 3))


SLAM_MODE_VALUES = {"mapping": 0, "localization": 2, "full": 3}


def slam_reset_message(utime: int, mode: str, map_path: str, retain_pose: bool):
    from botlab.msgs.mbot_lcm_msgs.mbot_slam_reset_t import mbot_slam_reset_t

    msg = mbot_slam_reset_t()
    msg.utime, msg.slam_mode = int(utime), SLAM_MODE_VALUES[mode]
    msg.slam_map_location, msg.retain_pose = map_path, bool(retain_pose)
    return msg
