"""The tracker's parameters: the job's `tracker:` section, declared once.

Each field carries its bounds, its default and its doc (`cell.schema.spec`); the job
loader reads the section straight into `TrackerParams`, and code that builds one gets
the same checks (`TrackerError` naming the field). Where the thesis (chapters 4 and 6)
and the project differ, the field's default comes from a named preset (`PRESETS`, the
one place that says which is which): `tracker: {preset: thesis}` in a job, or
`TrackerParams(preset="thesis")` in code, gives the thesis's set, and any field given
with it overrides it. Every other default is the thesis's.
"""

from __future__ import annotations

import math
import numbers
import typing
from dataclasses import dataclass, fields, replace

from cell.schema import bound_problem, spec

#: What `fit_frame` may name: the camera's x axis (the thesis) or the line joining the grippers.
FIT_FRAMES = ("camera", "grippers")
#: What the fitted curve follows: the visible surface the camera measures (the thesis) or the DLO's axis.
CENTRELINES = ("surface", "axis")
#: The depth band: the fixed thresholds (the thesis) or adapted per frame to the grippers and the last shape.
DEPTH_BANDS = ("fixed", "adaptive")
#: Gating of the cloud: none (the thesis) or a tube around the last shape, moved with the grippers.
GATES = ("none", "tube")
#: The shape model: y(x), z(x) polynomials (the thesis, 4.4) or a curve by arc length (cell.tracker.curve).
SHAPE_MODELS = ("polynomial", "curve")
#: Blobs of the DLO's colour touching it: kept in the mask (the thesis) or left out (cell.tracker.blobs).
BLOBS = ("keep", "remove")
#: A run of depth holes takes the value on its left (librealsense's mode 0, the thesis) or the farther of
#: its two ends where both lie within the band's far limit (cell.tracker.holes).
HOLE_FILLINGS = ("left", "farther")
#: The hole filling each shape model gets unless the job names one. The curve model weighs a point's
#: depth a tenth of its image position, so a hose's stray depths that the farther end brings into its
#: holes cost it little, while a hole beside a hand no longer takes the hand's depth (both translucent
#: hoses with a hand came within the scoreboard's bounds); the polynomials weigh depth fully and lost
#: 11 of their 88 runs within the bounds with it (docs/results.md)
HOLE_FILLING_BY_SHAPE_MODEL = {"curve": "farther", "polynomial": "left"}

#: The defaults that differ between the thesis and the project (docs/results.md says why
#: the project's are better); a field that is not named here has one default, the thesis's.
PRESETS = {
    "thesis": dict(fit_frame="camera", outlier_std_ratio=0.1, centreline="surface", gate="none",
                   shape_model="polynomial", blobs="keep"),
    "project": dict(fit_frame="grippers", outlier_std_ratio=2.0, centreline="axis", gate="tube",
                    shape_model="curve", blobs="remove"),
}


class TrackerError(ValueError):
    """Input the tracker cannot work with (bad parameters, malformed arrays).

    `problem` is (field, message) when a parameter is at fault: the job loader then
    points at that field's line."""

    component = "tracker"  # what the operator's fault sentence names

    def __init__(self, message: str, problem: tuple[str, str] | None = None):
        super().__init__(message)
        self.problem = problem


def _bad(name: str, message: str) -> TrackerError:
    return TrackerError(f"{name}: {message}", (name, message))

    component = "tracker"  # what the operator's fault sentence names


@dataclass(frozen=True)
class TrackerParams:
    """Every number the per-frame pipeline uses (the job's `tracker:` section).

    Both stateful options (an adaptive band, the tube gate) and the curve model make the
    Tracker remember its last tracked shape; frames must then be tracked in their order
    (a replay does that). docs/tracker.md describes each option beyond the thesis.
    """

    depth_band_m: tuple[float, float] = spec((0.40, 0.49), gt=0, le=10,
                                             doc="[near, far] distance from the camera (m) a DLO pixel must lie in (4.2.1)")
    hsv_lower: tuple[int, int, int] | None = spec(None, ge=0, le=255,
                                                  doc="OpenCV HSV (H 0..179) of cv2.inRange (4.2.2); default: the DLO's "
                                                      "table 6.1 value")
    hsv_upper: tuple[int, int, int] | None = spec(None, ge=0, le=255)
    closing_kernel_px: int = spec(10, ge=1, le=101, doc="side of the square kernel of the closing (4.2.2)")
    contour_perimeter_ratio: float = spec(0.2, gt=0, le=1,
                                          doc="keep contours at least this fraction of the longest perimeter (4.2.3)")
    voxel_size_m: float = spec(0.01, gt=0, le=0.1, doc="open3d voxel downsampling (4.3)")
    outlier_neighbours: int = spec(30, ge=1, le=1000, doc="statistical outlier removal (4.3)")
    outlier_std_ratio: float | None = spec(None, gt=0, le=10,
                                           doc="thesis 0.1 drops whole sparse stretches (docs/results.md); "
                                               "default: the preset's")
    degree: int = spec(4, ge=1, le=8, doc="polynomial degree (4.4.1)")
    lasso_alpha: float = spec(1e-7, ge=0, le=1, doc="L1 weight of the Lasso fit (4.4.1)")
    samples: int = spec(100, ge=2, le=10000, doc="points of the reported shape, right gripper to left (4.4.1)")
    fit_frame: str | None = spec(None, choices=FIT_FRAMES,
                                 doc="x axis of the polynomials: the camera's x (thesis) or the line joining the "
                                     "grippers (any camera pose); default: the preset's")
    min_cloud_points: int = spec(10, ge=0, le=10**7, doc="fewer cloud points and the frame is degraded (4.6.2)")
    centreline: str | None = spec(None, choices=CENTRELINES,
                                  doc="fit the visible surface (thesis) or the DLO's axis, pi/4 of a radius behind "
                                      "it along each ray, where the grip points are; default: the preset's")
    dlo_diameter_m: float | None = spec(None, gt=0, le=0.1, doc="for the axis centreline; default: the DLO's")
    depth_band: str = spec("fixed", choices=DEPTH_BANDS,
                           doc="depth_band_m always (thesis), or adapted to the grippers and the last shape, "
                               "widened by band_margin_m (thesis future work 7.1)")
    band_margin_m: float = spec(0.03, gt=0, le=1, doc="adaptive band: margin around the expected depths")
    gate: str | None = spec(None, choices=GATES,
                            doc="none (thesis), or keep only the voxel centres near the last shape moved with the "
                                "grippers (tube; without one, near a first fit); default: the preset's")
    gate_radius_m: float = spec(0.015, gt=0, le=1, doc="tube gate: radius around the expected shape")
    blobs: str | None = spec(None, choices=BLOBS,
                             doc="keep (thesis) or remove the parts of the contour mask wider than any stretch of "
                                 "the DLO (an object of its colour touching it); default: the preset's")
    hole_filling: str | None = spec(None, choices=HOLE_FILLINGS,
                                    doc="a run of depth holes takes the depth on its left (librealsense's mode 0, "
                                        "thesis) or the farther of its two ends within the band's far limit, so that "
                                        "a hole beside a hand takes the DLO's depth (docs/tracker.md); default: "
                                        "farther for the curve model, left for the polynomials")
    reference_log: str | None = spec(None, doc="log of an occlusion-free run of this job (thesis 4.6.1); read "
                                               "where the tracker is built, not per frame")
    preset: str = spec("project", choices=tuple(PRESETS), doc="where the defaults named in PRESETS come from")
    shape_model: str | None = spec(None, choices=SHAPE_MODELS,
                                   doc="polynomial y(x), z(x) (thesis 4.4) or a curve by arc length between the grip "
                                       "points (any shape); default: the preset's")
    held_length_m: float | None = spec(None, gt=0, le=5,
                                       doc="curve: the DLO's arc length between the grip points; default: the job's "
                                           "scene.held_length_m, else the DLO's length; unset: learnt while tracked")
    curve_nodes: int = spec(40, ge=8, le=400, doc="curve: nodes of the chain from one grip point to the other")
    curve_bending: float = spec(3.0, ge=0, le=1e6,
                                doc="curve: weight of the bending energy against the cloud (higher: smoother)")
    dlo_bending_length_m: float | None = spec(None, gt=0, le=100,
                                              doc="curve: the DLO's bending length (EI / weight per metre)^(1/3), "
                                                  "m; a DLO longer in it than curve.BENDING_REFERENCE_M bends its "
                                                  "chain stiffer, by the cube of the ratio; default: the DLO's")
    curve_stretch: float = spec(10.0, ge=0, le=1e6, doc="curve: weight holding each link at its share of the length")
    grip_sigma_m: float = spec(0.003, gt=0, le=0.1, doc="curve: uncertainty of a measured grip point (m, 1 sigma)")
    curve_clamp: float = spec(3.0, ge=0, le=1e6,
                              doc="curve: how firmly each end leaves its grip point along the DLO's direction there, "
                                  "where the gripper reply gives it (times curve_bending; 0: ignore the directions)")

    def __post_init__(self):
        defaults = PRESETS.get(self.preset)
        if defaults is None:
            raise _bad("preset", f"must be one of {', '.join(PRESETS)}, got {self.preset!r}")
        hints = typing.get_type_hints(type(self))
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in defaults:
                value = defaults[f.name]
            if value is not None:
                object.__setattr__(self, f.name, _coerced(f.name, value, hints[f.name], f.metadata))
        problem = self.validate()
        if problem:
            raise _bad(*problem)

    def validate(self) -> tuple[str, str] | None:
        """The checks that involve two fields (the loader points at the first's line)."""
        near, far = self.depth_band_m
        if near >= far:
            return "depth_band_m", f"near limit {near} m must be less than far limit {far} m"
        for name in ("hsv_lower", "hsv_upper"):
            hsv = getattr(self, name)
            if hsv is not None and hsv[0] > 179:
                return name, f"hue {hsv[0]} is outside OpenCV's range 0..179 ({hsv})"
        if (self.hsv_lower is None) != (self.hsv_upper is None):
            return "hsv_upper", "give both hsv_lower and hsv_upper, or neither"
        if self.hsv_lower is not None and any(lo > hi for lo, hi in zip(self.hsv_lower, self.hsv_upper)):
            return "hsv_upper", f"every upper value must be >= the lower one ({self.hsv_lower} .. {self.hsv_upper})"
        return None

    @property
    def hole_filling_used(self) -> str:
        """`hole_filling`, or where it is unset the shape model's (HOLE_FILLING_BY_SHAPE_MODEL): resolved
        here rather than when built, so that a copy with another shape model gets that model's."""
        return self.hole_filling or HOLE_FILLING_BY_SHAPE_MODEL[self.shape_model]

    @property
    def stateful(self) -> bool:
        """Whether a Tracker with these parameters remembers its last tracked shape."""
        return self.depth_band == "adaptive" or self.gate == "tube" or self.shape_model == "curve"

    def for_dlo(self, dlo, held_length_m: float | None = None) -> "TrackerParams":
        """These parameters with what they leave to the DLO filled in from `cell.dlos.Dlo`: its
        HSV band (table 6.1), its diameter, its bending length and, unless set, `held_length_m` (when given)."""
        hsv = (self.hsv_lower, self.hsv_upper) if self.hsv_lower is not None else (dlo.hsv_lower, dlo.hsv_upper)
        return replace(self, hsv_lower=hsv[0], hsv_upper=hsv[1], dlo_diameter_m=self.dlo_diameter_m or dlo.diameter_m,
                       dlo_bending_length_m=self.dlo_bending_length_m or dlo.bending_length_m,
                       held_length_m=self.held_length_m or held_length_m)

    def missing(self) -> list[str]:
        """The fields a tracker needs that are still unset (left to the DLO: `for_dlo`)."""
        return [name for name in ("hsv_lower", "hsv_upper", "dlo_diameter_m") if getattr(self, name) is None]

    def band_raw(self, depth_scale_m: float, band_m: tuple[float, float] | None = None) -> tuple[int, int]:
        """The band (`depth_band_m` unless `band_m` is given) in raw depth units: the
        integers d with near <= d * scale <= far.

        The thesis compares the raw image with limit / depth_scale (floats); for integer
        d that is d >= ceil(near / scale) and d <= floor(far / scale).
        """
        number = isinstance(depth_scale_m, numbers.Real) and not isinstance(depth_scale_m, bool)
        scale = float(depth_scale_m) if number else float("nan")
        if not (math.isfinite(scale) and scale > 0):
            raise TrackerError(f"depth_scale_m must be a positive number, got {depth_scale_m!r}")
        near, far = self.depth_band_m if band_m is None else band_m
        return max(1, math.ceil(near / scale)), math.floor(far / scale)

    def replace(self, **changes) -> "TrackerParams":
        """A copy with `changes`; the preset's defaults were resolved already, so a new
        `preset` changes only the name (build a new TrackerParams for another preset's set)."""
        return replace(self, **changes)


def _coerced(name: str, value, hint, meta):
    """`value` as the field's type (tuples of floats or ints, float, int, str), bounds checked."""
    options = [a for a in typing.get_args(hint) if a is not type(None)] if typing.get_origin(hint) is typing.Union \
        or type(hint).__name__ == "UnionType" else [hint]
    tp = options[0]
    if typing.get_origin(tp) is tuple:
        kinds = typing.get_args(tp)
        try:
            items = list(value)
        except TypeError:
            raise _bad(name, f"must be {len(kinds)} numbers, got {value!r}") from None
        if len(items) != len(kinds):
            raise _bad(name, f"must be {len(kinds)} numbers, got {value!r}")
        return tuple(_scalar(name, v, k, meta) for v, k in zip(items, kinds))
    return _scalar(name, value, tp, meta)


def _scalar(name, value, kind, meta):
    if kind is str:
        if not isinstance(value, str):
            raise _bad(name, f"must be a text, got {value!r}")
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _bad(name, f"must be a number, got {value!r}")
    elif not math.isfinite(float(value)):
        raise _bad(name, f"must be a finite number, got {value!r}")
    elif kind is int:
        if float(value) != int(value):
            raise _bad(name, f"must be an integer, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    problem = bound_problem(value, meta)
    if problem:
        raise _bad(name, problem)
    return value
