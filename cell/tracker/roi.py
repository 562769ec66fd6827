"""Boxes of an image and the pixels in them."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Roi:
    """A box of an image: columns x0..x1-1, rows y0..y1-1."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def empty(self) -> bool:
        return self.x1 <= self.x0 or self.y1 <= self.y0

    @property
    def shape(self) -> tuple[int, int]:
        return max(self.y1 - self.y0, 0), max(self.x1 - self.x0, 0)

    def grow(self, margin, width: int, height: int) -> "Roi":
        """Grown by `margin` pixels (one number, or (along x, along y)), inside width x height."""
        mx, my = (margin, margin) if np.isscalar(margin) else margin
        return Roi(max(self.x0 - mx, 0), max(self.y0 - my, 0), min(self.x1 + mx, width), min(self.y1 + my, height))

    def slices(self):
        return slice(self.y0, self.y1), slice(self.x0, self.x1)


EMPTY_ROI = Roi(0, 0, 0, 0)


def placed(image: np.ndarray, at: Roi, into: Roi) -> np.ndarray:
    """`image`, the pixels of box `at`, placed into the (larger) box `into`: 0 elsewhere, same dtype."""
    out = np.zeros(into.shape, image.dtype)
    if not at.empty:
        out[at.y0 - into.y0:at.y1 - into.y0, at.x0 - into.x0:at.x1 - into.x0] = image
    return out


def halved(image: np.ndarray) -> np.ndarray:
    """Every second pixel of every second row, from the first (an odd last row or column left out)."""
    h, w = image.shape[:2]
    if h < 2 or w < 2:
        return np.zeros((h // 2, w // 2) + image.shape[2:], image.dtype)
    # an exact factor of two: nearest-neighbour resizing picks pixel 2i, and is a tenth of a strided copy's time
    return cv2.resize(image, (w // 2, h // 2), interpolation=cv2.INTER_NEAREST)


def doubled(image: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The inverse of `halved` onto `shape`: each pixel over its 2 x 2 square (an odd last row or column 0)."""
    out = np.zeros(shape, image.dtype)
    h, w = image.shape[:2]
    if h and w:
        out[:2 * h, :2 * w] = cv2.resize(image, (2 * w, 2 * h), interpolation=cv2.INTER_NEAREST)
    return out


def bbox(mask: np.ndarray) -> Roi:
    """The box around the non-zero pixels of a uint8 mask."""
    x, y, w, h = cv2.boundingRect(mask)
    return Roi(x, y, x + w, y + h)


def nonzero_xy(mask: np.ndarray):
    """(columns, rows) of the non-zero pixels of a uint8 mask, in raster order."""
    pts = cv2.findNonZero(mask)
    if pts is None:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pts = pts.reshape(-1, 2)
    return pts[:, 0].astype(np.int64), pts[:, 1].astype(np.int64)
