"""Tag tracking against a whole-frame search on every frame: CPU time per frame, same tags, same corners.

Two sequences:
- simulated: the simulated camera on a robot driving towards a wall of tags while turning
  (tags of 4 to 8 cm, 0.5 to 1.7 m away, some coming into and leaving the view);
- the shared photographs, each repeated as a still camera would see it (a single photo
  is no moving sequence: this measures the saving on real texture, nothing about motion).
Every frame is rendered (or read) first; both detectors then run on the same frames, timed
with the process's CPU time.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from botlab.sim.camera import SimCamera, TagPlacement, world_from_camera
from botlab.vision.detector import Detection, TagDetector, tag_side
from botlab.vision.mount import CameraMount
from botlab.vision.tracking import TagTracker, TrackingParams

WALLS = np.array([[2.0, -1.5, 2.0, 1.5], [-0.5, 1.5, 2.0, 1.5], [-0.5, -1.5, 2.0, -1.5]])
TAGS = [TagPlacement.upright(i, 2.0 - 0.001, y, z, math.pi, s) for i, y, z, s in
        ((3, -0.45, 0.10, 0.08), (11, -0.15, 0.06, 0.04), (27, 0.10, 0.12, 0.06), (42, 0.40, 0.07, 0.04),
         (58, 0.75, 0.10, 0.08), (77, -0.80, 0.08, 0.06))] + \
       [TagPlacement.upright(120, 1.2, 1.5 - 0.001, 0.08, -math.pi / 2, 0.08)]


def simulated_frames(count: int = 100, seed: int = 5) -> list[np.ndarray]:
    """The camera's frames, 10 a second, on a robot driving 0.12 m/s forward while turning 0.2 rad/s back and forth
    (from 1.8 to 0.6 m before the tag wall)."""
    cam = SimCamera(seed=seed)
    T_rc = CameraMount().robot_from_camera()
    frames = []
    x, y, theta = 0.2, 0.0, 0.0
    for k in range(count):
        frames.append(cam.render(world_from_camera(x, y, theta, T_rc), TAGS, WALLS).image)
        w = 0.2 * math.sin(2 * math.pi * k / 60)
        x, y, theta = x + 0.012 * math.cos(theta), y + 0.012 * math.sin(theta), theta + 0.1 * w
    return frames


def photo_frames(folder: Path, repeats: int = 20) -> list[np.ndarray]:
    import cv2

    images = sorted(folder.glob("*.jpg")) if folder.is_dir() else []
    out = []
    for p in images:
        gray = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if gray is not None:
            out += [gray] * repeats
    return out


def compare(frames: list[np.ndarray], params: TrackingParams) -> dict:
    """Whole-frame search and tracker on the same frames: CPU ms per frame, found tags and corner differences."""
    full = TagDetector()
    tracker = TagTracker(TagDetector(), params)
    full.detect(frames[0])  # warm-up (decoders made, caches filled)
    cpu_full, cpu_track, missed, extra, diffs = [], [], 0, 0, []
    found_full = found_track = 0
    for image in frames:
        c0 = time.process_time()
        a = full.detect(image)
        c1 = time.process_time()
        b = tracker.detect(image)
        c2 = time.process_time()
        cpu_full.append(c1 - c0)
        cpu_track.append(c2 - c1)
        found_full += len(a)
        found_track += len(b)
        m, e, d = _match(a, b)
        missed, extra = missed + m, extra + e
        diffs += d
    return {"frames": len(frames), "full_ms": 1e3 * float(np.mean(cpu_full)), "track_ms": 1e3 * float(np.mean(cpu_track)),
            "found_full": found_full, "found_track": found_track, "missed": missed, "extra": extra,
            "max_diff_px": max(diffs) if diffs else 0.0, "full_searches": tracker.full_searches,
            "window_searches": tracker.window_searches, "lost": tracker.lost, "crowded": tracker.crowded}


def _match(a: list[Detection], b: list[Detection]) -> tuple[int, int, list[float]]:
    """(tags of a that b lacks, tags of b that a lacks, largest corner difference of each matched pair)."""
    left = list(b)
    missed, diffs = 0, []
    for d in a:
        same = [o for o in left if o.tag_id == d.tag_id and tag_side(o.corners) > 0
                and np.linalg.norm(o.corners.mean(axis=0) - d.corners.mean(axis=0)) < tag_side(d.corners)]
        if not same:
            missed += 1
            continue
        best = min(same, key=lambda o: float(np.abs(o.corners - d.corners).max()))
        diffs.append(float(np.linalg.norm(best.corners - d.corners, axis=1).max()))
        left = [o for o in left if o is not best]
    return missed, len(left), diffs


def tracking_table(photos: Path, frames: int = 100) -> None:
    params = TrackingParams()
    print(f"\ntracking (tags followed by their edges, small ones decoded in a window; the whole frame every "
          f"{params.full_every} frames or when a tag is lost) against a whole-frame search on every frame; CPU ms per "
          f"frame, one thread; missed / extra = tags one found and the other did not, over all frames; corner diff = the "
          f"largest distance between the two's corners of a tag; newcomers on = quad proposals on every frame too")
    header = (f"{'sequence':<34} {'frames':>6} {'whole ms':>9} {'tracked ms':>11} {'ratio':>6} {'tags whole':>11} "
              f"{'tags tracked':>13} {'missed':>7} {'extra':>6} {'corner diff px':>15} {'whole searches':>15}")
    print(header)
    print("-" * len(header))
    import cv2

    cv2.setNumThreads(1)
    drive = simulated_frames(frames)
    sequences = [("simulated drive, 7 tags", drive, params),
                 ("... newcomers on", drive, dataclasses.replace(params, newcomers=True))]
    still = photo_frames(photos)
    if still:
        name = f"shared photos, each {len(still) // max(1, len(list(photos.glob('*.jpg'))))}x (still)"
        sequences.append((name, still, params))
    else:
        print(f"(no photographs in {photos}: the shared data is absent, that row is skipped)")
    for name, seq, how in sequences:
        r = compare(seq, how)
        print(f"{name:<34} {r['frames']:>6} {r['full_ms']:>9.1f} {r['track_ms']:>11.1f} "
              f"{r['track_ms'] / r['full_ms']:>6.2f} {r['found_full']:>11} {r['found_track']:>13} {r['missed']:>7} "
              f"{r['extra']:>6} {r['max_diff_px']:>15.4f} {r['full_searches']:>5} ({r['lost']} lost, {r['crowded']} crowded)")
