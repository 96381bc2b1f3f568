"""Tag tracking between frames: follow the tags where they were, search the whole frame only now and then.

Measured (`botlab bench vision --section tracking`): the whole-frame search spends most
of its time in the AprilTag decoder, and most of that on the tags' own pixels, so a
decoder run on a window around each tag saves little. A tag that was just seen needs no
search: its id is known, and its corners one frame later are near the last ones. So,
per tracked tag:
1. the edge fit (`corner_refine.py`, the same full-resolution fit as the whole-frame
   search) starts where its last fit started, moved by the tag's corners' last motion
   (so on a still image it gives the whole-frame search's corners); a turning robot
   leaves that guess 2-3 px off, so the fit's first pass reaches most of a cell across
   each edge; the tag's code read at the fitted corners (`tag_verify.py`) confirms it;
2. a tag that fails that (it moved too far, turned, blurred), or a small tag (read by the
   second, sharper reading), is decoded on a window around it (more than `max_windows`
   of them: one whole-frame search is cheaper, measured on the shared photographs);
3. a tag still missing means a whole-frame search on the same frame, so a lost tag costs
   time, never a missed detection; so does every `full_every`-th frame (tags coming into
   view are found there), and any frame with nothing tracked. With `newcomers`, the
   whole-frame search's quad proposals (on the decimated image) also run on every
   frame, and the tag-like quads no tracked tag explains are decoded in windows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from botlab.errors import BotlabError
from botlab.vision.candidate_filter import looks_like_tag
from botlab.vision.corner_refine import refine_quads_checked
from botlab.vision.detector import Detection, Region, TagDetector, as_gray, tag_side
from botlab.vision.tag_verify import code_errors

TRACK_PASSES = 3  # edge-fit passes from a predicted start: one that reaches far, then the whole-frame search's two
REACH_CELLS = 0.9  # ... the first reaching this much of a cell either side of an edge (the border is one cell)
CONVERGED_PX = 0.05  # ... after which one more pass may move no corner farther than this


@dataclass(frozen=True)
class TrackingParams:
    """Tracking settings (`[vision.tracking]` in a TOML file)."""

    enabled: bool = True          # off: every frame is searched whole
    full_every: int = 5           # a whole-frame search at least this often (frames), for tags coming into view
    margin_rate: float = 0.5      # the window around a tag: its bounding box grown by this fraction of its side
    margin_px: int = 12           # ... plus this many pixels (motion the prediction missed)
    follow_min_side_px: float = 40.0  # smaller tags are decoded in a window around them instead of followed
    max_windows: int = 4          # more tags than this to decode in windows: one whole-frame search instead
    newcomers: bool = False       # look for tags that came into view on every frame, not only at the whole-frame
                                  # searches (the quad proposals and a decode of each unexplained one: most of the
                                  # saving goes)

    def __post_init__(self) -> None:
        if not (self.full_every >= 1 and self.margin_rate >= 0 and self.margin_px >= 0 and self.max_windows >= 0):
            raise BotlabError(f"tracking parameters out of range: full_every >= 1, margins and max_windows >= 0 "
                              f"(got {self})")


class TagTracker:
    """A TagDetector that remembers where the tags were; `detect(image)` per frame, in order."""

    def __init__(self, detector: TagDetector | None = None, params: TrackingParams | None = None):
        self.detector = detector or TagDetector()
        self.params = params or TrackingParams()
        self._last: list[Detection] = []
        self._motion: dict[int, np.ndarray] = {}   # tag id -> its corners' last move (4, 2), pixels
        self._since_full = 0
        self._shape: tuple[int, ...] | None = None  # the last frame's (a new size: a whole-frame search)
        self.full_searches = 0
        self.window_searches = 0
        self.followed = 0                          # frames where every tag was followed by its edges alone
        self.lost = 0                              # frames where a tracked tag was not found (a whole-frame search)
        self.crowded = 0                           # frames with more windows to decode than max_windows (the same)

    def reset(self) -> None:
        """Forget the tags (a new sequence: the next frame is searched whole)."""
        self._last, self._motion, self._since_full, self._shape = [], {}, 0, None

    def detect(self, image: np.ndarray) -> list[Detection]:
        """The tags in this frame of the sequence."""
        gray = as_gray(image)
        p = self.params
        if p.enabled and self._last and self._shape == gray.shape and self._since_full < p.full_every - 1:
            crowded = self.crowded
            found = self._follow(gray)
            if found is not None:
                self._since_full += 1
                return self._remember(found, gray)
            if self.crowded == crowded:
                self.lost += 1
        found = self.detector.detect(gray)
        self.full_searches += 1
        self._since_full = 0
        return self._remember(found, gray)

    def _follow(self, gray: np.ndarray) -> list[Detection] | None:
        """The tracked tags in this frame (steps 1 and 2), or None when one of them is not found."""
        dp = self.detector.params
        predicted = [self._predicted(d) for d in self._last]
        # unrefined (second reading) and small tags are decoded in a window: the edge fit of a small tag
        # is not converged after two passes, so one from another start lands up to 0.2 px elsewhere
        follow = [i for i, d in enumerate(self._last) if d.start is not None
                  and tag_side(d.corners) >= self.params.follow_min_side_px]
        found: list[Detection] = []
        done: set[int] = set()
        if follow:
            starts = np.array([np.asarray(self._last[i].start) + self._motion.get(self._last[i].tag_id, 0.0)
                               for i in follow])
            fitted, held = refine_quads_checked(gray, starts, TRACK_PASSES, reach_cells=REACH_CELLS)
            again, held_again = refine_quads_checked(gray, fitted, 1)
            # converged: one more pass moves it no more (a fit started too far off is still moving)
            held &= held_again & (np.abs(again - fitted).max(axis=(1, 2)) <= CONVERGED_PX)
            h, w = gray.shape
            for k, i in enumerate(follow):
                last = self._last[i]
                inside = _inside(fitted[k], w, h)
                errors = code_errors(gray, fitted[k], last.tag_id) if held[k] and inside else dp.max_hamming + 1
                if errors <= dp.max_hamming:
                    found.append(last._replace(corners=fitted[k], hamming=errors, start=starts[k]))
                    done.add(i)
        rest = [i for i in range(len(self._last)) if i not in done]
        if len(rest) > self.params.max_windows:
            self.crowded += 1
            return None  # decoding that many windows costs more than one whole-frame search
        if rest:
            self.window_searches += 1
            windows = self.detector.detect_regions(gray, self.regions(gray.shape, rest))
            for i in rest:
                tag_id = self._last[i].tag_id
                match = [k for k, w in enumerate(windows) if w.tag_id == tag_id and _near(w, predicted[i])
                         and _inside(w.corners, gray.shape[1], gray.shape[0])]
                if not match:
                    return None
                found.append(windows.pop(min(match, key=lambda k: _distance(windows[k], predicted[i]))))
        else:
            self.followed += 1
        if self.params.newcomers:
            found += self._newcomers(gray, found)
        found.sort(key=lambda d: (d.tag_id, float(d.corners[:, 1].mean()), float(d.corners[:, 0].mean())))
        return found

    def _newcomers(self, gray: np.ndarray, found: list[Detection]) -> list[Detection]:
        """Tags that came into view: the whole-frame search's quad proposals (on the decimated image, cheap)
        that no followed tag explains and that look like a tag, decoded on a window each."""
        h, w = gray.shape
        quads = [q for q in self.detector.candidates(gray) if _inside(q, w, h)
                 and not any(_distance(d, q) < 0.75 * tag_side(d.corners) for d in found)]
        quads = [q for q, ok in zip(quads, looks_like_tag(gray, quads)) if ok]
        if not quads:
            return []
        p, small = self.params, self.detector.params.second_max_side_px
        regions = []
        for q in quads:
            grow = p.margin_rate * tag_side(q) + p.margin_px
            (x0, y0), (x1, y1) = q.min(axis=0) - grow, q.max(axis=0) + grow
            regions.append(Region(int(x0), int(y0), int(np.ceil(x1)) + 1, int(np.ceil(y1)) + 1, tag_side(q) <= small))
        self.window_searches += 1
        new: list[Detection] = []
        for d in self.detector.detect_regions(gray, regions):
            if _inside(d.corners, w, h) and not any(_distance(o, d.corners) < 0.5 * tag_side(d.corners)
                                                    for o in found + new):
                new.append(d)
        return new

    def _predicted(self, det: Detection) -> np.ndarray:
        return det.corners + self._motion.get(det.tag_id, 0.0)

    def regions(self, shape: tuple[int, ...], which: list[int] | None = None) -> list[Region]:
        """The windows to search: tracked tags' boxes (all, or those at `which`), moved by their last motion and
        grown by the margins."""
        p, small = self.params, self.detector.params.second_max_side_px
        out = []
        for i in range(len(self._last)) if which is None else which:
            corners = self._predicted(self._last[i])
            side = tag_side(corners)
            grow = p.margin_rate * side + p.margin_px
            (x0, y0), (x1, y1) = corners.min(axis=0) - grow, corners.max(axis=0) + grow
            out.append(Region(int(np.floor(x0)), int(np.floor(y0)), int(np.ceil(x1)) + 1, int(np.ceil(y1)) + 1,
                              side <= small))
        h, w = shape[:2]
        return [Region(max(r.x0, 0), max(r.y0, 0), min(r.x1, w), min(r.y1, h), r.small) for r in out]

    def _remember(self, found: list[Detection], gray: np.ndarray) -> list[Detection]:
        self._shape = gray.shape
        last = {d.tag_id: d.corners for d in self._last}
        self._motion = {d.tag_id: d.corners - last[d.tag_id] for d in found if d.tag_id in last}
        self._last = found
        return found


def _inside(corners: np.ndarray, width: int, height: int) -> bool:
    """Every corner a cell's width inside the image (nearer the edge the whole-frame search may not see the tag)."""
    cell = tag_side(corners) / 8
    return bool(np.all(corners >= cell) and np.all(corners[:, 0] <= width - 1 - cell)
                and np.all(corners[:, 1] <= height - 1 - cell))


def _distance(det: Detection, predicted: np.ndarray) -> float:
    return float(np.linalg.norm(det.corners.mean(axis=0) - predicted.mean(axis=0)))


def _near(det: Detection, predicted: np.ndarray) -> bool:
    """A detection where a tracked tag was predicted: its centre within half a side of the prediction's."""
    return _distance(det, predicted) < 0.5 * tag_side(predicted)
