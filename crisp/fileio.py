"""Atomic file writes: a reader (or a crash) never sees half a file."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from crisp.errors import ArtifactError


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder.

    ``durable`` also fsyncs before the rename (artifacts); a cache can skip it.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as err:
        raise ArtifactError(f"cannot write {str(path)!r}: {err.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            if durable:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise ArtifactError(f"cannot write {str(path)!r}: {err.strerror}") from None
    return path


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> Path:
    return write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def png_bytes(image: np.ndarray) -> bytes:
    """PNG encoding of an RGB (H, W, 3) uint8 image."""
    from crisp.backends.images import encode_png

    return encode_png(image)


def write_png_atomic(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    return write_bytes_atomic(path, png_bytes(image))


def read_png(path: str | os.PathLike[str]) -> np.ndarray:
    """An RGB uint8 image from a PNG file."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ArtifactError(f"cannot read image {str(path)!r}")
    return image[..., ::-1].copy()


def ensure_writable_dir(path: str | os.PathLike[str]) -> Path:
    """Create ``path`` if needed and check that files can be written in it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path, prefix=".crisp-probe-", delete=True)
        probe.close()
    except OSError as err:
        raise ArtifactError(
            f"output folder {str(path)!r} is not writable ({err.strerror}); pass --out to a"
            " folder you can write"
        ) from None
    return path


def portable(path: str, folder: Path) -> str:
    """``path`` relative to ``folder`` when it lies inside it (so a moved or copied run
    directory still finds its files), else unchanged."""
    if not path:
        return path
    try:
        return str(Path(path).resolve().relative_to(Path(folder).resolve()))
    except ValueError:
        return path


def resolved(path: str, folder: Path) -> str:
    """The file a stored ``path`` names: relative ones are inside ``folder``."""
    if not path or Path(path).is_absolute():
        return path
    return str(Path(folder) / path)
