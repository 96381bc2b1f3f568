"""Camera frames as JPEG for viewers (botlab_msgs.camera_jpeg_t on MBOT_CAMERA_JPEG): the one place for the conversion.

Frames are scaled down before encoding so that a stream costs the robot little: at the
defaults (320 px wide, quality 60, 2 Hz) a frame is a few kilobytes.
"""

from __future__ import annotations

import numpy as np

from botlab.errors import BotlabError
from botlab.msgs.botlab_msgs import camera_jpeg_t


def jpeg_frame_msg(utime: int, image: np.ndarray, width: int = 320, quality: int = 60) -> camera_jpeg_t:
    """The frame scaled to `width` px (aspect kept; never enlarged) and JPEG-encoded."""
    import cv2

    h, w = image.shape[:2]
    if w > width:
        image = cv2.resize(image, (int(width), max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise BotlabError("JPEG encoding failed")
    msg = camera_jpeg_t()
    msg.utime = int(utime)
    msg.height, msg.width = (int(v) for v in image.shape[:2])
    msg.data = buf.tobytes()
    msg.size = len(msg.data)
    return msg


def image_from_msg(msg: camera_jpeg_t) -> np.ndarray | None:
    """The decoded image of a message (BGR or gray as sent), None when its data is not a JPEG."""
    import cv2

    data = np.frombuffer(bytes(msg.data[: max(0, int(msg.size))]), dtype=np.uint8)
    return cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
