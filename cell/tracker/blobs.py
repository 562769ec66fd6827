"""Blobs of the DLO's colour touching it, left out of the contour mask (beyond the thesis).

Without a reference run (thesis 4.6.1), an object of the DLO's colour that touches
it (a box resting on it, a part lying across it) joins its contour, and the curve
is drawn onto the object's points. Such an object is wider than any stretch of the
DLO: a mask pixel farther than half of `BLOB_WIDTH` from the mask's edge, measured
in metres at the pixel's own depth, lies inside something wider than that, and its
disc belongs to the object. The object is every mask pixel within that radius (and
a `MARGIN` for its fringe) of such a core pixel, the morphological opening of the
mask rebuilt from its core, with the corners the opening rounds off (pieces of the mask
left wholly within sqrt(2) of that radius); the DLO's own stretches leading into it stay,
and the stretch it hides is bridged as any hidden stretch is.

The object is measured whole: on the colour mask of every pixel, whatever its depth,
closed as the band's mask is. The band cuts an object that rises out of it (a box
resting on the DLO, its top nearer than the band's near limit) or that the depth sees
through (a box of a translucent hose's material), and leaves in the contour mask a
stretch of it narrower than a blob, along its edge, where the curve was drawn. That mask
is made at half the colour image's resolution: a blob is at least 25 mm wide, 17 px at
half resolution at 0.75 m, and the colour of every pixel at full resolution cost 0.63 ms
a frame at p50 (bench/tracker_versions.py), at half 0.23 ms. A pixel without a depth in
the band's reach is taken at the band's near limit: such an object is a blob only where
it would be one that near, its narrowest.

`BLOB_WIDTH` is the larger of `BLOB_DIAMETERS` DLO diameters and `BLOB_MIN_WIDTH_M`:
two strands side by side, with the closing's gap between them filled, stay below
both (a 4 mm DLO's two strands and a 6 mm gap: 14 mm); the scoreboard's box
(6 x 4 cm) is above both.
"""

from __future__ import annotations

import cv2
import numpy as np

from cell.tracker.depth import BandImage
from cell.tracker.roi import Roi, bbox, doubled, halved, placed
from cell.tracker.segment import closing

#: an object is a blob where it is wider than this many DLO diameters ...
BLOB_DIAMETERS = 3.0
#: ... and wider than this (m)
BLOB_MIN_WIDTH_M = 0.025
#: the blob's fringe left out with it (m beyond the rebuilt opening: shading, mixed pixels)
MARGIN_M = 0.003


def blob_width_m(diameter_m: float) -> float:
    """The width (m) above which a region of the mask is no stretch of a DLO of `diameter_m`."""
    return max(BLOB_DIAMETERS * diameter_m, BLOB_MIN_WIDTH_M)


def blob_mask(contour_mask: np.ndarray, colour_half: np.ndarray, roi: Roi, band: BandImage, near_raw: int,
              fx_px: float, depth_scale_m: float, diameter_m: float, closing_kernel_px: int) -> np.ndarray | None:
    """The pixels (over `roi`, uint8 255) of the contour mask that belong to blobs, or None when there is none.

    `colour_half`: the colour mask of every pixel of `roi` whatever its depth, at half the resolution
    (`cell.tracker.segment.colour_mask`); it is closed with the contour mask, as the band's mask was
    (shading leaves specks of another colour on a box), with half of `closing_kernel_px`. `band`
    gives each colour pixel's depth (raw units, 0: none or beyond the band); a pixel without one is
    taken at the band's near limit `near_raw`. `fx_px` is the colour camera's focal length in pixels,
    so that a pixel's distance to the mask's edge, d_px * z / fx, is in metres.
    """
    if contour_mask.size == 0 or band.roi.empty or min(colour_half.shape) == 0:
        return None
    far_m = float(band.depth_raw.max()) * depth_scale_m
    if far_m <= 0.0:
        return None
    half_m = blob_width_m(diameter_m) / 2.0
    whole = closing(cv2.bitwise_or(colour_half, halved(contour_mask)), max(closing_kernel_px // 2, 1))
    # most frames have no blob: a core pixel lies more than half_m * fx / far_m px from the mask's
    # edge (half that at half the resolution), so the square of half side h <= that / sqrt(2) round
    # it is all mask; where an erosion by that square (separable, a tenth of the distance
    # transform's time) leaves nothing, no pixel is one
    h = int(half_m * fx_px / far_m / np.sqrt(2.0) / 2.0)
    if h >= 1 and not cv2.erode(whole, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * h + 1, 2 * h + 1))).any():
        return None
    inside_px = 2.0 * cv2.distanceTransform(whole, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    z_raw = halved(placed(band.depth_raw, band.roi, roi))
    z_m = np.where(z_raw == 0, np.uint16(near_raw), z_raw) * np.float32(depth_scale_m)
    # d_px * z / fx > half; the near limit makes a pixel without depth a core pixel only where an
    # object that near would be wider than a blob there
    core_half = inside_px * z_m > np.float32(half_m * fx_px)
    if not core_half.any():
        return None
    # the disc of each core pixel at the core's own depth: the opening of the mask with that disc;
    # only the contour mask's pixels of it are left out (the others are in no cloud)
    z_core_m = float(np.median(z_m[core_half]))
    radius_px = (half_m + MARGIN_M) * fx_px / z_core_m
    core = doubled(core_half.astype(np.uint8), contour_mask.shape)
    to_core_px = cv2.distanceTransform(np.where(core > 0, np.uint8(0), np.uint8(255)), cv2.DIST_L2,
                                       cv2.DIST_MASK_PRECISE)
    blob = np.where((to_core_px <= radius_px) & (contour_mask > 0), np.uint8(255), np.uint8(0))
    return cv2.bitwise_or(blob, _corners(contour_mask, blob, to_core_px <= radius_px * np.sqrt(2.0)))


def _corners(contour_mask: np.ndarray, blob: np.ndarray, zone: np.ndarray) -> np.ndarray:
    """The pieces of the contour mask that the blob leaves and that lie wholly within `zone`
    (the blob's core grown by sqrt(2) times the blob's radius), uint8 255.

    The opening rounds a square corner off: a box's corners stay in the mask, up to
    (sqrt(2) - 1) of the radius beyond the rebuilt disc (a box on the twist's coil: 20 to 100
    px a frame, 19 to 47 mm from the DLO, the fresh chain drawn towards them). Growing the
    disc by sqrt(2) would take them, and the DLO's own stretches leading into the box with
    them (the loop with a box of its colour on it: 2.3 to 3.4 mm mean). A corner is a piece
    with no pixel beyond the zone; the DLO leaving the box reaches out of it."""
    rest = cv2.bitwise_and(contour_mask, cv2.bitwise_not(blob))
    out = np.zeros_like(blob)
    near = cv2.bitwise_and(rest, zone.view(np.uint8))
    # a corner lies in the box round the mask's pixels in the zone; on the box grown by a pixel, no
    # pixel of the mask is in the zone, so a piece that the box cuts shows there that it reaches out
    box = bbox(near).grow(1, rest.shape[1], rest.shape[0])
    if box.empty:
        return out
    sl = box.slices()
    count, labels = cv2.connectedComponents(rest[sl], connectivity=8)
    if count <= 1:
        return out
    reaching_out = np.zeros(count, bool)
    reaching_out[labels[(rest[sl] > 0) & ~zone[sl]]] = True
    reaching_out[0] = True  # the background
    out[sl] = np.where(reaching_out[labels], np.uint8(0), np.uint8(255))
    return out
