"""Sub-pixel tag corners: each edge of the black square re-fitted to the image gradient, corners = line crossings.

Across each edge, profiles are sampled bilinearly (pixel centres at integers, OpenCV's
convention) and the edge's offset on a profile is the centroid of the gradient's
magnitude (taken along the edge's polarity), which a symmetric blur does not move. The window stays inside the tag's
one-cell black border and white quiet zone, so data bits and the background do not
pull the fit. Two passes, the second centred on the first's lines. All edges of all
tags are sampled in one remap per pass.
"""

from __future__ import annotations

import numpy as np

STEP_PX = 0.25        # sample spacing across an edge
SAMPLES = 48          # profiles along each edge (24 left 0.05 px corner errors under 2 gray levels of noise)
SPAN = (0.1, 0.9)     # the part of an edge sampled (away from the corners)
OFFSETS = 13          # samples per profile


def refine_quads(gray: np.ndarray, quads: np.ndarray, passes: int = 2) -> np.ndarray:
    """Refined (n, 4, 2) corners of tags' black squares (TL TR BR BL); a tag whose fit fails keeps its corners."""
    return refine_quads_checked(gray, quads, passes)[0]


def refine_quads_checked(gray: np.ndarray, quads: np.ndarray, passes: int = 2,
                         reach_cells: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """refine_quads, and (n,) bools: which tags' fits held in every pass (the others keep their corners).

    With `reach_cells`, the first pass samples that fraction of a cell either side of each edge,
    unclipped (for starts a few pixels off: a tracked tag's predicted corners).
    """
    import cv2

    src = np.ascontiguousarray(gray, dtype=np.uint8)
    start = np.asarray(quads, dtype=np.float64).reshape(-1, 4, 2)
    quad = start.copy()
    n = len(quad)
    held = np.ones(n, dtype=bool)
    if n == 0:
        return quad, held
    ts = np.linspace(*SPAN, SAMPLES)
    for k in range(passes):
        a = quad
        b = np.roll(quad, -1, axis=1)                       # edge i runs from corner i to corner i+1
        d = b - a                                           # (n, 4, 2)
        length = np.linalg.norm(d, axis=2, keepdims=True)
        u = d / np.maximum(length, 1e-9)
        normal = np.stack([-u[..., 1], u[..., 0]], axis=-1)
        cell = length.mean(axis=1, keepdims=True) / 8.0     # (n, 1, 1)
        half = np.maximum(reach_cells * cell, 0.75) if k == 0 and reach_cells > 0 else np.clip(0.7 * cell, 0.75, 3.0)
        s = np.linspace(-1.0, 1.0, OFFSETS)[None, None, None, :] * half[..., None]   # (n, 1, 1, m)
        base = a[:, :, None, :] + ts[None, None, :, None] * d[:, :, None, :]         # (n, 4, k, 2)
        pts = base[..., None, :] + s[..., None] * normal[:, :, None, None, :]       # (n, 4, k, m, 2)
        flat = pts.reshape(-1, OFFSETS, 2).astype(np.float32)
        prof = cv2.remap(src, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE).astype(np.float64).reshape(n, 4, SAMPLES, OFFSETS)
        # the gradient along the edge's own polarity (dark square, light quiet zone): noise of the other
        # sign adds no weight, so it pulls the centroid less towards the window's centre than |gradient|
        raw = np.diff(prof, axis=3)
        grad = np.clip(raw * np.sign(raw.sum(axis=(2, 3), keepdims=True)), 0.0, None)
        mids = (s[..., 1:] + s[..., :-1]) / 2                # (n, 1, 1, m-1)
        weight = grad.sum(axis=3)                            # (n, 4, k)
        shift = (grad * mids).sum(axis=3) / np.maximum(weight, 1e-9)
        edge_pts = base + shift[..., None] * normal[:, :, None, :]
        w = weight[..., None]
        centre = (edge_pts * w).sum(axis=2) / np.maximum(w.sum(axis=2), 1e-9)      # (n, 4, 2)
        q = (edge_pts - centre[:, :, None, :]) * np.sqrt(w)
        cov = np.einsum("nekx,neky->nexy", q, q)            # (n, 4, 2, 2)
        _, vecs = np.linalg.eigh(cov)
        direction = vecs[..., :, 1]                          # the largest eigenvector: the line's direction
        new = _crossings(np.roll(centre, 1, axis=1), np.roll(direction, 1, axis=1), centre, direction)
        ok = np.all(np.isfinite(new), axis=(1, 2)) & np.all(weight.sum(axis=2) > 1e-6, axis=1)
        ok &= np.max(np.abs(new - quad), axis=(1, 2)) <= 2.0 * cell[:, 0, 0] + 2.0
        quad = np.where(ok[:, None, None], new, quad)
        held &= ok
        if not held.all():
            quad[~held] = start[~held]  # the fit ran off the tag: keep the decoder's corners
    return quad, held


def _crossings(p1, d1, p2, d2) -> np.ndarray:
    """Intersections of the lines p1 + s d1 and p2 + t d2 (NaN where parallel); shapes (..., 2)."""
    det = d1[..., 0] * (-d2[..., 1]) - (-d2[..., 0]) * d1[..., 1]
    rhs = p2 - p1
    s = (rhs[..., 0] * (-d2[..., 1]) - (-d2[..., 0]) * rhs[..., 1]) / np.where(np.abs(det) < 1e-12, np.nan, det)
    return p1 + s[..., None] * d1


def refine_quad(gray: np.ndarray, corners: np.ndarray, passes: int = 2) -> np.ndarray:
    """refine_quads for one tag: (4, 2) corners."""
    return refine_quads(gray, np.asarray(corners)[None], passes)[0]
