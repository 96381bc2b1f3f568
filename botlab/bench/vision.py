"""AprilTag detection against the usual detectors, calibration and tag pose in the simulator, the report's Table IV.

  botlab bench vision                      every section but launch
  botlab bench vision --section detect     the shared photographs: recall, extras, corner error, time
  botlab bench vision --section tracking   tracking between frames against a whole-frame search, CPU per frame
  botlab bench vision --section calibration  simulated views of each board: K error and reprojection error
  botlab bench vision --section pose [--trials 200] [--supersample 1]
                                           simulated camera: pose error by distance (0.3 .. 1.5 m)
  botlab bench vision --section table4     simulated drive backwards 0.8 m with a tag in sight, 5 runs
  botlab bench vision --section launch --netns --seconds 60
                                           the vision node in `botlab launch sim --camera sim`: rate, latency, CPU

The detection section needs ../shared/data/vision/apriltag (skipped when absent) and
pupil-apriltags as the reference; every detector is timed in the same run, single-threaded.
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

import numpy as np

from botlab.errors import BotlabError
from botlab.experiments.shared_data import APRILTAG_PICTURES
from botlab.vision.detector import DetectorParams, TagDetector

DATA = APRILTAG_PICTURES
MATCH_PX = 5.0  # a detection matches a reference tag when its mean corner distance is under this


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--section", choices=["detect", "tracking", "calibration", "pose", "table4", "launch", "all"],
                        default="all", help="all = every section but launch (it runs processes: ask for it)")
    parser.add_argument("--data", default=str(DATA), help="folder of images with reference <name>.txt files")
    parser.add_argument("--repeats", type=int, default=5, help="timing repeats per image (the median is shown)")
    parser.add_argument("--runs", type=int, default=5, help="Table IV runs")
    parser.add_argument("--trials", type=int, default=200, help="pose: random tag poses per distance")
    parser.add_argument("--supersample", type=int, default=None,
                        help="pose: the simulated camera's supersampling (1 = point-sampled tags, as before)")
    parser.add_argument("--seconds", type=float, default=60.0, help="launch: how long to run the stack")
    parser.add_argument("--world", default="maze", help="launch: simulator world (with tags)")
    parser.add_argument("--netns", action="store_true", help="launch: inside a private network namespace")


def run(args: argparse.Namespace) -> int:
    if args.section == "launch":
        from botlab.bench import vision_launch

        if args.netns:
            return vision_launch.run_in_netns(args.seconds, args.world)
        vision_launch.launch_report(args.seconds, args.world)
        return 0
    if args.section in ("detect", "all"):
        detection_table(Path(args.data), max(1, args.repeats))
    if args.section in ("tracking", "all"):
        from botlab.bench.vision_tracking import tracking_table

        tracking_table(Path(args.data))
    if args.section in ("calibration", "all"):
        from botlab.bench.vision_sim import calibration_table

        calibration_table()
    if args.section in ("pose", "all"):
        from botlab.bench.vision_sim import pose_table

        if args.trials < 1 or (args.supersample is not None and not 1 <= args.supersample <= 8):
            raise BotlabError("--trials must be at least 1 and --supersample 1..8")
        pose_table(args.trials, args.supersample)
    if args.section in ("table4", "all"):
        from botlab.bench.vision_sim import table_iv

        table_iv(max(1, args.runs))
    return 0


# ---- detection on the shared photographs -----------------------------------------------------
def read_reference(path: Path) -> list[np.ndarray]:
    """The reference detections of a `<name>.txt`: `id, (x1 y1), (x2 y2), (x3 y3), (x4 y4)` per line."""
    out = []
    for line in path.read_text().splitlines():
        nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", line)]
        if len(nums) == 9:
            out.append(np.array(nums[1:]).reshape(4, 2))
    return out


def corner_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean corner distance of two quads under the best rotation / reflection of b's corner order."""
    best = np.inf
    for order in (b, b[::-1]):
        for k in range(4):
            best = min(best, float(np.linalg.norm(np.roll(order, k, axis=0) - a, axis=1).mean()))
    return best


def score(found: list[np.ndarray], reference: list[np.ndarray]) -> tuple[int, int, list[float]]:
    """(reference tags found, extra detections, corner errors of the matched ones), one-to-one greedy."""
    pairs = sorted((corner_distance(f, r), i, j) for i, f in enumerate(found) for j, r in enumerate(reference))
    used_f, used_r, errors = set(), set(), []
    for d, i, j in pairs:
        if d >= MATCH_PX or i in used_f or j in used_r:
            continue
        used_f.add(i)
        used_r.add(j)
        errors.append(d)
    return len(used_r), len(found) - len(used_f), errors


def _detectors():
    import cv2


    ref_corners = TagDetector(DetectorParams(refine_corners=False))
    refined = TagDetector(DetectorParams())
    first_only = TagDetector(DetectorParams(refine_corners=False, second_reading=False))
    out = [("botlab (reference corners)", lambda g: [d.corners for d in ref_corners.detect(g)]),
           ("botlab (refined corners)", lambda g: [d.corners for d in refined.detect(g)]),
           ("botlab, first pass only", lambda g: [d.corners for d in first_only.detect(g)])]
    try:
        import pupil_apriltags  # noqa: F401  (the reference: the AprilTag C library on the whole image)

        from botlab.vision.detector import apriltag_decoder

        pupil = apriltag_decoder(quad_decimate=1.0, refine_edges=0)
        out.append(("pupil-apriltags, decimate 1", lambda g: [np.asarray(r.corners) for r in pupil.detect(g)]))
    except ImportError:
        print("pupil-apriltags is not installed: the reference detector is left out (pip install pupil-apriltags)")
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                    cv2.aruco.DetectorParameters())
    out.append(("cv2.aruco defaults", lambda g: [c.reshape(4, 2).astype(np.float64) for c in aruco.detectMarkers(g)[0]]))
    return out


def detection_table(folder: Path, repeats: int) -> None:
    import cv2

    cv2.setNumThreads(1)  # every detector on one thread, as pupil-apriltags with nthreads=1
    images = sorted(p for p in folder.glob("*.jpg") if p.with_suffix(".txt").exists()) if folder.is_dir() else []
    if not images:
        print(f"detection: no reference images in {folder} (the shared data is absent): section skipped")
        return
    data = [(p.name, cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), read_reference(p.with_suffix(".txt"))) for p in images]
    print(f"detection on {len(data)} photographs ({', '.join(n for n, _, _ in data)}); one thread each, timed "
          f"round-robin {repeats} times (median); CPU ms = the process's CPU time, which the machine's load does "
          f"not inflate")
    header = f"{'detector':<30} {'found':>12} {'extra':>8} {'corner err px':>14} {'CPU ms / image':>16} {'wall ms':>14}"
    print(header)
    print("-" * len(header))
    detectors = _detectors()
    results = [[detect(gray) for _, gray, _ in data] for _, detect in detectors]  # also the warm-up
    cpu = np.zeros((len(detectors), len(data), repeats))
    wall = np.zeros_like(cpu)
    for r in range(repeats):
        for i, (_, detect) in enumerate(detectors):
            for j, (_, gray, _) in enumerate(data):
                c0, w0 = time.process_time(), time.perf_counter()
                detect(gray)
                cpu[i, j, r], wall[i, j, r] = time.process_time() - c0, time.perf_counter() - w0
    cpu_ms, wall_ms = np.median(cpu, axis=2) * 1e3, np.median(wall, axis=2) * 1e3
    pupil_ms = botlab_ms = None
    for i, (name, _) in enumerate(detectors):
        found_s, extra_s, errs = [], [], []
        for j, (_, _, ref) in enumerate(data):
            f, e, err = score(results[i][j], ref)
            found_s.append(f"{f}/{len(ref)}")
            extra_s.append(str(e))
            errs += err
        mean_err = f"{np.mean(errs):.3f}" if errs else "-"
        print(f"{name:<30} {' '.join(found_s):>12} {' '.join(extra_s):>8} {mean_err:>14} "
              f"{' '.join(f'{v:.1f}' for v in cpu_ms[i]):>16} {' '.join(f'{v:.0f}' for v in wall_ms[i]):>14}")
        if name.startswith("pupil"):
            pupil_ms = float(np.mean(cpu_ms[i]))
        if name.startswith("botlab (reference"):
            botlab_ms = float(np.mean(cpu_ms[i]))
    if pupil_ms and botlab_ms:
        print(f"botlab (reference corners) takes {botlab_ms / pupil_ms:.2f}x the CPU time of pupil-apriltags at full "
              f"resolution ({botlab_ms:.1f} vs {pupil_ms:.1f} ms per image, mean of the images)")
