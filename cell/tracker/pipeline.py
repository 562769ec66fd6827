"""The tracker: one frame and the gripper positions in, one Shape out (thesis chapter 4).

The stages, in order (each a pure function of its own module):

    camera     depth.band_image        hole filling (params.hole_filling_used), depth band, depth -> colour
    segment    segment.segment         HSV mask, closing, contours >= ratio x the longest, filled
    occlusion  occlusion               AND with the reference run's mask (thesis 4.6.1), [blobs of the DLO's colour left out]
    cloud      cloud.cloud_pixels      deprojection of the kept pixels (camera frame)
    downsample cloud.voxel_centres     voxel grid, [tube gate,] statistical outlier removal (cloud.remove_outliers)
    fit        fit.fit_curve           [surface to axis,] + gripper points, Lasso y(x), z(x), samples, AMSE
               or curve.fit_chain      (shape_model: curve) a chain by arc length between the grip points

Everything except `latency_ms` is a deterministic function of the inputs: the same frame
and gripper reply give a bit-identical Shape (pass a fake `clock` to make the latencies
repeat too). With the stateful options (`TrackerParams.stateful`: an adaptive depth band,
the tube gate, the curve model) the inputs include the frames tracked before, in order: the Tracker keeps
its last tracked shape (`cell.tracker.prior`). Every Shape carries the same `counts` and
`latency_ms` keys.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable

import cv2
import numpy as np

from cell.tracker import camera_model as cm
from cell.tracker import compiled
from cell.tracker.blobs import blob_mask, blob_width_m
from cell.tracker.cloud import cloud_pixels, deproject_pixels, remove_outliers, surface_to_axis, voxel_centres
from cell.tracker.curve import arc_length_m, fit_chain, longest_unseen_m, misfit_m2, resample
from cell.tracker.depth import band_image
from cell.tracker.fit import fit_curve, fitting_frame, usable_degree
from cell.heap import keep_freed_memory
from cell.tracker.occlusion import MaskCrop, ReferenceMasks, StillClock, and_masks
from cell.tracker.params import TrackerError, TrackerParams
from cell.tracker.prior import MAX_TRAVEL_M, Prior, adaptive_band_m, in_tube
from cell.tracker.segment import colour_mask, segment
from cell.values import DEGRADED, LOST, TRACKED, Calibration, Frame, GripperReply, Shape, transform_points

#: Shape.counts: pixels or points that survived each stage (-1: the stage did not run)
COUNTS = dict(band_px=0, mapped_px=0, hsv_px=0, closed_px=0, contours_found=0, contours_kept=0, contour_px=0,
              reference_frame=-1, reference_px=-1, cloud_pts=0, downsampled_pts=0, gated_pts=-1, inlier_pts=0,
              gripper_pts=0, fit_pts=0, degree=-1)
#: the curve model starts afresh from the whole cloud too when the tube gate keeps less than this
GATE_KEPT_RATIO = 0.7
#: ... and takes it only if it is not longer than this times the held length (or the last one),
FRESH_LENGTH_RATIO = 1.015
#: if its capped mean squared misfit to the whole cloud is below this times the warm chain's (0.7
#: left the warm chain 13 mm off in single frames at ratios of 0.705 and 0.709, the grippers
#: turning fastest: the twist, the U with distractors)
FRESH_CLOUD_RATIO = 0.75
#: ... and whose capped mean squared misfit to the tube's own points is at most this times the warm
#: chain's (measured: 1.0 where the tube cut the DLO off, 4 to 20 where the fresh chain went to a box;
#: 1.8 to 2.4 on the 6 cm loop turning with the grippers, half of it in the tube where it was: at 1.5
#: the warm chain stayed there about 20 mm off for eight frames. From 1.5 to 3 no scoreboard run moved)
FRESH_TUBE_RATIO = 3.0
#: Shape.latency_ms keys, in pipeline order, then "total"
STAGES = ("camera", "segment", "occlusion", "cloud", "downsample", "fit")


@dataclass(frozen=True)
class FitInput:
    """What the fit of one frame starts from: the cloud inliers (after the surface-to-axis
    move when the parameters ask for it) and the gripper points, camera frame, metres."""

    inliers_cam_m: np.ndarray  # (M, 3)
    grippers_cam_m: np.ndarray  # (G, 3), G <= 2: the finite ones of the reply, right first
    latency_ms: float  # camera to downsample (and the axis move)


class Tracker:
    """Tracks the DLO in one frame at a time; holds parameters and calibration and, with
    `params.stateful`, the last tracked shape (frames must then come in their order)."""

    def __init__(self, params: TrackerParams, calibration: Calibration, reference: ReferenceMasks | None = None,
                 clock: Callable[[], float] = time.perf_counter):
        if not isinstance(params, TrackerParams):
            raise TrackerError(f"params must be TrackerParams, got {type(params).__name__}")
        if params.missing():
            raise TrackerError(f"params: {', '.join(params.missing())} not set (a job takes its DLO's: "
                               f"TrackerParams.for_dlo)")
        cam_to_base = np.asarray(calibration.cam_to_base, dtype=float)
        if cam_to_base.shape != (4, 4) or not np.isfinite(cam_to_base).all():
            raise TrackerError("calibration.cam_to_base must be a finite 4x4 matrix")
        if reference is not None and not isinstance(reference, ReferenceMasks):
            raise TrackerError(f"reference must be ReferenceMasks, got {type(reference).__name__}")
        self.params = params
        self.cam_to_base = cam_to_base
        self.base_to_cam = np.linalg.inv(cam_to_base)
        # the base frame's z is up: gravity in the camera frame, for the curve model's sag
        self._down_cam = self.base_to_cam[:3, :3] @ np.array([0.0, 0.0, -1.0])
        self.reference = reference
        self._clock = clock
        self._prior: Prior | None = None
        self._still = StillClock()  # how long the grippers have stood still: for the reference match
        self._seen_length_m: float | None = None  # the curve's length when last seen whole
        keep_freed_memory()  # a frame's temporaries would fault their pages in on every frame
        compiled.ready()  # seconds on a first run: before the first frame, not in it

    def reset(self) -> None:
        """Forget the last tracked shape: the next frame is tracked as a first one."""
        self._prior = None
        self._still = StillClock()
        self._seen_length_m = None

    def track(self, frame: Frame, grippers: GripperReply) -> Shape:
        return self.track_with_mask(frame, grippers)[0]

    def track_with_mask(self, frame: Frame, grippers: GripperReply) -> tuple[Shape, MaskCrop]:
        """The Shape and the frame's contour mask before any reference AND (what a
        ReferenceMasks keeps of a reference run)."""
        shape, kept = self.track_with_kept(frame, grippers)
        return shape, kept.mask

    def track_with_kept(self, frame: Frame, grippers: GripperReply) -> tuple[Shape, "Kept"]:
        """The Shape and what the stages kept of the frame (read-only, for a live viewer)."""
        prepared = self._prepare(frame, grippers)
        shape = prepared.shape
        if shape is None:
            shape = self._fit(frame, prepared)
            self._remember(shape, prepared.grips_cam)
        return shape, Kept(prepared.crop, prepared.inliers, *(prepared.tube or (None, 0.0)))

    def fit_input(self, frame: Frame, grippers: GripperReply) -> FitInput:
        """The points this tracker would fit in this frame, without fitting them or changing
        its state (a peer method's input: the same cloud)."""
        prepared = self._prepare(frame, grippers)
        grip = np.array([g for g in prepared.grips_cam if g is not None]).reshape(-1, 3)
        return FitInput(prepared.inliers, grip, prepared.watch.elapsed_ms())

    def _prepare(self, frame: Frame, grippers: GripperReply) -> "_Prepared":
        p = self.params
        watch = _Stopwatch(self._clock)
        counts = dict(COUNTS)
        color = _checked_color(frame)
        image_shape = color.shape[:2]
        grips_base = _gripper_positions(grippers)
        grips_cam = [None if g is None else transform_points(self.base_to_cam, g)[0] for g in grips_base]
        if not (cm.intrinsics_ok(frame.color_intrinsics) and cm.intrinsics_ok(frame.depth_intrinsics)):
            shape = self._lost(frame, counts, watch, "lost: the frame's intrinsics are not finite positive numbers")
            return _Prepared(counts, watch, grips_cam, np.zeros((0, 3)), "",
                             MaskCrop.from_image(np.zeros(image_shape, np.uint8)), shape)
        expected = self._expected(grips_cam)

        band_m = None
        if p.depth_band == "adaptive" and grips_cam[0] is not None and grips_cam[1] is not None:
            band_m = adaptive_band_m(expected, np.array(grips_cam), p.depth_band_m, p.band_margin_m)
        band_raw = p.band_raw(frame.depth_scale_m, band_m)
        band = band_image(frame, band_raw, p.hole_filling_used)
        counts.update(band_px=band.band_px, mapped_px=band.mapped_px)
        watch.lap("camera")

        seg = segment(color, band, p)
        counts.update(hsv_px=seg.hsv_px, closed_px=seg.closed_px, contours_found=seg.contours_found,
                      contours_kept=seg.contours_kept, contour_px=seg.contour_px)
        watch.lap("segment")

        keep, ref_note = self._occlusion(seg, grips_base, grippers.t_monotonic_s, counts, image_shape)
        keep, blob_note = self._without_blobs(seg, band, band_raw[0], color, frame, keep)
        watch.lap("occlusion")

        u, v, raw = cloud_pixels(seg, band, keep)
        points = deproject_pixels(frame.color_intrinsics, u, v, raw, frame.depth_scale_m)
        counts["cloud_pts"] = len(points)
        watch.lap("cloud")

        centres = voxel_centres(points, p)
        counts["downsampled_pts"] = len(centres)
        gated, gate_note, tube = self._gate(centres, expected, grips_cam, counts)
        inliers = remove_outliers(gated, p)
        counts["inlier_pts"] = len(inliers)
        ungated = None
        if p.shape_model == "curve" and len(gated) < GATE_KEPT_RATIO * len(centres):
            # the tube left much of the cloud out: the DLO may have changed faster than the
            # grippers moved it; the curve model gets the whole cloud to start afresh from
            ungated = remove_outliers(centres, p)
        if p.centreline == "axis":
            inliers = surface_to_axis(inliers, p.dlo_diameter_m / 2.0)
            ungated = None if ungated is None else surface_to_axis(ungated, p.dlo_diameter_m / 2.0)
        watch.lap("downsample")
        notes = ref_note + blob_note + gate_note
        if band_m is not None:
            source = "the last shape" if expected is not None else "the fixed band and the grippers"
            notes += f"; depth band {band_m[0]:.3f}..{band_m[1]:.3f} m from {source}"
        crop = MaskCrop(seg.roi, seg.contour_mask, image_shape)
        return _Prepared(counts, watch, grips_cam, inliers, notes, crop, None, p.gate == "tube" and expected is None,
                         expected, ungated, tube, _gripper_tangents_cam(grippers, self.base_to_cam))

    def _gate(self, centres, expected, grips_cam, counts):
        """The voxel centres inside the tube around the expected shape (the tube gate)."""
        p = self.params
        if p.gate != "tube" or expected is None:
            return centres, "", None
        # the tube widens with how far the grippers went since the last shape was tracked
        radius = p.gate_radius_m + self._prior.travel_m(*grips_cam)
        kept = centres[in_tube(centres, expected, radius)]
        counts["gated_pts"] = len(kept)
        note = f"; {len(kept)} of {len(centres)} voxels in the {radius * 1e3:.0f} mm tube around the last shape"
        return kept, note, (expected, radius)

    def _expected(self, grips_cam):
        """The last tracked shape moved with the grippers, or None when there is none to trust."""
        if self._prior is None or grips_cam[0] is None or grips_cam[1] is None:
            return None
        if self._prior.travel_m(*grips_cam) > MAX_TRAVEL_M:
            return None
        return self._prior.expected(*grips_cam)

    def _remember(self, shape: Shape, grips_cam) -> None:
        if not self.params.stateful:
            return
        if shape.status == TRACKED and grips_cam[0] is not None and grips_cam[1] is not None:
            self._prior = Prior.of(shape.points_cam_m, grips_cam[0], grips_cam[1])

    def _occlusion(self, seg, grips_base, t_s, counts, image_shape):
        """The live contour mask ANDed with the reference frame nearest in gripper positions."""
        ref = self.reference
        if ref is None:
            return None, ""
        if ref.image_shape != image_shape:
            raise TrackerError(f"the reference masks are {ref.image_shape[1]}x{ref.image_shape[0]}, "
                               f"the frame is {image_shape[1]}x{image_shape[0]}")
        if grips_base[0] is None or grips_base[1] is None:
            return None, "; no gripper positions to match the reference run: mask not ANDed"
        index, distance = ref.match(*grips_base, still_s=self._still.still_s(*grips_base, t_s))
        keep = and_masks(seg.contour_mask, ref.mask(index).over(seg.roi))
        counts.update(reference_frame=index, reference_px=int(np.count_nonzero(keep)))
        return keep, f"; ANDed with reference frame {index} ({distance * 1e3:.1f} mm away)"

    def _without_blobs(self, seg, band, near_raw, color, frame, keep):
        """`keep` (None: the whole contour mask) less the blobs of the DLO's colour (cell.tracker.blobs);
        `near_raw`: the band's near limit, `color`: the frame's checked colour image, as `segment` saw it."""
        p = self.params
        if p.blobs != "remove":
            return keep, ""
        blob = blob_mask(seg.contour_mask, colour_mask(color, seg.roi, p, half=True), seg.roi, band,
                         near_raw, frame.color_intrinsics.fx, frame.depth_scale_m, p.dlo_diameter_m,
                         p.closing_kernel_px)
        if blob is None:
            return keep, ""
        free = cv2.bitwise_not(blob)
        keep = free if keep is None else cv2.bitwise_and(keep, free)
        return keep, (f"; {cv2.countNonZero(blob)} px of something of the DLO's colour wider than "
                      f"{blob_width_m(p.dlo_diameter_m) * 1e3:.0f} mm left out")

    def _fit(self, frame, prepared: "_Prepared") -> Shape:
        p = self.params
        counts, watch, inliers, grips_cam, ref_note = (prepared.counts, prepared.watch, prepared.inliers,
                                                       prepared.grips_cam, prepared.notes)
        grip = np.array([g for g in grips_cam if g is not None]).reshape(-1, 3)
        counts["gripper_pts"] = len(grip)
        everything = np.vstack([inliers, grip])
        if len(inliers) >= p.min_cloud_points and len(everything):
            status, used = TRACKED, everything
            note = f"{len(inliers)} cloud points + {len(grip)} gripper points"
        elif len(grip) == 2:
            status, used = DEGRADED, grip
            note = (f"only {len(inliers)} cloud points (fewer than {p.min_cloud_points}): "
                    f"fitted on the gripper points (thesis 4.6.2)")
        else:
            status, used = DEGRADED, everything
            note = f"only {len(inliers)} cloud points (fewer than {p.min_cloud_points}) and {len(grip)} gripper points"
        counts["fit_pts"] = len(used)
        if p.shape_model == "curve":
            model = self._curve(inliers if status == TRACKED else inliers[:0], prepared, status)
        else:
            model = self._polynomial(inliers, used, prepared, status)
        if isinstance(model, str):
            return self._lost(frame, counts, watch, f"lost: {model} ({note}){ref_note}")
        points_cam = model.points_cam_m
        if not (np.isfinite(points_cam).all() and np.isfinite(model.coeffs_y).all()
                and np.isfinite(model.coeffs_z).all()):
            return self._lost(frame, counts, watch, f"lost: the fit is not finite ({note}){ref_note}")
        points_base = transform_points(self.cam_to_base, points_cam)
        pixels = cm.project(frame.color_intrinsics, points_cam).astype(np.float64)
        pixels[~(points_cam[:, 2] > 0)] = np.nan  # behind the camera: no pixel
        length_m = arc_length_m(points_cam)
        unseen_m = longest_unseen_m(points_cam, inliers, p.voxel_size_m)
        if p.shape_model == "curve" and status == TRACKED and unseen_m <= 2 * p.voxel_size_m:
            self._seen_length_m = length_m  # the length to hold where none is given
        held = p.held_length_m if p.held_length_m is not None else float("nan")
        watch.lap("fit")
        return Shape(frame_index=frame.index, status=status, points_cam_m=points_cam, points_base_m=points_base,
                     pixels=pixels, coeffs_y=model.coeffs_y, coeffs_z=model.coeffs_z, fit_to_cam=model.fit_to_cam,
                     amse_xy_cm2=model.amse_xy_cm2, amse_xz_cm2=model.amse_xz_cm2, counts=counts,
                     latency_ms=watch.result(), message=f"{status}: {note}, {model.note}{ref_note}",
                     length_m=length_m, held_length_m=held, unseen_m=unseen_m)

    def _polynomial(self, inliers, used, prepared: "_Prepared", status) -> "_Model | str":
        """The thesis's y(x), z(x) (4.4) through the used points, sampled in the camera frame."""
        p, counts = self.params, prepared.counts
        frame_fit = fitting_frame(p.fit_frame, *prepared.grips_cam)
        pts_fit = transform_points(np.linalg.inv(frame_fit.fit_to_cam), used)
        if len(used) < 2 or usable_degree(pts_fit[:, 0], p.degree) < 1:
            return "no usable points"
        fit = fit_curve(pts_fit, p.degree, p.lasso_alpha, p.samples)
        trimmed = ""
        if prepared.trim and status == TRACKED:
            # no last shape to gate with: the tube goes around this frame's own first fit
            near = in_tube(pts_fit[:len(inliers)], fit.samples_fit_m, p.gate_radius_m)
            if p.min_cloud_points <= near.sum() < len(inliers):
                pts_fit = np.vstack([pts_fit[:len(inliers)][near], pts_fit[len(inliers):]])
                counts["fit_pts"] = len(pts_fit)
                trimmed = f"{int(near.sum())} of them within {p.gate_radius_m * 1e3:g} mm of a first fit: refitted, "
                fit = fit_curve(pts_fit, p.degree, p.lasso_alpha, p.samples)
        counts["degree"] = fit.degree
        frame_note = f"{frame_fit.name} frame" + (f" ({frame_fit.note})" if frame_fit.note else "")
        return _Model(transform_points(frame_fit.fit_to_cam, fit.samples_fit_m), fit.coeffs_y, fit.coeffs_z,
                      frame_fit.fit_to_cam, fit.amse_xy_cm2, fit.amse_xz_cm2,
                      f"{trimmed}degree {fit.degree}, {frame_note}")

    def _curve(self, inliers, prepared: "_Prepared", status) -> "_Model | str":
        """The chain by arc length between the grip points (cell.tracker.curve)."""
        p, counts = self.params, prepared.counts
        right, left = prepared.grips_cam
        if len(inliers) == 0 and (right is None or left is None):
            return "no cloud points and not both grip points"
        length = p.held_length_m
        tangents = prepared.tangents_cam
        chain = fit_chain(inliers, right, left, prepared.expected, p, length, self._down_cam, tangents)
        if length is None and self._seen_length_m is not None and chain.length_m < 0.95 * self._seen_length_m \
                and longest_unseen_m(chain.nodes_cam_m, inliers, p.voxel_size_m) > 2 * p.voxel_size_m:
            # no held length given: a stretch hidden now is bridged with the length last seen whole
            length = self._seen_length_m
            chain = fit_chain(inliers, right, left, chain.nodes_cam_m, p, length, self._down_cam, tangents)
        trimmed, start = "", chain.start
        if prepared.trim and status == TRACKED:
            near = in_tube(inliers, chain.nodes_cam_m, p.gate_radius_m)
            if p.min_cloud_points <= near.sum() < len(inliers):
                counts["fit_pts"] = int(near.sum()) + counts["gripper_pts"]
                trimmed = f"{int(near.sum())} of them within {p.gate_radius_m * 1e3:g} mm of a first fit: refitted, "
                chain = fit_chain(inliers[near], right, left, chain.nodes_cam_m, p, length, self._down_cam, tangents)
        if prepared.ungated is not None and status == TRACKED:
            fresh = fit_chain(prepared.ungated, right, left, None, p, length, self._down_cam, tangents)
            if _fresh_is_better(fresh, chain, prepared.ungated, inliers, length or chain.length_m,
                                2.0 * p.voxel_size_m):
                chain, start = fresh, f"{fresh.start} of the whole cloud (the tube kept too little of it)"
        held = "" if length is None else f" (held {length * 1e3:.0f} mm" + (")" if p.held_length_m else ", as last seen)")
        clamped = [name for name, t in zip(("right", "left"), tangents) if t is not None] if p.curve_clamp > 0 else []
        clamps = f", {' and '.join(clamped)} end along the gripper's direction" if clamped else ""
        return _Model(resample(chain.nodes_cam_m, p.samples), _NO_COEFFS, _NO_COEFFS, np.eye(4), float("nan"),
                      float("nan"), f"{trimmed}curve of {len(chain.nodes_cam_m)} nodes from the {start}, "
                                    f"{chain.steps} steps, {chain.length_m * 1e3:.0f} mm long{held}{clamps}")

    def _lost(self, frame, counts, watch, message) -> Shape:
        zeros = np.zeros(self.params.degree + 1)
        watch.lap("fit")
        return Shape(frame_index=frame.index, status=LOST, points_cam_m=np.zeros((0, 3)),
                     points_base_m=np.zeros((0, 3)), pixels=np.zeros((0, 2)), coeffs_y=zeros,
                     coeffs_z=zeros.copy(), fit_to_cam=np.eye(4), amse_xy_cm2=float("nan"),
                     amse_xz_cm2=float("nan"), counts=counts, latency_ms=watch.result(), message=message)


class _Stopwatch:
    """Milliseconds per stage; stages that did not run report 0."""

    def __init__(self, clock):
        self._clock = clock
        self._start = self._last = clock()
        self._laps = dict.fromkeys(STAGES, 0.0)

    def lap(self, stage: str) -> None:
        now = self._clock()
        self._laps[stage] += (now - self._last) * 1e3
        self._last = now

    def elapsed_ms(self) -> float:
        return (self._clock() - self._start) * 1e3

    def result(self) -> dict:
        out = dict(self._laps)
        out["total"] = (self._last - self._start) * 1e3
        return out


_NO_COEFFS = np.zeros(0)


@dataclass(frozen=True)
class _Model:
    """What a shape model gives: the samples (camera frame) and its own terms of the Shape."""

    points_cam_m: np.ndarray
    coeffs_y: np.ndarray
    coeffs_z: np.ndarray
    fit_to_cam: np.ndarray
    amse_xy_cm2: float
    amse_xz_cm2: float
    note: str


@dataclass
class _Prepared:
    """One frame up to the fit; `shape` is set when the frame ends there (lost)."""

    counts: dict
    watch: _Stopwatch
    grips_cam: list
    inliers: np.ndarray
    notes: str
    crop: MaskCrop
    shape: Shape | None
    trim: bool = False  # refit on the cloud points near a first fit (the tube gate without a last shape)
    expected: np.ndarray | None = None  # the last shape moved with the grippers, camera frame
    ungated: np.ndarray | None = None  # the inliers without the tube gate, where it left much out (curve)
    tube: tuple[np.ndarray, float] | None = None  # the gate's expected curve (camera, m) and radius (m)
    tangents_cam: tuple = (None, None)  # the DLO's directions at the grip points, where the reply gives them


@dataclass(frozen=True)
class Kept:
    """What the stages kept of one frame: the contour mask, the cleaned cloud (camera frame, m:
    the inliers after the tube gate and the outlier removal, moved to the axis when the
    parameters ask), the gate's tube (its expected curve, camera frame, m, and radius m; None
    and 0 when the gate did not run)."""

    mask: MaskCrop
    cloud_cam_m: np.ndarray
    tube_cam_m: np.ndarray | None
    tube_radius_m: float


def reference_masks(pairs: Iterable[tuple[Frame, GripperReply]], params: TrackerParams,
                    calibration: Calibration) -> ReferenceMasks:
    """The contour masks of an occlusion-free reference run, (frame, reply) pairs in their
    order, segmented with this tracker's own segmentation; a long reference log streams
    through without holding its frames in memory (only the mask crops are kept)."""
    tracker = Tracker(params, calibration)
    entries = []
    for frame, reply in pairs:
        _, crop = tracker.track_with_mask(frame, reply)
        entries.append((reply.right_base_m, reply.left_base_m, crop, reply.t_monotonic_s))
    return ReferenceMasks(entries)


def _gripper_positions(grippers: GripperReply):
    """(right, left) grip points in the base frame; None where the reply has no finite one."""
    return [_finite_vector(grippers, name) for name in ("right_base_m", "left_base_m")]


def _gripper_tangents_cam(grippers: GripperReply, base_to_cam: np.ndarray) -> tuple:
    """(right, left) DLO directions at the grip points in the camera frame (unit vectors); None
    where the reply gives none or one that is not a finite, non-zero 3-vector."""
    out = []
    for name in ("right_tangent_base", "left_tangent_base"):
        t = _finite_vector(grippers, name)
        norm = 0.0 if t is None else float(np.linalg.norm(t))
        out.append(base_to_cam[:3, :3] @ (t / norm) if norm > 1e-9 else None)
    return tuple(out)


def _finite_vector(grippers: GripperReply, name: str) -> np.ndarray | None:
    """The reply's field `name` as a (3,) float array; None where it is missing, not three
    numbers or not finite."""
    try:
        v = np.asarray(getattr(grippers, name, None), dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (3,) and np.isfinite(v).all() else None


def _fresh_is_better(fresh, warm, cloud_cam_m, tube_cam_m, length_m: float, cap_m: float) -> bool:
    """Whether a fresh chain through the whole cloud replaces the warm one (the tube kept too
    little of the cloud). A fresh chain longer than the DLO went round something of its colour
    (a box on it); one that explains the tube's points worse than the warm chain left the DLO
    for something of its colour beside it (a box above it: the DLO itself is in the tube)."""
    if fresh.length_m > FRESH_LENGTH_RATIO * length_m:
        return False
    if misfit_m2(cloud_cam_m, fresh.nodes_cam_m, cap_m) >= FRESH_CLOUD_RATIO * misfit_m2(cloud_cam_m, warm.nodes_cam_m,
                                                                                         cap_m):
        return False
    return misfit_m2(tube_cam_m, fresh.nodes_cam_m, cap_m) <= FRESH_TUBE_RATIO * misfit_m2(tube_cam_m, warm.nodes_cam_m,
                                                                                           cap_m)


def _checked_color(frame: Frame) -> np.ndarray:
    color = frame.color_bgr
    intr = frame.color_intrinsics
    if not isinstance(color, np.ndarray) or color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] != 3:
        raise TrackerError(f"color_bgr must be an HxWx3 uint8 array, got "
                           f"{getattr(color, 'dtype', type(color))} {getattr(color, 'shape', '')}")
    if color.shape[:2] != (intr.height, intr.width):
        raise TrackerError(f"color_bgr is {color.shape[1]}x{color.shape[0]} but its intrinsics say "
                           f"{intr.width}x{intr.height}")
    return np.ascontiguousarray(color)
