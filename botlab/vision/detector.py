"""tag36h11 detection: OpenCV proposes quads, the AprilTag decoder reads them, corners refined at full resolution.

Measured on the shared photographs (`botlab bench vision`): the AprilTag library on a
whole image at full resolution finds every tag but spends most of its time clustering
texture that holds no tag; OpenCV's aruco quad finder is fast and proposes a quad
(accepted or rejected) at nearly every tag, but its decoder misses small tags. So:

1. `cv2.aruco` finds candidate quads (its accepted markers and its rejects);
2. everything outside a margin around the candidates is painted flat gray, and the
   AprilTag decoder (pupil-apriltags, decimate 1) runs on that image: its corners are
   then the reference library's own, in a fraction of its time;
3. optionally (`refine_corners`, on by default for pose) each tag's four edges are
   re-fitted to the image gradient at full resolution (`corner_refine.py`).

Corners are returned in OpenCV's pixel convention (pixel centres at integers), in the
order top-left, top-right, bottom-right, bottom-left of the tag as printed (the object
point order of cv2.SOLVEPNP_IPPE_SQUARE).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from botlab.errors import BotlabError

# pupil-apriltags returns the tag's corners as (x+, y+), (x-, y+), (x-, y-), (x+, y-) of the
# printed tag (y up): this reorders them to TL, TR, BR, BL.
_APRILTAG_TO_TLTRBRBL = (1, 0, 3, 2)


@dataclass(frozen=True)
class DetectorParams:
    """Tag detection settings (`[vision.detector]` in a TOML file)."""

    min_perimeter_rate: float = 0.02     # aruco: smallest quad perimeter, as a fraction of the image's larger side
    polygon_accuracy_rate: float = 0.06  # aruco: polygon approximation tolerance (wider finds more candidates)
    margin_rate: float = 0.5             # flat-gray mask: keep this fraction of a candidate's size around it
    margin_px: int = 6                   # ... plus this many pixels
    max_hamming: int = 1                 # decoder: bit errors accepted (tag36h11 corrects up to 5; 1 avoids false tags)
    min_decision_margin: float = 10.0    # decoder: weaker decodes are dropped
    refine_corners: bool = True          # re-fit the tag edges at full resolution (False: the reference's corners)
    full_image: bool = False             # skip the aruco proposals: the AprilTag decoder on the whole image

    def __post_init__(self) -> None:
        if not (self.min_perimeter_rate > 0 and self.polygon_accuracy_rate > 0 and self.margin_rate >= 0
                and self.margin_px >= 0 and 0 <= self.max_hamming <= 3):
            raise BotlabError(f"detector parameters out of range: {self}")


class Detection(NamedTuple):
    tag_id: int
    corners: np.ndarray         # (4, 2) float64 pixels: TL, TR, BR, BL
    hamming: int
    decision_margin: float


def _apriltag_module():
    try:
        import pupil_apriltags
    except ImportError:
        raise BotlabError("the tag decoder needs pupil-apriltags: pip install pupil-apriltags") from None
    return pupil_apriltags


class TagDetector:
    """Finds tag36h11 tags in grayscale (or BGR) images; one instance per thread (the decoder is stateful)."""

    def __init__(self, params: DetectorParams | None = None):
        import cv2

        self.params = params or DetectorParams()
        p = self.params
        self._decoder = _apriltag_module().Detector(families="tag36h11", nthreads=1, quad_decimate=1.0,
                                                     quad_sigma=0.0, refine_edges=0, decode_sharpening=0.25)
        aruco_params = cv2.aruco.DetectorParameters()
        aruco_params.minMarkerPerimeterRate = p.min_perimeter_rate
        aruco_params.polygonalApproxAccuracyRate = p.polygon_accuracy_rate
        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        self._proposer = cv2.aruco.ArucoDetector(dictionary, aruco_params)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """The tags in `image`, sorted by id then position."""
        gray = as_gray(image)
        if not self.params.full_image:
            gray = self._masked(gray)
        found = []
        for r in self._decoder.detect(gray):
            if r.hamming > self.params.max_hamming or r.decision_margin < self.params.min_decision_margin:
                continue
            corners = np.asarray(r.corners, dtype=np.float64)[list(_APRILTAG_TO_TLTRBRBL)]
            found.append(Detection(int(r.tag_id), corners, int(r.hamming), float(r.decision_margin)))
        if self.params.refine_corners and found:
            from botlab.vision.corner_refine import refine_quad

            src = as_gray(image)
            found = [d._replace(corners=refine_quad(src, d.corners)) for d in found]
        found.sort(key=lambda d: (d.tag_id, float(d.corners[:, 1].mean()), float(d.corners[:, 0].mean())))
        return found

    def candidates(self, gray: np.ndarray) -> list[np.ndarray]:
        """aruco's quads, accepted and rejected: (4, 2) pixel arrays."""
        corners, _ids, rejected = self._proposer.detectMarkers(gray)
        return [np.asarray(c, dtype=np.float64).reshape(4, 2) for c in (*corners, *rejected)]

    def _masked(self, gray: np.ndarray) -> np.ndarray:
        """gray with everything away from a candidate painted flat (the decoder finds nothing there, fast)."""
        import cv2

        p = self.params
        mask = np.zeros(gray.shape, np.uint8)
        for quad in self.candidates(gray):
            lo, hi = quad.min(axis=0), quad.max(axis=0)
            m = p.margin_rate * float(np.max(hi - lo)) + p.margin_px
            cv2.rectangle(mask, (int(lo[0] - m), int(lo[1] - m)), (int(np.ceil(hi[0] + m)), int(np.ceil(hi[1] + m))),
                          255, thickness=-1)
        out = np.full_like(gray, int(np.median(gray)) if gray.size else 128)
        np.copyto(out, gray, where=mask.astype(bool))
        return out


def as_gray(image: np.ndarray) -> np.ndarray:
    """A contiguous uint8 grayscale view of an image (BGR or gray); BotlabError for anything else."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or img.size == 0:
        raise BotlabError(f"an image must be 8-bit grayscale or BGR, got {img.dtype} of shape {img.shape}")
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] in (3, 4):
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
        else:
            raise BotlabError(f"an image must have 1, 3 or 4 channels, got {img.shape[2]}")
    return np.ascontiguousarray(img)
