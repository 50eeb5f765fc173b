"""Image composition: labelled panels, grids, contact sheets (RGB uint8 arrays)."""

from __future__ import annotations

import cv2
import numpy as np

BAND = 26  # height of a label band in pixels
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def label(image: np.ndarray, text: str, *, band: int = BAND, dark: bool = True) -> np.ndarray:
    """``image`` with a text band above it."""
    h, w = image.shape[:2]
    color = (32, 32, 36) if dark else (235, 235, 235)
    top = np.full((band, w, 3), color, np.uint8)
    scale = band / 44.0
    size = cv2.getTextSize(text, _FONT, scale, 1)[0]
    while size[0] > w - 8 and scale > 0.25:
        scale *= 0.9
        size = cv2.getTextSize(text, _FONT, scale, 1)[0]
    fg = (245, 245, 245) if dark else (20, 20, 20)
    cv2.putText(top, text, (4, (band + size[1]) // 2), _FONT, scale, fg, 1, cv2.LINE_AA)
    return np.concatenate([top, image], axis=0)


def grid(rows: list[list[np.ndarray]], gap: int = 4) -> np.ndarray:
    """Tile images (all the same size per row) into one image with white gaps."""
    built = []
    width = 0
    for row in rows:
        h = max(im.shape[0] for im in row)
        cells = []
        for im in row:
            pad = np.full((h, im.shape[1], 3), 255, np.uint8)
            pad[: im.shape[0]] = im
            cells.append(pad)
            cells.append(np.full((h, gap, 3), 255, np.uint8))
        line = np.concatenate(cells[:-1], axis=1)
        width = max(width, line.shape[1])
        built.append(line)
    padded = []
    for line in built:
        pad = np.full((line.shape[0], width, 3), 255, np.uint8)
        pad[:, : line.shape[1]] = line
        padded += [pad, np.full((gap, width, 3), 255, np.uint8)]
    return np.concatenate(padded[:-1], axis=0)


def thumbnail(image: np.ndarray, width: int) -> np.ndarray:
    h, w = image.shape[:2]
    return cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)


def contact_sheet(images: list[np.ndarray], captions: list[str], columns: int = 4,
                  width: int = 360) -> np.ndarray:
    """Thumbnails with captions, ``columns`` per row."""
    cells = [label(thumbnail(im, width), cap) for im, cap in zip(images, captions, strict=True)]
    rows = [cells[i:i + columns] for i in range(0, len(cells), columns)]
    return grid(rows)
