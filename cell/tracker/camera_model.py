"""librealsense's projection maths, vectorised over arrays of pixels or points.

`deproject` and `project` are `rs2_deproject_pixel_to_point` and
`rs2_project_point_to_pixel` of librealsense's `rsutil.h`, for every distortion
model it names, computed in float32 with the C code's order of operations so
that they give librealsense's values bit for bit (for none, brown_conrady,
inverse_brown_conrady and modified_brown_conrady; ftheta and kannala_brandt4
call tan/atan, whose last bit may differ). `align_corner` is the mapping that
librealsense's `align` block (its SSE path, the one x86 builds run) applies to
the corners of each depth pixel, compiled (Numba: it runs for thousands of depth
pixels a frame, where NumPy's forty array operations cost more than their
arithmetic). Frames: the stream's optical frame, metres; pixels: (u, v) with
(0, 0) the centre of the top-left pixel.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cell.values import Extrinsics, Intrinsics

f32 = np.float32
_FLT_EPSILON = f32(np.finfo(np.float32).eps)
_ONE, _TWO = f32(1.0), f32(2.0)


def intrinsics_ok(intr: Intrinsics) -> bool:
    """Finite, positive focal lengths and a finite principal point and coefficients."""
    values = (intr.fx, intr.fy, intr.ppx, intr.ppy, *intr.coeffs)
    return all(math.isfinite(v) for v in values) and intr.fx > 0 and intr.fy > 0


def _coeffs(intr: Intrinsics) -> list:
    return [f32(c) for c in intr.coeffs]


def deproject(intr: Intrinsics, u: np.ndarray, v: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
    """rs2_deproject_pixel_to_point for arrays: (N,) pixels and depths (m) -> (N, 3) float32."""
    u, v, depth_m = (np.asarray(a, dtype=f32) for a in (u, v, depth_m))
    x = (u - f32(intr.ppx)) / f32(intr.fx)
    y = (v - f32(intr.ppy)) / f32(intr.fy)
    x, y = undistort(intr, x, y)
    return np.stack([depth_m * x, depth_m * y, depth_m], axis=-1)


def undistort(intr: Intrinsics, x: np.ndarray, y: np.ndarray):
    """The distortion step of rs2_deproject_pixel_to_point on normalised coordinates."""
    c = _coeffs(intr)
    model = intr.model
    if model in ("inverse_brown_conrady", "brown_conrady"):
        if not any(c):
            return x, y  # zero coefficients: every iteration returns its input unchanged
        x0, y0 = x, y
        for _ in range(10):
            r2 = x * x + y * y
            icdist = _ONE / (_ONE + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2)
            if model == "inverse_brown_conrady":
                xq, yq = x / icdist, y / icdist
            else:
                xq, yq = x, y
            delta_x = _TWO * c[2] * xq * yq + c[3] * (r2 + _TWO * xq * xq)
            delta_y = _TWO * c[3] * xq * yq + c[2] * (r2 + _TWO * yq * yq)
            x = (x0 - delta_x) * icdist
            y = (y0 - delta_y) * icdist
        return x, y
    if model == "kannala_brandt4":
        rd = np.maximum(np.sqrt(x * x + y * y), _FLT_EPSILON)
        theta, theta2 = rd.copy(), rd * rd
        active = np.ones(rd.shape, dtype=bool)
        for _ in range(4):
            f = theta * (_ONE + theta2 * (c[0] + theta2 * (c[1] + theta2 * (c[2] + theta2 * c[3])))) - rd
            active &= ~(np.abs(f) < _FLT_EPSILON)
            df = _ONE + theta2 * (f32(3) * c[0] + theta2 * (f32(5) * c[1] + theta2 * (
                f32(7) * c[2] + f32(9) * theta2 * c[3])))
            with np.errstate(divide="ignore", invalid="ignore"):
                theta = np.where(active, theta - f / df, theta)
            theta2 = theta * theta
        r = np.tan(theta.astype(np.float64)).astype(f32)
        return x * (r / rd), y * (r / rd)
    if model == "ftheta":
        rd = np.maximum(np.sqrt(x * x + y * y), _FLT_EPSILON)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (np.tan((c[0] * rd).astype(np.float64))
                 / math.atan(2.0 * math.tan(float(c[0] / _TWO)))).astype(f32)
        return x * (r / rd), y * (r / rd)
    # none, and modified_brown_conrady: librealsense cannot deproject a forward-distorted
    # image (an assert in debug builds) and leaves the coordinates as they are.
    return x, y


def project(intr: Intrinsics, points: np.ndarray) -> np.ndarray:
    """rs2_project_point_to_pixel for (N, 3) points -> (N, 2) float32 pixels."""
    p = np.asarray(points, dtype=f32).reshape(-1, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = p[:, 0] / p[:, 2]
        y = p[:, 1] / p[:, 2]
        x, y = distort(intr, x, y)
    return np.stack([x * f32(intr.fx) + f32(intr.ppx), y * f32(intr.fy) + f32(intr.ppy)], axis=-1)


def distort(intr: Intrinsics, x: np.ndarray, y: np.ndarray):
    """The distortion step of rs2_project_point_to_pixel on normalised coordinates."""
    c = _coeffs(intr)
    model = intr.model
    if model in ("modified_brown_conrady", "inverse_brown_conrady", "brown_conrady"):
        if not any(c):
            return x, y
        r2 = x * x + y * y
        f = _ONE + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2
        if model == "brown_conrady":
            xf, yf = x * f, y * f
            dx = xf + _TWO * c[2] * x * y + c[3] * (r2 + _TWO * x * x)
            dy = yf + _TWO * c[3] * x * y + c[2] * (r2 + _TWO * y * y)
        else:
            x, y = x * f, y * f
            dx = x + _TWO * c[2] * x * y + c[3] * (r2 + _TWO * x * x)
            dy = y + _TWO * c[3] * x * y + c[2] * (r2 + _TWO * y * y)
        return dx, dy
    if model == "ftheta":
        r = np.maximum(np.sqrt(x * x + y * y), _FLT_EPSILON)
        with np.errstate(divide="ignore", invalid="ignore"):
            rd = (float(_ONE / c[0]) * np.arctan((_TWO * r).astype(np.float64)
                                                 * math.tan(float(c[0] / _TWO)))).astype(f32)
        return x * (rd / r), y * (rd / r)
    if model == "kannala_brandt4":
        r = np.maximum(np.sqrt(x * x + y * y), _FLT_EPSILON)
        theta = np.arctan(r.astype(np.float64)).astype(f32)
        theta2 = theta * theta
        series = _ONE + theta2 * (c[0] + theta2 * (c[1] + theta2 * (c[2] + theta2 * c[3])))
        rd = theta * series
        return x * (rd / r), y * (rd / r)
    return x, y


def _fov_deg(intr: Intrinsics) -> tuple:
    """rs2_fov: horizontal and vertical field of view (degrees), float32."""
    half = f32(0.5)
    ppx, ppy, fx, fy = f32(intr.ppx), f32(intr.ppy), f32(intr.fx), f32(intr.fy)
    k = f32(57.2957795)
    h = (np.arctan2(ppx + half, fx) + np.arctan2(f32(intr.width) - (ppx + half), fx)) * k
    v = (np.arctan2(ppy + half, fy) + np.arctan2(f32(intr.height) - (ppy + half), fy)) * k
    return h, v


def align_uses_bottom_right(depth: Intrinsics, color: Intrinsics) -> bool:
    """Whether `align` spreads each depth pixel over the colour pixels between its two
    corners (colour denser than depth, or one of librealsense's special resolutions)
    or writes only the pixel its top-left corner lands on."""
    dh, dv = _fov_deg(depth)
    ch, cv = _fov_deg(color)
    special = ((depth.width, depth.height, color.width, color.height) in
               ((640, 240, 320, 180), (640, 480, 640, 360)))
    return bool(f32(depth.width) / dh < f32(color.width) / ch
                or f32(depth.height) / dv < f32(color.height) / cv or special)


#: where `align_model`'s constants lie in its array: depth ppx, ppy, fx, fy; depth coefficients;
#: the rotation (row by row); the translation (m); colour ppx, ppy, fx, fy; colour coefficients
_DK, _DC, _R, _T, _CK, _CC = 0, 4, 9, 18, 21, 25


def align_model(depth: Intrinsics, color: Intrinsics, depth_to_color: Extrinsics) -> tuple:
    """The constants of `align_corner`: one float32 array (librealsense holds them as float32;
    one array, since every array handed to a compiled call costs a reference count), whether the
    depth model is inverse_brown_conrady, whether the colour model is modified_brown_conrady."""
    k = np.concatenate([[depth.ppx, depth.ppy, depth.fx, depth.fy], _coeffs(depth),
                        np.asarray(depth_to_color.rotation, dtype=f32).reshape(9),
                        np.asarray(depth_to_color.translation_m, dtype=f32).reshape(3),
                        [color.ppx, color.ppy, color.fx, color.fy], _coeffs(color)]).astype(f32)
    return k, depth.model == "inverse_brown_conrady", color.model == "modified_brown_conrady"


#: a coordinate outside every image, for a corner that lands nowhere (behind the camera, NaN)
NOWHERE_PX = -(10**6)


@numba.njit(cache=True, error_model="numpy", inline="always")
def align_corner(x_px, y_px, z_m, offset, k, inverse, modified):
    """Colour pixel (integer u, v) that depth pixel corner (x + offset, y + offset) at depth
    z_m lands on, as librealsense's align computes it: float32, in its order of operations,
    truncated. `k`, `inverse`, `modified`: `align_model`'s; z_m and offset float32."""
    one, two, half = np.float32(1.0), np.float32(2.0), np.float32(0.5)
    x = (np.float32(x_px) + offset - k[_DK]) / k[_DK + 2]
    y = (np.float32(y_px) + offset - k[_DK + 1]) / k[_DK + 3]
    if inverse:
        c0, c1, c2, c3, c4 = k[_DC], k[_DC + 1], k[_DC + 2], k[_DC + 3], k[_DC + 4]
        r2 = x * x + y * y
        f = one + c0 * r2 + c1 * r2 * r2 + c4 * r2 * r2 * r2
        x, y = (x * f + two * c2 * x * y + c3 * (r2 + two * x * x),
                y * f + two * c3 * x * y + c2 * (r2 + two * y * y))
    px, py = z_m * x, z_m * y
    zc = k[_R + 6] * px + (k[_R + 7] * py + (k[_R + 8] * z_m + k[_T + 2]))
    xc = (k[_R] * px + (k[_R + 1] * py + (k[_R + 2] * z_m + k[_T]))) / zc
    yc = (k[_R + 3] * px + (k[_R + 4] * py + (k[_R + 5] * z_m + k[_T + 1]))) / zc
    if modified:
        c0, c1, c2, c3, c4 = k[_CC], k[_CC + 1], k[_CC + 2], k[_CC + 3], k[_CC + 4]
        r2 = xc * xc + yc * yc
        f = one + (c0 * r2 + (c1 * (r2 * r2) + c4 * (r2 * (r2 * r2))))
        xf, yf = xc * f, yc * f
        xc = xf + (two * (c2 * (xf * yf)) + c3 * (r2 + two * (xf * xf)))
        yc = yf + (two * (c3 * (xf * yf)) + c2 * (r2 + two * (yf * yf)))
    u = np.trunc(xc * k[_CK + 2] + k[_CK] + half)
    v = np.trunc(yc * k[_CK + 3] + k[_CK + 1] + half)
    if not (abs(u) <= 1e6 and abs(v) <= 1e6):  # NaN and infinity fail the comparison
        return NOWHERE_PX, NOWHERE_PX
    return int(u), int(v)
