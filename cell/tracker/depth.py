"""Camera-side work: hole filling, the depth band, and depth-to-colour mapping.

The thesis runs librealsense's `hole_filling_filter` (mode 0, fill from left) and
`align` (depth to colour) on every full frame, then keeps the pixels inside the
depth band. Here the same result is computed on the raw depth frame, in the
depth sensor's grid, for the pixels that can matter only:

- a hole (0) takes the value of the nearest valid pixel to its left in its row,
  as the filter does; only holes that inherit a value nearer than the band's far
  limit are filled, since a farther value can never enter the band;
- `align` writes every valid depth pixel into the rectangle of colour pixels that
  its corners land on and keeps the nearest depth per colour pixel (a z-buffer).
  A colour pixel is in the band when that nearest depth is. Depth pixels beyond
  the far limit can only ever lose the z-buffer to a nearer one or leave a colour
  pixel empty (out of the band either way), so they are not mapped. Pixels
  nearer than the band (arms, occluders) are mapped where they can reach the
  colour pixels the band's pixels reach, because they hide them.

The result equals librealsense's hole filling + align + band bit for bit (the
tests compare them on the same frames); it is returned for a region of interest
of the colour image only, the box around the band's pixels. The hole filling is
in `cell.tracker.holes`, the projection arithmetic in `cell.tracker.camera_model`. The
mapping and the z-buffer are compiled loops (Numba): they run once per mapped depth pixel,
some twelve thousand a frame at 848x480.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np

from cell.tracker import camera_model as cm
from cell.tracker.holes import filled_region
from cell.tracker.params import TrackerError
from cell.tracker.roi import EMPTY_ROI, Roi, bbox
from cell.values import Frame

#: colour pixels one depth pixel's rectangle can span, and then some (the footprint term
#: of the parallax bound)
_FOOTPRINT_PX = 4
#: the parallax bound assumes the depth and colour sensors nearly parallel (D400: ~1 mrad)
_SMALL_ROTATION_RAD = 0.05


@dataclass(frozen=True)
class BandImage:
    """The depth band in the colour grid, over `roi`.

    depth_raw: the aligned depth (raw units) of the colour pixels whose nearest mapped
        depth is at most the far limit; 0 elsewhere (farther, or no depth).
    band: 255 where the aligned depth lies in the band, else 0 (uint8).
    """

    roi: Roi
    depth_raw: np.ndarray
    band: np.ndarray
    band_px: int
    mapped_px: int  # depth pixels mapped into the colour grid


def band_image(frame: Frame, band_raw: tuple[int, int], hole_filling: str = "left") -> BandImage:
    """Hole filling, band and depth-to-colour mapping of one frame (see the module doc).

    `hole_filling`: "left" is librealsense's (mode 0), "farther" the variant of
    `cell.tracker.holes.filled_region`; a frame the camera aligned has its holes filled already."""
    near_raw, far_raw = band_raw
    color = frame.color_intrinsics
    width, height = color.width, color.height
    depth = _checked_depth(frame)
    empty = BandImage(EMPTY_ROI, np.zeros((0, 0), np.uint16), np.zeros((0, 0), np.uint8), 0, 0)
    if frame.depth_aligned:
        # the frame is already in the colour grid (hole-filled and aligned by the camera)
        inside = cv2.inRange(depth, near_raw, far_raw)
        roi = bbox(inside)
        if roi.empty:
            return empty
        sl = roi.slices()
        d = np.where(depth[sl] <= far_raw, depth[sl], 0).astype(np.uint16)
        band = np.ascontiguousarray(inside[sl])
        return BandImage(roi, d, band, int(cv2.countNonZero(band)), 0)
    if not (cm.intrinsics_ok(frame.depth_intrinsics) and cm.intrinsics_ok(color)):
        raise TrackerError("frame intrinsics must have finite, positive focal lengths and finite centres")
    # Hole filling copies values: the band's filled pixels lie in the rows of its raw
    # pixels, from their leftmost column on.
    box = bbox(cv2.inRange(depth, near_raw, far_raw))
    if box.empty:
        return empty
    dh, dw = depth.shape
    # Nearer pixels matter within the parallax they can have relative to the band. The
    # nearest depth anywhere bounds a first box; the nearest depth in it bounds the final one.
    first = box.grow(_parallax_px(frame, _nearest_raw(depth), far_raw), dw, dh)
    z_min_raw = _nearest_raw(depth[first.y0:first.y1, first.x0:])
    reach = _parallax_px(frame, z_min_raw, far_raw)
    filled, region = filled_region(depth, band_raw, box, reach, farther=hole_filling == "farther")
    # the pixels to map: the band's, and the nearer ones within reach of them
    selected = cv2.inRange(filled, near_raw, far_raw)
    nearer = cv2.inRange(filled, 1, near_raw - 1)
    if cv2.countNonZero(nearer):
        mx, my = reach
        grown = cv2.dilate(selected, np.ones((2 * my + 1, 2 * mx + 1), np.uint8))
        selected = cv2.bitwise_or(selected, cv2.bitwise_and(nearer, grown))
    k, inverse, modified = cm.align_model(frame.depth_intrinsics, color, frame.depth_to_color)
    rects, values, in_band = _rects(selected, filled, region.x0, region.y0, near_raw, np.float32(frame.depth_scale_m),
                                    k, inverse, modified, cm.align_uses_bottom_right(frame.depth_intrinsics, color))
    roi = _rects_roi(rects[in_band], width, height)
    if roi.empty:
        return empty
    zbuf = np.full(roi.shape, np.iinfo(np.uint16).max, np.uint16)
    _splat(zbuf, roi.x0, roi.y0, rects, values)
    # colour pixels no depth pixel landed on: 0, as align leaves them
    zbuf = cv2.threshold(zbuf, np.iinfo(np.uint16).max - 1, 0, cv2.THRESH_TOZERO_INV)[1]
    band = cv2.inRange(zbuf, near_raw, far_raw)
    return BandImage(roi, zbuf, band, int(cv2.countNonZero(band)), len(values))


def _parallax_px(frame: Frame, z_min_raw: float, far_raw: int) -> tuple[int, int]:
    """How far (depth-grid pixels, along x and y) a depth pixel at least z_min deep can lie
    from a band pixel whose colour pixels it covers.

    Colour pixel u = fc (z x_n + t_x) / (z + t_z) for a depth pixel of normalised
    coordinate x_n at depth z (the rotation is a few milliradians): the only term that
    depends on z is fc (t_x - x_n t_z) / z. Two depths z1 < z2 that land on one colour
    pixel are therefore at most fd (|t_x| + |t_z|) (1/z1 - 1/z2) depth pixels apart, and
    z2 <= far. Add each rectangle's footprint, and a factor for what the first-order
    model leaves out (1.5; 2 with distortion coefficients).
    """
    rotation = np.asarray(frame.depth_to_color.rotation, dtype=float)
    if np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1, 1)) > _SMALL_ROTATION_RAD:
        # not a D400's depth-to-colour rotation: the first-order bound does not hold, map all
        return frame.depth_intrinsics.width, frame.depth_intrinsics.height
    scale = frame.depth_scale_m
    inv = max(1.0 / max(z_min_raw * scale, 1e-3) - 1.0 / (far_raw * scale), 0.0)
    t = np.abs(np.asarray(frame.depth_to_color.translation_m, dtype=float))
    fd, fc = frame.depth_intrinsics, frame.color_intrinsics
    footprint = _FOOTPRINT_PX * max(fd.fx / fc.fx, fd.fy / fc.fy, 1.0)
    distorted = any(fd.coeffs) or (fc.model == "modified_brown_conrady" and any(fc.coeffs))
    factor = 2.0 if distorted else 1.5
    mx = factor * (fd.fx * (t[0] + t[2]) * inv + footprint) + 2
    my = factor * (fd.fy * (t[1] + t[2]) * inv + footprint) + 2
    return int(np.ceil(mx)), int(np.ceil(my))


def _nearest_raw(depth_raw: np.ndarray) -> int:
    """The smallest non-zero depth. Both images searched hold a band pixel, so it is also
    the smallest depth in 1..far."""
    return int(np.min(depth_raw - np.uint16(1))) + 1  # a hole (0) wraps round to the maximum


def _checked_depth(frame: Frame) -> np.ndarray:
    depth = frame.depth_z16
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype != np.uint16:
        raise TrackerError(f"depth_z16 must be a 2-D uint16 array, got "
                           f"{getattr(depth, 'dtype', type(depth))} {getattr(depth, 'shape', '')}")
    grid = frame.color_intrinsics if frame.depth_aligned else frame.depth_intrinsics
    if depth.shape != (grid.height, grid.width):
        raise TrackerError(f"depth_z16 is {depth.shape[1]}x{depth.shape[0]} but its intrinsics say "
                           f"{grid.width}x{grid.height}")
    if not (np.isfinite(frame.depth_scale_m) and frame.depth_scale_m > 0):
        raise TrackerError(f"depth_scale_m must be a positive number, got {frame.depth_scale_m}")
    return np.ascontiguousarray(depth)


def _rects_roi(rects: np.ndarray, width: int, height: int) -> Roi:
    """The box of colour pixels that the rectangles (u0, v0, u1, v1 rows) cover, in the image."""
    if len(rects) == 0:
        return EMPTY_ROI
    low, high = rects[:, :2].min(axis=0), rects[:, 2:].max(axis=0)
    return Roi(max(int(low[0]), 0), max(int(low[1]), 0), min(int(high[0]) + 1, width), min(int(high[1]) + 1, height))


@numba.njit(cache=True, error_model="numpy")
def _rects(selected, filled, x0, y0, near_raw, scale, k, inverse, modified, bottom_right):
    """For every selected pixel of the region (raster order) the rectangle of colour pixels
    (u0, v0, u1, v1, inclusive) that align writes its depth to, its depth (raw) and whether it
    lies in the band (at least `near_raw`; the selection holds nothing farther than the band).
    (x0, y0): the region's origin in the depth grid; k, inverse, modified: camera_model.align_model's."""
    n = 0
    for r in range(selected.shape[0]):
        for c in range(selected.shape[1]):
            if selected[r, c]:
                n += 1
    rects = np.empty((n, 4), np.int32)
    values = np.empty(n, np.uint16)
    in_band = np.empty(n, np.bool_)
    i = 0
    low, high = np.float32(-0.5), np.float32(0.5)
    for r in range(selected.shape[0]):
        for c in range(selected.shape[1]):
            if not selected[r, c]:
                continue
            z_raw = filled[r, c]
            z_m = np.float32(z_raw) * scale
            u0, v0 = cm.align_corner(c + x0, r + y0, z_m, low, k, inverse, modified)
            u1, v1 = cm.align_corner(c + x0, r + y0, z_m, high, k, inverse, modified) if bottom_right else (u0, v0)
            rects[i, 0], rects[i, 1], rects[i, 2], rects[i, 3] = u0, v0, u1, v1
            values[i] = z_raw
            in_band[i] = z_raw >= near_raw
            i += 1
    return rects, values, in_band


@numba.njit(cache=True, error_model="numpy")
def _splat(zbuf, x0, y0, rects, values):
    """Write each rectangle's depth into the z-buffer (whose top-left pixel is colour pixel
    (x0, y0)), keeping the nearest: align's rule, which does not depend on the order of the
    writes. Rectangles are clipped to the buffer (align skips the colour pixels outside the
    image, and outside the box nothing is needed)."""
    h, w = zbuf.shape
    for i in range(len(values)):
        z = values[i]
        for v in range(max(rects[i, 1] - y0, 0), min(rects[i, 3] - y0, h - 1) + 1):
            for u in range(max(rects[i, 0] - x0, 0), min(rects[i, 2] - x0, w - 1) + 1):
                if z < zbuf[v, u]:
                    zbuf[v, u] = z
