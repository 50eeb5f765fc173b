"""PNG encoding and content hashing for images sent to a model."""

from __future__ import annotations

import base64
import hashlib
import struct
import zlib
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
    arr = np.ascontiguousarray(image)
    return _png_bytes(arr if arr.ndim == 3 else arr[:, :, None])


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def _png_bytes(arr: Any) -> bytes:
    """Encode an HxWxC uint8 array (C in 1, 3, 4) as an 8-bit PNG.

    Every row uses PNG's "Sub" filter (each byte minus the byte one pixel to its
    left), computed with numpy, and the stream is deflated with zlib's RLE
    strategy at level 1: rendered frames (flat regions, smooth shading) become
    long runs of zeros, so this is both fast and compact.
    """
    import numpy as np

    h, w, c = arr.shape
    if h == 0 or w == 0:
        raise CrispError(f"cannot encode an empty image of shape {arr.shape}")
    rows = arr.reshape(h, w * c)
    filtered = np.empty((h, w * c + 1), np.uint8)
    filtered[:, 0] = 1  # filter type Sub
    filtered[:, 1 : c + 1] = rows[:, :c]
    np.subtract(rows[:, c:], rows[:, :-c], out=filtered[:, c + 1 :])  # wraps mod 256
    packer = zlib.compressobj(1, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    idat = packer.compress(filtered.tobytes()) + packer.flush()
    color_type = {1: 0, 3: 2, 4: 6}[c]
    header = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    return PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")


def sha256_hex(data: bytes) -> str:
    """Hex sha256 of ``data`` (the content hash images are keyed on)."""
    return hashlib.sha256(data).hexdigest()


def png_data_uri(png: bytes) -> str:
    """A ``data:image/png;base64,...`` URI for PNG bytes."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
