"""Is this tag still here? Its code read at known corners, without the decoder's search.

A tracked tag's corners come from the edge fit started at its predicted corners
(`tracking.py`); reading its 36 code bits at the cell centres of those corners and
comparing them with the code of the id it had tells a tag that is still there from an
edge fit that slid onto something else.
"""

from __future__ import annotations

import numpy as np

from botlab.vision.tag36h11 import BLACK_CELLS, DATA_BITS, code_bits

MIN_CONTRAST = 20.0  # gray levels between the black border and the white quiet zone


def _cell_centres() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalized (0..1 over the black square, x right, y down) centres of the data, border and quiet-zone cells."""
    k = np.arange(BLACK_CELLS + 2) - 1  # -1 (quiet zone) .. 8 (quiet zone)
    cx, cy = np.meshgrid((k + 0.5) / BLACK_CELLS, (k + 0.5) / BLACK_CELLS)
    ring = np.maximum(np.abs(k[None, :] - 3.5), np.abs(k[:, None] - 3.5))
    data = ring < 3.0
    border = (ring > 3.0) & (ring < 4.0)
    quiet = ring > 4.0
    pts = np.stack([cx, cy], axis=-1)
    return pts[data], pts[border], pts[quiet]


_DATA, _BORDER, _QUIET = _cell_centres()


def code_errors(gray: np.ndarray, corners: np.ndarray, tag_id: int) -> int:
    """Bit errors of tag `tag_id`'s code read at `corners` (TL, TR, BR, BL); 36 when the square shows no tag."""
    import cv2

    unit = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)
    try:
        H = cv2.getPerspectiveTransform(unit, np.asarray(corners, dtype=np.float32).reshape(4, 2))
    except cv2.error:
        return DATA_BITS * DATA_BITS
    pts = np.concatenate([_DATA, _BORDER, _QUIET]).astype(np.float32).reshape(-1, 1, 2)
    px = cv2.perspectiveTransform(pts, H).reshape(-1, 2)
    if not np.all(np.isfinite(px)):
        return DATA_BITS * DATA_BITS
    values = cv2.remap(np.ascontiguousarray(gray), px[:, 0].reshape(1, -1), px[:, 1].reshape(1, -1),
                       cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0).ravel().astype(np.float64)
    data, border, quiet = np.split(values, [len(_DATA), len(_DATA) + len(_BORDER)])
    black, white = float(np.median(border)), float(np.median(quiet))
    if white - black < MIN_CONTRAST:
        return DATA_BITS * DATA_BITS
    bits = (data > (black + white) / 2).astype(np.uint8)
    return int(np.count_nonzero(bits != code_bits()[int(tag_id), 0]))
