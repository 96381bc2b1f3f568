"""Sub-pixel tag corners: each edge of the black square re-fitted to the image gradient, corners = line crossings.

Along each edge, profiles across it are sampled bilinearly (pixel centres at integers,
OpenCV's convention); the edge's offset on a profile is the centroid of the gradient's
magnitude, which a symmetric blur does not move. The window stays inside the tag's
one-cell black border and white quiet zone, so data bits and the background do not
pull the fit. Two passes, the second centred on the first's lines.
"""

from __future__ import annotations

import numpy as np

STEP_PX = 0.25


def _edge_line(gray: np.ndarray, a: np.ndarray, b: np.ndarray, half_window: float):
    """(point, unit direction) of the least-squares line through the gradient centroids across edge a->b."""
    import cv2

    d = b - a
    length = float(np.hypot(*d))
    u = d / length
    n = np.array([-u[1], u[0]])
    ts = np.linspace(0.12, 0.88, int(np.clip(length / 1.5, 6, 60)))
    offsets = np.arange(-half_window, half_window + 1e-9, STEP_PX)
    base = a[None, :] + ts[:, None] * d[None, :]
    pts = base[:, None, :] + offsets[None, :, None] * n[None, None, :]
    prof = cv2.remap(gray, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
    grad = np.abs(np.diff(prof, axis=1))
    mids = (offsets[:-1] + offsets[1:]) / 2
    weight = grad.sum(axis=1)
    ok = weight > 1e-6
    if ok.sum() < 3:
        return None
    shift = (grad[ok] * mids).sum(axis=1) / weight[ok]
    edge_pts = base[ok] + shift[:, None] * n[None, :]
    w = weight[ok]
    centre = (edge_pts * w[:, None]).sum(axis=0) / w.sum()
    q = (edge_pts - centre) * np.sqrt(w)[:, None]
    _, _, vt = np.linalg.svd(q, full_matrices=False)
    return centre, vt[0]


def _cross(p1, d1, p2, d2) -> np.ndarray | None:
    A = np.column_stack([d1, -d2])
    if abs(np.linalg.det(A)) < 1e-9:
        return None
    s = np.linalg.solve(A, p2 - p1)
    return p1 + s[0] * d1


def refine_quad(gray: np.ndarray, corners: np.ndarray, passes: int = 2) -> np.ndarray:
    """Refined (4, 2) corners of a tag's black square; the input corners where a fit is not possible."""
    src = np.ascontiguousarray(gray, dtype=np.uint8)
    quad = np.asarray(corners, dtype=np.float64).copy()
    for _ in range(passes):
        cell = float(np.mean(np.hypot(*(np.roll(quad, -1, axis=0) - quad).T))) / 8.0
        half_window = float(np.clip(0.7 * cell, 0.75, 3.0))
        lines = [_edge_line(src, quad[i], quad[(i + 1) % 4], half_window) for i in range(4)]
        if any(line is None for line in lines):
            return np.asarray(corners, dtype=np.float64)
        new = []
        for i in range(4):
            p = _cross(*lines[i - 1], *lines[i])  # corner i joins edge i-1 and edge i
            if p is None:
                return np.asarray(corners, dtype=np.float64)
            new.append(p)
        new_quad = np.array(new)
        if np.max(np.abs(new_quad - quad)) > 2.0 * cell + 2.0:
            return np.asarray(corners, dtype=np.float64)  # the fit ran off the tag: keep the decoder's corners
        quad = new_quad
    return quad
