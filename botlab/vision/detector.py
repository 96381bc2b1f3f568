"""tag36h11 detection: OpenCV proposes quads, the AprilTag decoder reads them, corners refined at full resolution.

Measured on the shared photographs (`botlab bench vision`): the AprilTag library on a
whole image at full resolution finds every tag but spends most of its time clustering
texture that holds no tag; OpenCV's aruco quad finder is fast and proposes a quad
(accepted or rejected) at nearly every tag, but its decoder misses small tags. So:

1. `cv2.aruco` finds candidate quads (its accepted markers and its rejects);
2. everything outside a margin around the candidates is painted flat gray, and the
   AprilTag decoder (pupil-apriltags, decimate 1) runs on that image: its corners are
   then the reference library's own, in a fraction of its time;
3. small candidates no decoded tag covers, that look like a tag (`candidate_filter.py`),
   get a second reading on their crop with a sharper decode (tiny tags whose bits blur
   together), accepting at most one bit error;
4. optionally (`refine_corners`, on by default for pose) each tag's four edges are
   re-fitted to the image gradient at full resolution (`corner_refine.py`).

Corners are returned in OpenCV's pixel convention (pixel centres at integers), in the
order top-left, top-right, bottom-right, bottom-left of the tag as printed (the object
point order of cv2.SOLVEPNP_IPPE_SQUARE).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from botlab.errors import BotlabError
from botlab.vision.candidate_filter import looks_like_tag
from botlab.vision.corner_refine import refine_quads

# pupil-apriltags returns the tag's corners as (x+, y+), (x-, y+), (x-, y-), (x+, y-) of the
# printed tag (y up): this reorders them to TL, TR, BR, BL.
_APRILTAG_TO_TLTRBRBL = (1, 0, 3, 2)


@dataclass(frozen=True)
class DetectorParams:
    """Tag detection settings (`[vision.detector]` in a TOML file)."""

    min_perimeter_rate: float = 0.02     # aruco: smallest quad perimeter, as a fraction of the image's larger side
    polygon_accuracy_rate: float = 0.06  # aruco: polygon approximation tolerance (wider finds more candidates)
    threshold_windows: tuple = (3,)      # aruco: adaptive threshold window sizes (smallest, largest; step 10)
    margin_rate: float = 0.3             # flat-gray mask: keep this fraction of a candidate's size around it
    margin_px: int = 4                   # ... plus this many pixels
    max_hamming: int = 2                 # decoder: bit errors accepted (the AprilTag library's default for tag36h11)
    min_decision_margin: float = 0.0     # decoder: weaker decodes are dropped (0: all, as the reference library)
    second_reading: bool = True          # decode again, sharper, the small candidates the first pass left
    second_max_side_px: float = 24.0     # ... only candidates this small (larger tags the first pass reads)
    second_upsample: int = 1             # ... on a crop scaled up this much (3 finds more small tags, and more
                                         # that the reference library does not report)
    second_sharpening: float = 1.0       # ... with this decode sharpening (the first pass: 0.25, the library's)
    second_max_hamming: int = 1          # ... accepting fewer bit errors: sharpening also sharpens noise
    refine_corners: bool = True          # re-fit the tag edges at full resolution (False: the reference's corners)
    full_image: bool = False             # skip the aruco proposals: the AprilTag decoder on the whole image
    proposal_decimate: int = 0           # find candidates on an image this much smaller (a quarter of the work at 2,
                                         # for tags 30 px and larger); 0: 2 for images 1000 px wide or more, else 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "threshold_windows", tuple(self.threshold_windows))  # a TOML list
        if not (self.min_perimeter_rate > 0 and self.polygon_accuracy_rate > 0 and self.margin_rate >= 0
                and self.margin_px >= 0 and 0 <= self.max_hamming <= 3 and 0 <= self.proposal_decimate <= 4
                and 1 <= self.second_upsample <= 4 and 0 <= self.second_max_hamming <= 3 and len(self.threshold_windows) in (1, 2)
                and all(int(w) >= 3 and int(w) % 2 == 1 for w in self.threshold_windows)):
            raise BotlabError(f"detector parameters out of range: {self}")


class Region(NamedTuple):
    """A pixel rectangle [x0, x1) x [y0, y1) to search for tags; `small`: it held a tag the second reading reads."""

    x0: int
    y0: int
    x1: int
    y1: int
    small: bool = False


class Detection(NamedTuple):
    tag_id: int
    corners: np.ndarray         # (4, 2) float64 pixels: TL, TR, BR, BL
    hamming: int
    decision_margin: float
    start: np.ndarray | None = None  # the corners the edge fit started from (None: not refined)


def _apriltag_module():
    try:
        import pupil_apriltags
    except ImportError:
        raise BotlabError("the tag decoder needs pupil-apriltags: pip install pupil-apriltags") from None
    return pupil_apriltags


_DECODERS: dict = {}


def apriltag_decoder(**settings):
    """A pupil-apriltags Detector for these settings, made once per thread and never destroyed.

    Destroying one can crash the process (it frees the tag family before the detector:
    pupil-labs/apriltags issues #34 and #46), so every decoder lives as long as the process.
    """
    key = (threading.get_ident(), tuple(sorted(settings.items())))
    decoder = _DECODERS.get(key)
    if decoder is None:
        base = _apriltag_module().Detector

        class _KeptDetector(base):
            def __del__(self):  # never free: see above
                pass

        decoder = _DECODERS[key] = _KeptDetector(families="tag36h11", nthreads=1, **settings)
    return decoder


class TagDetector:
    """Finds tag36h11 tags in grayscale (or BGR) images; one instance per thread (the decoder is stateful)."""

    def __init__(self, params: DetectorParams | None = None):
        import cv2

        self.params = params or DetectorParams()
        p = self.params
        self._decoder = apriltag_decoder(quad_decimate=1.0, quad_sigma=0.0, refine_edges=0, decode_sharpening=0.25)
        self._sharp_decoder = apriltag_decoder(quad_decimate=1.0, quad_sigma=0.0, refine_edges=0,
                                               decode_sharpening=float(p.second_sharpening))
        aruco_params = cv2.aruco.DetectorParameters()
        aruco_params.minMarkerPerimeterRate = p.min_perimeter_rate
        aruco_params.polygonalApproxAccuracyRate = p.polygon_accuracy_rate
        aruco_params.adaptiveThreshWinSizeMin = int(p.threshold_windows[0])
        aruco_params.adaptiveThreshWinSizeMax = int(p.threshold_windows[-1])
        aruco_params.perspectiveRemovePixelPerCell = 2  # its own decoding is not used: the cheapest setting
        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        self._proposer = cv2.aruco.ArucoDetector(dictionary, aruco_params)
        # on a decimated image the smallest window alone: the larger one there loses tag borders to inner blobs
        small_params = cv2.aruco.DetectorParameters()
        for name in ("minMarkerPerimeterRate", "polygonalApproxAccuracyRate", "perspectiveRemovePixelPerCell"):
            setattr(small_params, name, getattr(aruco_params, name))
        small_params.adaptiveThreshWinSizeMin = small_params.adaptiveThreshWinSizeMax = int(p.threshold_windows[0])
        self._small_proposer = cv2.aruco.ArucoDetector(dictionary, small_params)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """The tags in `image`, sorted by id then position."""
        src = as_gray(image)
        candidates = [] if self.params.full_image else self.candidates(src)
        gray = src if self.params.full_image else self._masked(src, candidates)
        found = []
        for r in self._decoder.detect(gray):
            if r.hamming > self.params.max_hamming or r.decision_margin < self.params.min_decision_margin:
                continue
            corners = np.asarray(r.corners, dtype=np.float64)[list(_APRILTAG_TO_TLTRBRBL)]
            found.append(Detection(int(r.tag_id), corners, int(r.hamming), float(r.decision_margin)))

        if self.params.refine_corners and found:
            refined = refine_quads(src, np.array([d.corners for d in found]))
            found = [d._replace(corners=c, start=d.corners) for d, c in zip(found, refined)]
        if self.params.second_reading and candidates:
            found += self._second_reading(src, candidates, found)
        found.sort(key=lambda d: (d.tag_id, float(d.corners[:, 1].mean()), float(d.corners[:, 0].mean())))
        return found

    def detect_regions(self, image: np.ndarray, regions: list[Region]) -> list[Detection]:
        """The tags inside pixel rectangles of `image`, decoded at full resolution on each crop.

        For tracking (`tracking.py`): where a tag was in the last frame, the decoder alone on a
        crop around it costs a fraction of a whole-frame search. Crops start on multiples of 4,
        so the decoder's threshold tiles fall as on the whole image, and corners are refined on
        the whole image, as `detect` does. A region marked `small` that the first decoder reads
        nothing in gets the second reading's sharper decoder (unrefined corners, as in `detect`).
        """
        src = as_gray(image)
        h, w = src.shape
        p = self.params
        first: list[Detection] = []
        second: list[Detection] = []
        for region in regions:
            x0, y0 = max(int(region.x0), 0) // 4 * 4, max(int(region.y0), 0) // 4 * 4
            x1, y1 = min(int(region.x1), w), min(int(region.y1), h)
            if x1 - x0 < 8 or y1 - y0 < 8:
                continue
            crop = np.ascontiguousarray(src[y0:y1, x0:x1])
            got = self._read_crop(self._decoder, p.max_hamming, crop, (x0, y0), first + second)
            if not got and region.small and p.second_reading:
                second += self._read_crop(self._sharp_decoder, p.second_max_hamming, crop, (x0, y0), first + second,
                                          p.second_upsample)
            first += got
        if p.refine_corners and first:
            refined = refine_quads(src, np.array([d.corners for d in first]))
            first = [d._replace(corners=c, start=d.corners) for d, c in zip(first, refined)]
        found = first + second
        found.sort(key=lambda d: (d.tag_id, float(d.corners[:, 1].mean()), float(d.corners[:, 0].mean())))
        return found

    def _read_crop(self, decoder, max_hamming: int, crop: np.ndarray, origin: tuple[int, int],
                   known: list[Detection], upsample: int = 1) -> list[Detection]:
        """A decoder's tags in a crop, in whole-image pixels; tags already in `known` (overlapping crops) left out."""
        import cv2

        if upsample > 1:
            crop = cv2.resize(crop, None, fx=upsample, fy=upsample, interpolation=cv2.INTER_CUBIC)
        out: list[Detection] = []
        for r in decoder.detect(crop):
            if r.hamming > max_hamming or r.decision_margin < self.params.min_decision_margin:
                continue
            # pixel centres: x_up = k * (x + 0.5) - 0.5
            corners = (np.asarray(r.corners, dtype=np.float64)[list(_APRILTAG_TO_TLTRBRBL)] + 0.5) / upsample - 0.5
            corners += origin
            c, side = corners.mean(axis=0), tag_side(corners)
            if any(d.tag_id == r.tag_id and np.hypot(*(d.corners.mean(axis=0) - c)) < 0.5 * side for d in known + out):
                continue
            out.append(Detection(int(r.tag_id), corners, int(r.hamming), float(r.decision_margin)))
        return out

    def candidates(self, gray: np.ndarray) -> list[np.ndarray]:
        """aruco's quads, accepted and rejected: (4, 2) pixel arrays."""
        import cv2

        k = self.params.proposal_decimate or (2 if max(gray.shape) >= 1000 else 1)
        small = gray if k == 1 else cv2.resize(gray, (gray.shape[1] // k, gray.shape[0] // k),
                                               interpolation=cv2.INTER_AREA)
        corners, _ids, rejected = (self._proposer if k == 1 else self._small_proposer).detectMarkers(small)
        quads = [np.asarray(c, dtype=np.float64).reshape(4, 2) for c in (*corners, *rejected)]
        return quads if k == 1 else [(q + 0.5) * k - 0.5 for q in quads]

    def _second_reading(self, src: np.ndarray, candidates: list[np.ndarray], found: list[Detection]) -> list[Detection]:
        """Small candidates no tag explains, that look like a tag: decoded again, sharper, on their crop."""
        import cv2


        p = self.params
        taken = [(d.corners.mean(axis=0), tag_side(d.corners)) for d in found]
        quads = np.asarray(candidates, dtype=np.float64)
        sides = np.linalg.norm(np.roll(quads, -1, axis=1) - quads, axis=2).mean(axis=1)
        keep = sides <= p.second_max_side_px
        if taken:
            centres = np.array([c for c, _ in taken])
            radius = 0.75 * np.array([s for _, s in taken])
            dist = np.linalg.norm(quads.mean(axis=1)[:, None, :] - centres[None, :, :], axis=2)
            keep &= ~np.any(dist < radius[None, :], axis=1)
        left = [quads[i] for i in np.flatnonzero(keep)]
        left = [q for q, ok in zip(left, looks_like_tag(src, left)) if ok]
        extra: list[Detection] = []
        k = p.second_upsample
        h, w = src.shape
        for quad in left:
            centre = quad.mean(axis=0)
            if any(np.hypot(*(centre - c)) < 0.75 * s for c, s in taken):
                continue  # inside a tag read already
            half = int(np.ceil(tag_side(quad))) + 8
            # crops start on multiples of 4: the decoder's threshold tiles then fall as on the whole image
            x0, y0 = max(int(centre[0]) - half, 0) // 4 * 4, max(int(centre[1]) - half, 0) // 4 * 4
            crop = np.ascontiguousarray(src[y0:min(int(centre[1]) + half, h), x0:min(int(centre[0]) + half, w)])
            if min(crop.shape) < 8:
                continue
            if k > 1:
                crop = cv2.resize(crop, None, fx=k, fy=k, interpolation=cv2.INTER_CUBIC)
            for r in self._sharp_decoder.detect(crop):
                if r.hamming > p.second_max_hamming or r.decision_margin < p.min_decision_margin:
                    continue
                # pixel centres: x_up = k * (x + 0.5) - 0.5
                corners = (np.asarray(r.corners, dtype=np.float64)[list(_APRILTAG_TO_TLTRBRBL)] + 0.5) / k - 0.5
                corners += [x0, y0]
                c, s = corners.mean(axis=0), tag_side(corners)
                if any(np.hypot(*(c - tc)) < 0.75 * max(s, ts) for tc, ts in taken):
                    continue
                taken.append((c, s))
                extra.append(Detection(int(r.tag_id), corners, int(r.hamming), float(r.decision_margin)))
        return extra

    def _masked(self, gray: np.ndarray, candidates: list[np.ndarray]) -> np.ndarray:
        """gray with everything away from a candidate painted flat (the decoder finds nothing there, fast)."""
        import cv2

        p = self.params
        mask = np.zeros(gray.shape, np.uint8)
        if candidates:
            quads = np.asarray(candidates)
            lo, hi = quads.min(axis=1), quads.max(axis=1)
            m = p.margin_rate * (hi - lo).max(axis=1, keepdims=True) + p.margin_px
            for (x0, y0), (x1, y1) in zip((lo - m).astype(int), np.ceil(hi + m).astype(int)):
                cv2.rectangle(mask, (int(x0), int(y0)), (int(x1), int(y1)), 255, thickness=-1)
        out = np.full_like(gray, int(gray[::8, ::8].mean()) if gray.size else 128)
        return cv2.copyTo(gray, mask, out)


def tag_side(corners: np.ndarray) -> float:
    """The mean side of a (4, 2) quad, pixels."""
    return float(np.mean(np.hypot(*(np.roll(corners, -1, axis=0) - corners).T)))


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
