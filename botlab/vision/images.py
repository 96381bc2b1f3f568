"""Reading image files with a clear error (an unreadable file is exit 2, never a traceback)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from botlab.errors import BotlabError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")


def read_image(path: str | Path, gray: bool = False) -> np.ndarray:
    """The image at path (BGR, or grayscale with gray=True); BotlabError when missing or not an image."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise BotlabError(f"image {p} not found")
    data = np.fromfile(str(p), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE if gray else cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise BotlabError(f"{p} is not a readable image (JPEG, PNG, ...)")
    return image


def image_files(folder: str | Path) -> list[Path]:
    """The image files of a folder, sorted; BotlabError when it is not a folder."""
    p = Path(folder)
    if not p.is_dir():
        raise BotlabError(f"{p} is not a folder of images")
    return sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
