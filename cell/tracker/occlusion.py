"""Occlusion by objects of the DLO's own colour (thesis 4.6.1).

A reference run of the same job without the occluder gives, per frame, the contour
mask and where the grippers were. During the live run the contour mask is ANDed
(`cv2.bitwise_and`) with the reference mask of the reference frame whose gripper
positions are nearest to the live ones: matched by progress along the robot's path,
not by frame index, so that a run that is faster, slower or starts later still meets
the right reference.

Positions do not tell progress where the grippers stand still while the DLO changes (a
gripper turning in place, as in the twist): every reference frame of that stretch is as
near as the others. There the frame is chosen by how long the grippers have stood still,
in the reference run and in the live one (`match`'s `still_s`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import cv2
import numpy as np

from cell.tracker.params import TrackerError
from cell.tracker.roi import EMPTY_ROI, Roi

#: gripper positions (both grippers, m) closer than this are one place: the robot reports an
#: arm that stands still to the micrometre, and at the jobs' speeds a moving one's frames lie
#: a millimetre or more apart
SAME_PLACE_M = 5e-4


@dataclass(frozen=True)
class MaskCrop:
    """A binary mask (uint8, 0 or 255) of the colour image, kept over its box `roi` only."""

    roi: Roi
    mask: np.ndarray
    image_shape: tuple[int, int]  # (height, width) of the colour image

    @staticmethod
    def from_image(mask: np.ndarray) -> "MaskCrop":
        mask = np.asarray(mask)
        if mask.ndim != 2:
            raise TrackerError(f"a reference mask must be a 2-D image, got shape {mask.shape}")
        binary = np.where(mask > 0, np.uint8(255), np.uint8(0)).astype(np.uint8)
        x, y, w, h = cv2.boundingRect(binary)
        roi = Roi(x, y, x + w, y + h) if w and h else EMPTY_ROI
        return MaskCrop(roi, np.ascontiguousarray(binary[roi.slices()]), binary.shape)

    def over(self, roi: Roi) -> np.ndarray:
        """The mask over another box of the same image (0 outside this crop)."""
        out = np.zeros(roi.shape, np.uint8)
        x0, y0 = max(roi.x0, self.roi.x0), max(roi.y0, self.roi.y0)
        x1, y1 = min(roi.x1, self.roi.x1), min(roi.y1, self.roi.y1)
        if x1 > x0 and y1 > y0:
            out[y0 - roi.y0:y1 - roi.y0, x0 - roi.x0:x1 - roi.x0] = \
                self.mask[y0 - self.roi.y0:y1 - self.roi.y0, x0 - self.roi.x0:x1 - self.roi.x0]
        return out

    def to_image(self) -> np.ndarray:
        return self.over(Roi(0, 0, self.image_shape[1], self.image_shape[0]))


class ReferenceMasks:
    """Contour masks of an occlusion-free reference run, keyed by the gripper positions."""

    def __init__(self, entries: Iterable[tuple]):
        """entries: (right_base_m (3,), left_base_m (3,), mask[, t_s]) per reference frame, in
        their order; mask is a full colour-image array (non-zero = DLO) or a MaskCrop; t_s the
        time of the frame's gripper reply (s, any origin; without it on every entry, frames
        at one place are told apart by order only)."""
        positions, masks, times = [], [], []
        for i, entry in enumerate(entries):
            try:
                right, left, mask, *when = entry
                if len(when) > 1:
                    raise ValueError
                t_s = float(when[0]) if when else None
            except (TypeError, ValueError):
                raise TrackerError(f"reference entry {i} must be (right_base_m, left_base_m, mask[, t_s])") from None
            times.append(t_s if t_s is not None and np.isfinite(t_s) else None)
            r, l_ = (np.asarray(p, dtype=float).reshape(-1) for p in (right, left))
            if r.shape != (3,) or l_.shape != (3,) or not (np.isfinite(r).all() and np.isfinite(l_).all()):
                raise TrackerError(f"reference entry {i}: gripper positions must be 3 finite numbers each")
            crop = mask if isinstance(mask, MaskCrop) else MaskCrop.from_image(mask)
            if masks and crop.image_shape != masks[0].image_shape:
                raise TrackerError(f"reference entry {i}: mask is {crop.image_shape}, "
                                   f"the first one {masks[0].image_shape}")
            positions.append(_place(r, l_))
            masks.append(crop)
        if not masks:
            raise TrackerError("a reference needs at least one frame")
        self._positions = np.array(positions)
        self._masks = tuple(masks)
        if None in times:
            self._still_s = None
        else:  # the live run's own rule (StillClock), over the reference frames in their order
            clock = StillClock()
            self._still_s = np.array([clock.still_s(p[:3], p[3:], t) for p, t in zip(self._positions, times)])

    def __len__(self) -> int:
        return len(self._masks)

    @property
    def image_shape(self) -> tuple[int, int]:
        return self._masks[0].image_shape

    def match(self, right_base_m, left_base_m, still_s: float | None = None) -> tuple[int, float]:
        """Index of the reference frame with the nearest gripper positions, and that distance
        (m, the norm over both grippers). Among frames at the same place as the nearest
        (within SAME_PLACE_M), the one whose grippers had stood still for the time nearest
        `still_s` (how long the live grippers have), when both runs' times are known; other
        ties go to the earliest frame."""
        d = np.linalg.norm(self._positions - _place(right_base_m, left_base_m), axis=1)
        i = int(np.argmin(d))
        if still_s is not None and self._still_s is not None:
            same = np.flatnonzero(d <= d[i] + SAME_PLACE_M)
            i = int(same[np.argmin(np.abs(self._still_s[same] - still_s))])
        return i, float(d[i])

    def mask(self, index: int) -> MaskCrop:
        return self._masks[index]


class StillClock:
    """How long the live grippers have stood still (s): the time since they were last more
    than SAME_PLACE_M from where they are now, by the gripper replies' own clock."""

    def __init__(self):
        self._place, self._since_s = None, 0.0

    def still_s(self, right_base_m, left_base_m, t_s: float) -> float:
        place = _place(right_base_m, left_base_m)
        if self._place is None or np.linalg.norm(place - self._place) > SAME_PLACE_M or t_s < self._since_s:
            self._place, self._since_s = place, t_s
        return t_s - self._since_s


def _place(right_base_m, left_base_m) -> np.ndarray:
    """Both grippers' positions as one (6,) vector: the place a reference frame is matched by."""
    return np.concatenate([np.asarray(right_base_m, float).reshape(3), np.asarray(left_base_m, float).reshape(3)])


def and_masks(live: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The thesis's cv2.bitwise_and of the live and the reference contour masks."""
    return cv2.bitwise_and(live, reference)
