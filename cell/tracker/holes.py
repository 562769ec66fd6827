"""librealsense's hole filling, mode 0 ("fill from left"), where it can matter, and a variant.

The filter gives every hole (0) the value of the nearest valid pixel to its left in the
same row; holes at the start of a row stay 0.

The variant (`farther`) gives a run of holes the farther of its two ends, where the right
end lies within the band's far limit too, else the left end as the filter does. A hole
between a nearer object and the DLO (a translucent hose's hole beside a hand resting on
it) belongs to the surface that goes on behind the object: filled from the left it took
the hand's depth, and its points stood 11 to 16 mm above the hose (docs/tracker.md). A
right end beyond the far limit (the table seen through a translucent hose, the floor past
the DLO's edge) is not taken; a translucent hose's own stray depths within the band are.
The curve model, which weighs depth a tenth of a point's image position, takes the variant
by default, the polynomials the filter's way (`HOLE_FILLING_BY_SHAPE_MODEL`, docs/tracker.md).
"""

from __future__ import annotations

import cv2
import numpy as np

from cell.tracker.roi import Roi, nonzero_xy


def fill_holes_from_left(depth_raw: np.ndarray) -> np.ndarray:
    """librealsense's hole filling, mode 0, on a whole frame (a reference for tests)."""
    d = np.asarray(depth_raw)
    cols = np.where(d != 0, np.arange(d.shape[1], dtype=np.int32)[None, :], 0)
    np.maximum.accumulate(cols, axis=1, out=cols)
    return np.take_along_axis(d, cols, axis=1)


def filled_region(depth_raw: np.ndarray, band_raw: tuple[int, int], box: Roi, reach: tuple[int, int],
                  farther: bool = False):
    """The hole-filled depth where it can matter, as an image over the region it returns:
    the filled value where it lies in 1..far, 0 elsewhere.

    `box` holds the band's raw pixels; the band's filled pixels are in its rows, from its
    left edge to the end of the hole runs they start. Nearer pixels are kept within
    `reach` of that (see `cell.tracker.depth._parallax_px`). Holes are filled only where
    the value they inherit is a kept one, which is all this needs. `farther`: the variant
    of the module doc. Returns the image (uint16) and its region of the depth grid.
    """
    near_raw, far_raw = band_raw
    far = int(min(far_raw, 65535))
    dh, dw = depth_raw.shape
    r0, r1 = max(box.y0 - reach[1], 0), min(box.y1 + reach[1], dh)
    c0 = max(box.x0 - reach[0], 0)
    sub = depth_raw[r0:r1, c0:]
    w = sub.shape[1]
    keep = cv2.inRange(sub, 1, far)  # 255 where 0 < d <= far
    zero = cv2.compare(sub, 0, cv2.CMP_EQ)
    # a run of holes that starts right after a kept pixel inherits that pixel's value
    sc, sr = nonzero_xy(cv2.bitwise_and(keep[:, :-1], zero[:, 1:]))
    sc = sc + 1
    start_values = sub[sr, sc - 1]
    if c0 > 0:
        # runs that enter the region from the left inherit from outside it
        lead = np.flatnonzero(sub[:, 0] == 0)
        if lead.size:
            left = depth_raw[r0 + lead, :c0]
            valid = left != 0
            last = c0 - 1 - np.argmax(valid[:, ::-1], axis=1)
            inherited = np.where(valid.any(axis=1), left[np.arange(lead.size), last], 0)
            ok = (inherited > 0) & (inherited <= far)
            sr = np.concatenate([sr, lead[ok]])
            sc = np.concatenate([sc, np.zeros(int(ok.sum()), sc.dtype)])
            start_values = np.concatenate([start_values, inherited[ok].astype(sub.dtype)])
    # a run ends where the next pixel is valid (the row's end otherwise): the first such
    # marker at or after the start, in raster order, in the same row
    ec, er = nonzero_xy(cv2.bitwise_and(zero[:, :-1], cv2.compare(sub[:, 1:], 0, cv2.CMP_NE)))
    ends = np.full(sr.size, w, np.int64)
    if ec.size and sr.size:
        marker = er * w + ec
        key = sr * w + sc
        pos = np.minimum(np.searchsorted(marker, key), marker.size - 1)
        found = (marker[pos] >= key) & (er[pos] == sr)
        ends[found] = ec[pos[found]] + 1
    if farther:
        # the farther of the run's two ends within the far limit (the module doc); a run at the
        # row's end has no right end and keeps its left
        at_end = np.minimum(ends, w - 1)
        end_values = np.where(ends < w, sub[sr, at_end], 0).astype(np.int64)
        behind = (end_values > start_values) & (end_values <= far)
        start_values = np.where(behind, end_values, start_values).astype(sub.dtype)
    band_runs = start_values >= near_raw
    right = max(box.x1 - c0, int(ends[band_runs].max()) if band_runs.any() else 0)
    right = min(right + reach[0], w)
    # the kept pixels as they are (0 where farther), then the runs they start
    filled = cv2.bitwise_and(sub[:, :right], sub[:, :right], mask=keep[:, :right])
    starts_in = sc < right
    sc, sr, start_values = sc[starts_in], sr[starts_in], start_values[starts_in]
    lengths = np.minimum(ends[starts_in], right) - sc
    total = int(lengths.sum())
    if total:
        offsets = np.arange(total) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        flat = filled.reshape(-1)
        flat[np.repeat(sr * right + sc, lengths) + offsets] = np.repeat(start_values, lengths)
    return filled, Roi(c0, r0, c0 + right, r1)
