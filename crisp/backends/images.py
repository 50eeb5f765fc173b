"""PNG encoding and content hashing for images sent to a model."""

from __future__ import annotations

import base64
import hashlib
from typing import Any

from crisp.errors import CrispError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def encode_png(image: Any) -> bytes:
    """PNG bytes of an image.

    Args:
        image: PNG bytes (returned unchanged), or a numpy ``uint8`` array of
            shape HxW, HxWx3 (RGB) or HxWx4 (RGBA).

    Raises:
        CrispError: the value is neither PNG bytes nor a uint8 image array.

    >>> import numpy as np
    >>> encode_png(np.zeros((2, 3, 3), np.uint8))[:4]
    b'\\x89PNG'
    """
    if isinstance(image, bytes | bytearray | memoryview):
        data = bytes(image)
        if not data.startswith(PNG_SIGNATURE):
            raise CrispError(
                "image bytes are not a PNG (no PNG signature); pass PNG bytes or a uint8 array"
            )
        return data
    import numpy as np

    if not isinstance(image, np.ndarray):
        raise CrispError(
            f"cannot send an image of type {type(image).__name__}; "
            "pass PNG bytes or a numpy uint8 HxWx3 array"
        )
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or (
        image.ndim == 3 and image.shape[2] not in (1, 3, 4)
    ):
        raise CrispError(
            f"image array has dtype {image.dtype} and shape {image.shape}; "
            "expected uint8 with shape HxW, HxWx3 or HxWx4"
        )
    import cv2

    arr = np.ascontiguousarray(image)
    if arr.ndim == 3 and arr.shape[2] == 3:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    elif arr.ndim == 3 and arr.shape[2] == 4:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGBA2BGRA)
    # Compression level 1: PNGs are hashed and sent, not archived; speed matters more.
    ok, buf = cv2.imencode(".png", arr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise CrispError(f"OpenCV could not encode an image of shape {image.shape} as PNG")
    return buf.tobytes()


def sha256_hex(data: bytes) -> str:
    """Hex sha256 of ``data`` (the content hash images are keyed on)."""
    return hashlib.sha256(data).hexdigest()


def png_data_uri(png: bytes) -> str:
    """A ``data:image/png;base64,...`` URI for PNG bytes."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
