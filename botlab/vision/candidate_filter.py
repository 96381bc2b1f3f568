"""A cheap test of candidate quads before a second, costlier reading: does the quad look like a tag's
black square inside a white quiet zone? The 10x10 cell grid is sampled through each quad's
homography in one remap; a tag has a dark one-cell border and a light ring around it."""

from __future__ import annotations

import numpy as np

# cell centres of the 10x10 grid in units of the black square (0..1 spans its 8 cells)
_CELLS = (np.arange(10) - 1 + 0.5) / 8.0
_RING = np.ones((10, 10), bool)
_RING[1:9, 1:9] = False
_BORDER = np.zeros((10, 10), bool)
_BORDER[1:9, 1:9] = True
_BORDER[2:8, 2:8] = False


def sample_cells(gray: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(n, 10, 10) intensities at the cell centres of each (4, 2) quad (corners in order around it)."""
    import cv2

    unit = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)
    gy, gx = np.meshgrid(_CELLS, _CELLS, indexing="ij")
    grid = np.stack([gx.ravel(), gy.ravel(), np.ones(gx.size)], axis=0)
    pts = np.empty((len(quads), 100, 2), np.float32)
    for k, q in enumerate(quads):
        H = cv2.getPerspectiveTransform(unit, np.asarray(q, np.float32))
        p = H @ grid
        pts[k] = (p[:2] / p[2]).T
    values = cv2.remap(gray, pts[..., 0], pts[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return values.reshape(len(quads), 10, 10).astype(np.float64)


def looks_like_tag(gray: np.ndarray, quads: list[np.ndarray], min_contrast: float = 15.0,
                   min_fraction: float = 0.6) -> np.ndarray:
    """Bool per quad: light ring, dark border, with `min_contrast` gray levels between their means."""
    if not quads:
        return np.zeros(0, bool)
    cells = sample_cells(gray, np.asarray(quads, dtype=np.float64))
    ring, border = cells[:, _RING], cells[:, _BORDER]
    white, black = ring.mean(axis=1), border.mean(axis=1)
    mid = ((white + black) / 2)[:, None]
    return ((white - black >= min_contrast) & ((ring > mid).mean(axis=1) >= min_fraction)
            & ((border < mid).mean(axis=1) >= min_fraction))
