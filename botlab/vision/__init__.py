"""Vision: camera model and calibration, tag36h11 detection and pose, the vision node and camera drivers.

Heavy parts (OpenCV, the AprilTag decoder) load on first use of the names that need them.
"""

from botlab.vision.camera_model import (CameraInfoError, CameraModel, load_camera_info, parse_camera_info,
                                        report_camera, save_camera_info)
from botlab.vision.detector import Detection, DetectorParams, TagDetector
from botlab.vision.mount import CameraMount, extrinsics_path, load_mount, mount_for, save_mount
from botlab.vision.node import VisionNode, VisionParams
from botlab.vision.pose import TagPose, estimate_pose, world_from_tag
from botlab.vision.tracking import TagTracker, TrackingParams

__all__ = [
    "CameraInfoError", "CameraModel", "load_camera_info", "parse_camera_info", "report_camera", "save_camera_info",
    "Detection", "DetectorParams", "TagDetector",
    "CameraMount", "extrinsics_path", "load_mount", "mount_for", "save_mount",
    "VisionNode", "VisionParams", "TagPose", "estimate_pose", "world_from_tag", "TagTracker", "TrackingParams",
]
