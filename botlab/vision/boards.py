"""Calibration targets: chessboard, symmetric and asymmetric circle grids, ChArUco.

A `BoardSpec` gives each pattern's object points (board frame, meters, z = 0) in the
order OpenCV's finder returns the image points, finds the pattern in an image, and
draws a printable picture of it (used by the simulated camera; print it to calibrate a
real camera). `--board COLSxROWS` counts inner corners for a chessboard, circles for
the grids and squares for ChArUco, as OpenCV does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from botlab.errors import BotlabError

PATTERNS = ("chessboard", "circles", "acircles", "charuco")
CHARUCO_DICTIONARY = "DICT_5X5_100"


class BoardPicture(NamedTuple):
    """A drawing of the board and where it lies in the board frame: its pixel edges span [x0, x1] x [y0, y1] m."""

    image: np.ndarray
    x0: float
    y0: float
    x1: float
    y1: float


@dataclass(frozen=True)
class BoardSpec:
    pattern: str
    cols: int
    rows: int
    square: float                 # m: square side, or circle spacing
    marker: float | None = None   # m: ChArUco marker side (default 0.75 square)

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise BotlabError(f"unknown pattern {self.pattern!r}; choose one of {', '.join(PATTERNS)}")
        if self.cols < 2 or self.rows < 2 or (self.pattern == "charuco" and (self.cols < 3 or self.rows < 3)):
            raise BotlabError(f"board {self.cols}x{self.rows} is too small for a {self.pattern} pattern")
        if not (np.isfinite(self.square) and self.square > 0):
            raise BotlabError(f"square / spacing must be a positive number of meters, got {self.square}")
        if self.pattern == "charuco":
            marker = 0.75 * self.square if self.marker is None else self.marker
            if not (0 < marker < self.square):
                raise BotlabError(f"ChArUco marker side {marker} must be between 0 and the square side {self.square}")
            object.__setattr__(self, "marker", float(marker))

    @classmethod
    def parse(cls, pattern: str, board: str, square: float, marker: float | None = None) -> BoardSpec:
        try:
            cols, rows = (int(v) for v in board.lower().split("x"))
        except ValueError:
            raise BotlabError(f"--board must be COLSxROWS such as 9x6, got {board!r}") from None
        return cls(pattern, cols, rows, float(square), marker)

    # ---- geometry ---------------------------------------------------------------------
    def object_points(self) -> np.ndarray:
        """(n, 3) float32 board-frame points of every feature, in the finder's order."""
        s = self.square
        if self.pattern == "charuco":
            return self._charuco().getChessboardCorners().astype(np.float32)
        i, j = np.mgrid[0:self.rows, 0:self.cols]
        if self.pattern == "acircles":
            x = (2 * j + i % 2) * s
        else:
            x = j * s
        pts = np.stack([x.ravel(), (i * s).ravel(), np.zeros(i.size)], axis=1)
        return pts.astype(np.float32)

    def _charuco(self):
        import cv2

        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, CHARUCO_DICTIONARY))
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square, self.marker, dictionary)

    # ---- finding ----------------------------------------------------------------------
    def find(self, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(image points (n, 2) float32, object points (n, 3) float32) of the pattern in gray, or None."""
        import cv2

        size = (self.cols, self.rows)
        if self.pattern == "chessboard":
            # the classic finder plus cornerSubPix is ~20x faster than the SB finder; SB when it fails
            flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
            ok, corners = cv2.findChessboardCorners(gray, size, flags=flags)
            if ok:
                crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
                corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), crit)
            else:
                ok, corners = cv2.findChessboardCornersSB(gray, size, flags=0)
            if not ok:
                return None
            return corners.reshape(-1, 2).astype(np.float32), self.object_points()
        if self.pattern in ("circles", "acircles"):
            flag = cv2.CALIB_CB_SYMMETRIC_GRID if self.pattern == "circles" else cv2.CALIB_CB_ASYMMETRIC_GRID
            ok, centres = cv2.findCirclesGrid(gray, size, flags=flag | cv2.CALIB_CB_CLUSTERING)
            if not ok:
                ok, centres = cv2.findCirclesGrid(gray, size, flags=flag)
            if not ok:
                return None
            return centres.reshape(-1, 2).astype(np.float32), self.object_points()
        detector = cv2.aruco.CharucoDetector(self._charuco())
        corners, ids, _, _ = detector.detectBoard(gray)
        if ids is None or len(ids) < 6:
            return None
        obj = self.object_points()[ids.ravel()]
        return corners.reshape(-1, 2).astype(np.float32), obj

    # ---- drawing ----------------------------------------------------------------------
    def picture(self, pixels_per_meter: float = 2000.0) -> BoardPicture:
        """The board drawn in black on white with a one-square white margin (features where object_points says)."""
        import cv2

        s, ppm = self.square, pixels_per_meter
        if self.pattern == "charuco":
            w, h = int(round(self.cols * s * ppm)), int(round(self.rows * s * ppm))
            inner = self._charuco().generateImage((w, h), marginSize=0, borderBits=1)
            margin = int(round(s * ppm))
            img = cv2.copyMakeBorder(inner, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=255)
            m = margin / ppm
            return BoardPicture(img, -m, -m, self.cols * s + m, self.rows * s + m)
        pts = self.object_points()[:, :2].astype(np.float64)
        if self.pattern == "chessboard":
            x0, y0 = -2 * s, -2 * s                          # one square of board, one of margin
            x1, y1 = (self.cols + 1) * s, (self.rows + 1) * s
        else:
            x0, y0 = pts.min(axis=0) - s
            x1, y1 = pts.max(axis=0) + s
        w, h = int(round((x1 - x0) * ppm)), int(round((y1 - y0) * ppm))
        img = np.full((h, w), 255, np.uint8)
        shift = 4
        to_px = lambda x, y: (int(round(((x - x0) * ppm - 0.5) * 2 ** shift)),  # noqa: E731 (pixel centres)
                              int(round(((y - y0) * ppm - 0.5) * 2 ** shift)))
        if self.pattern == "chessboard":
            for r in range(self.rows + 1):
                for c in range(self.cols + 1):
                    if (r + c) % 2 == 0:
                        xa, ya = (c - 1) * s, (r - 1) * s
                        poly = np.array([to_px(xa, ya), to_px(xa + s, ya), to_px(xa + s, ya + s), to_px(xa, ya + s)])
                        cv2.fillConvexPoly(img, poly.astype(np.int32), 0, lineType=cv2.LINE_AA, shift=shift)
        else:
            radius = int(round(0.3 * s * ppm * 2 ** shift))
            for x, y in pts:
                cv2.circle(img, to_px(x, y), radius, 0, thickness=-1, lineType=cv2.LINE_AA, shift=shift)
        return BoardPicture(img, x0, y0, x1, y1)
