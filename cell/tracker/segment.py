"""DLO segmentation (thesis 4.2): depth band, colour mask, closing, contour extraction.

The thesis paints every pixel outside the depth band orange, BGR (0, 124, 255), converts
the image to HSV, keeps `cv2.inRange` of the DLO's thresholds, closes the mask (dilate,
then erode) with a square kernel, and fills the external contours whose perimeter is at
least a fraction of the longest. Every one of these operations looks at a pixel and its
kernel neighbourhood only, so it is computed on a region of interest: the box around the
band's pixels, grown by twice the kernel (where the closing of a mask that is zero
beyond the box equals the full image's). If the orange itself passes the HSV test, the
whole image is the region, as in the thesis.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from cell.tracker.depth import BandImage
from cell.tracker.params import TrackerParams
from cell.tracker.roi import Roi, halved, nonzero_xy, placed

#: the colour the thesis paints pixels outside the depth band (BGR)
ORANGE_BGR = (0, 124, 255)


@dataclass(frozen=True)
class Segmentation:
    """Masks (uint8, 0 or 255) over `roi` of the colour image."""

    roi: Roi
    hsv_mask: np.ndarray  # the colour mask of the band-filtered image
    closed: np.ndarray  # after the closing
    contour_mask: np.ndarray  # the kept contours, filled
    hsv_px: int
    closed_px: int
    contour_px: int
    contours_kept: int
    contours_found: int


@lru_cache(maxsize=64)
def orange_passes(hsv_lower: tuple, hsv_upper: tuple) -> bool:
    """Whether the orange painted outside the band passes the colour mask itself."""
    hsv = cv2.cvtColor(np.array([[ORANGE_BGR]], np.uint8), cv2.COLOR_BGR2HSV)
    return bool(cv2.inRange(hsv, np.array(hsv_lower), np.array(hsv_upper))[0, 0])


def segment(color_bgr: np.ndarray, band: BandImage, params: TrackerParams) -> Segmentation:
    """Colour mask, closing and contours of the band-filtered colour image, over a region."""
    height, width = color_bgr.shape[:2]
    orange = orange_passes(params.hsv_lower, params.hsv_upper)
    if orange:
        roi = Roi(0, 0, width, height)
    elif band.roi.empty:
        return _empty(band.roi)
    else:
        roi = band.roi.grow(2 * params.closing_kernel_px + 2, width, height)
    if orange:
        mask = np.where(placed(band.band, band.roi, roi) > 0, colour_mask(color_bgr, roi, params),
                        np.uint8(255)).astype(np.uint8)
    else:
        mask = _colour_mask_in_band(color_bgr, band, roi, params)
    closed = closing(mask, params.closing_kernel_px)
    contour_mask, kept, found = fill_long_contours(closed, params.contour_perimeter_ratio)
    return Segmentation(roi, mask, closed, contour_mask, cv2.countNonZero(mask), cv2.countNonZero(closed),
                        cv2.countNonZero(contour_mask), kept, found)


def closing(mask: np.ndarray, kernel_px: int) -> np.ndarray:
    """The thesis's closing (4.2.2): dilate, then erode, with a square kernel of side `kernel_px`."""
    kernel = np.ones((kernel_px, kernel_px), np.uint8)
    return cv2.erode(cv2.dilate(mask, kernel), kernel)


def fill_long_contours(mask: np.ndarray, ratio: float):
    """Fill the external contours whose perimeter is >= ratio x the longest (thesis 4.2.3).

    Returns the filled mask, how many contours were kept and how many were found.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = np.zeros_like(mask)
    if not contours:
        return out, 0, 0
    perimeters = [cv2.arcLength(c, True) for c in contours]
    longest = max(perimeters)
    kept = [c for c, p in zip(contours, perimeters) if p >= ratio * longest]
    cv2.drawContours(out, kept, -1, 255, thickness=cv2.FILLED)
    return out, len(kept), len(contours)


def colour_mask(color_bgr: np.ndarray, roi: Roi, params: TrackerParams, half: bool = False) -> np.ndarray:
    """The colour mask of every pixel of `roi`, whatever its depth (over `roi`); with `half`, of the
    pixels `cell.tracker.roi.halved` keeps, at half the resolution."""
    region = color_bgr[roi.slices()]
    if half:
        region = halved(region)
    if region.size == 0:
        return np.zeros(region.shape[:2], np.uint8)
    return _in_hsv_range(cv2.cvtColor(region, cv2.COLOR_BGR2HSV), params)


def _colour_mask_in_band(color_bgr: np.ndarray, band: BandImage, roi: Roi, params: TrackerParams) -> np.ndarray:
    """The colour mask of the band's pixels, 0 elsewhere (painted orange, which fails it),
    over `roi`. Only the band's pixels are converted to HSV: cvtColor works pixel by pixel,
    so they get the values a conversion of the whole image gives them."""
    mask = np.zeros(roi.shape, np.uint8)
    xs, ys = nonzero_xy(band.band)
    if xs.size:
        ys, xs = ys + band.roi.y0, xs + band.roi.x0
        # one row of pixels: cvtColor's cost is per row as much as per pixel
        pixels = np.take(color_bgr.reshape(-1, 3), ys * color_bgr.shape[1] + xs, axis=0)[None]
        hsv = cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV)
        at = (ys - roi.y0) * mask.shape[1] + (xs - roi.x0)
        mask.reshape(-1)[at] = _in_hsv_range(hsv, params)[0]
    return mask


def _in_hsv_range(hsv: np.ndarray, params: TrackerParams) -> np.ndarray:
    """255 where an HSV pixel lies within the DLO's thresholds (thesis 4.2.1), else 0."""
    return cv2.inRange(hsv, np.array(params.hsv_lower), np.array(params.hsv_upper))


def _empty(roi: Roi) -> Segmentation:
    z = np.zeros((0, 0), np.uint8)
    return Segmentation(roi, z, z, z, 0, 0, 0, 0, 0)
