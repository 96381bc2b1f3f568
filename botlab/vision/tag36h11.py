"""The tag36h11 family (the MBot's tags): codes and printable images, from OpenCV's copy of it.

OpenCV's DICT_APRILTAG_36h11 holds the same 587 codes as the AprilTag library, with
the same bit order; `tag_image` adds the white quiet zone that AprilTag tags are
printed with. A tag's size is the side of its black square (8 of its 10 cells).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from botlab.errors import BotlabError

NUM_TAGS = 587
DATA_BITS = 6          # the 6x6 code inside the black border
BLACK_CELLS = 8        # black border + code: the edge the size is measured on
TOTAL_CELLS = 10       # with the white quiet zone


@lru_cache(maxsize=1)
def dictionary():
    import cv2

    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)


def check_id(tag_id: int) -> int:
    if not (0 <= int(tag_id) < NUM_TAGS):
        raise BotlabError(f"tag36h11 id {tag_id} out of range 0..{NUM_TAGS - 1}")
    return int(tag_id)


@lru_cache(maxsize=64)
def tag_image(tag_id: int, pixels_per_cell: int = 8) -> np.ndarray:
    """The tag as uint8 (10 cells square, white quiet zone, black border, 6x6 code; 0 black, 255 white)."""
    import cv2

    check_id(tag_id)
    inner = cv2.aruco.generateImageMarker(dictionary(), int(tag_id), BLACK_CELLS * pixels_per_cell, borderBits=1)
    img = cv2.copyMakeBorder(inner, pixels_per_cell, pixels_per_cell, pixels_per_cell, pixels_per_cell,
                             cv2.BORDER_CONSTANT, value=255)
    img.setflags(write=False)
    return img


@lru_cache(maxsize=1)
def code_bits() -> np.ndarray:
    """(587, 4, 36) uint8: the code bits of every tag in each of its four 90-degree rotations (row-major, 1 white)."""
    import cv2

    dic = dictionary()
    out = np.zeros((NUM_TAGS, 4, DATA_BITS * DATA_BITS), dtype=np.uint8)
    for i in range(NUM_TAGS):
        bits = cv2.aruco.Dictionary.getBitsFromByteList(dic.bytesList[i:i + 1], DATA_BITS)
        for r in range(4):
            out[i, r] = np.rot90(bits, -r).ravel()
    return out
