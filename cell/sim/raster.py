"""Rasterising the moving parts into one imager: tubes (DLO, capsules) and boxes.

Each primitive yields `Fragments`: the pixels it covers with the exact depth and
normal of its surface there. Tubes are drawn segment by segment as thick lines
(far segments first) into a segment-index image restricted to their bounding
box; each covered pixel's ray is then intersected with its segment's cylinder,
which gives the silhouette, depth and normal to sub-pixel accuracy. Boxes draw
their camera-facing faces as convex polygons and intersect rays with the face
planes. Sensor frame (the view's), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cell.sim.view import View

#: Points closer than this to the imager are not drawn (metres).
NEAR_M = 0.05
_SHIFT = 4  # sub-pixel bits of cv2's drawing coordinates
_SCALE = float(1 << _SHIFT)


@dataclass(frozen=True)
class Fragments:
    """Pixels covered by one primitive in one view.

    A tube gives each pixel its normal and arc length; a box gives each pixel its face
    (`face`, into `face_normals`), as its faces are flat: shading is then per face.
    """

    flat: np.ndarray  # (k,) int64 index into the view's flattened image
    z_m: np.ndarray  # (k,) depth along the optical axis
    normal: np.ndarray | None = None  # (k, 3) unit outward normal, sensor frame
    arc_m: np.ndarray | None = None  # (k,) arc length along a tube
    face: np.ndarray | None = None  # (k,) face index of a box's pixel
    face_normals: np.ndarray | None = None  # (6, 3)

    def __len__(self) -> int:
        return len(self.flat)

    def normals(self, pick: np.ndarray) -> np.ndarray:
        """Normals of the pixels selected by `pick` (a boolean mask)."""
        return self.normal[pick] if self.normal is not None else self.face_normals[self.face[pick]]


def _bbox(view: View, uv: np.ndarray, margin: np.ndarray):
    h, w = view.shape
    u0 = int(max(0, np.floor(np.min(uv[:, 0] - margin))))
    v0 = int(max(0, np.floor(np.min(uv[:, 1] - margin))))
    u1 = int(min(w, np.ceil(np.max(uv[:, 0] + margin)) + 1))
    v1 = int(min(h, np.ceil(np.max(uv[:, 1] + margin)) + 1))
    return (u0, v0, u1, v1) if u1 > u0 and v1 > v0 else None


def _to_image(local: np.ndarray, block_width: int, u0: int, v0: int, width: int) -> np.ndarray:
    """Flat indices in a block starting at (u0, v0) to flat indices in the whole image."""
    rows, cols = np.divmod(local, block_width)
    return (rows + v0) * width + (cols + u0)


def tube(view: View, points_base: np.ndarray, radius_m: float) -> Fragments | None:
    """The tube of `radius_m` around the polyline `points_base` (K, 3), as seen by `view`."""
    p = view.to_sensor(points_base)
    ok = (p[:-1, 2] > NEAR_M) & (p[1:, 2] > NEAR_M)
    if not ok.any():
        return None
    seg_len = np.linalg.norm(np.diff(p, axis=0), axis=1)
    arc_nodes = np.concatenate([[0.0], np.cumsum(seg_len)])
    z = np.maximum(p[:, 2], NEAR_M)
    uv = view.project(np.column_stack([p[:, :2], z]))
    r_px = view.focal_px() * radius_m / z
    idx = np.flatnonzero(ok)
    used = np.unique(np.concatenate([idx, idx + 1]))
    box = _bbox(view, uv[used], r_px[used] + 2)
    if box is None:
        return None
    u0, v0, u1, v1 = box
    canvas = np.zeros((v1 - v0, u1 - u0), np.uint16)
    ends = np.rint((uv - (u0, v0)) * _SCALE).astype(np.int64)
    thickness = np.ceil(2 * np.maximum(r_px[:-1], r_px[1:])).astype(int) + 2
    for i in idx[np.argsort(-(z[idx] + z[idx + 1]))]:  # far first: near segments overwrite
        cv2.line(canvas, tuple(ends[i]), tuple(ends[i + 1]), int(i + 1), int(thickness[i]), cv2.LINE_8, _SHIFT)
    local = np.flatnonzero(canvas)
    seg = canvas.ravel()[local].astype(np.int64) - 1
    flat = _to_image(local, canvas.shape[1], u0, v0, view.shape[1])
    ray = view.ray_table[flat]
    axes = _Axes(p, seg_len, radius_m)
    lam, mu = axes.hits(seg, ray)
    # A near segment's line may cover a pixel that only a neighbour's tube reaches: try those.
    for offset in (-1, 1):
        missed = np.flatnonzero(~np.isfinite(lam))
        if len(missed) == 0:
            break
        other = np.clip(seg[missed] + offset, 0, len(seg_len) - 1)
        lam_o, mu_o = axes.hits(other, ray[missed])
        better = np.isfinite(lam_o)
        lam[missed[better]], mu[missed[better]], seg[missed[better]] = lam_o[better], mu_o[better], other[better]
    hit = np.isfinite(lam)
    seg, lam, mu, ray = seg[hit], lam[hit], mu[hit], ray[hit]
    normal = (lam[:, None] * ray - axes.a[seg] - mu[:, None] * axes.d[seg]) / radius_m
    return Fragments(flat[hit], lam, normal=normal, arc_m=arc_nodes[seg] + np.clip(mu, 0.0, seg_len[seg]))


class _Axes:
    """Per-segment constants of a tube's ray-cylinder test (sensor frame)."""

    def __init__(self, p: np.ndarray, seg_len: np.ndarray, radius_m: float):
        # float32 like the ray table: millimetre-scale tubes at metres need far less than its precision.
        a = p[:-1]
        length = np.maximum(seg_len, 1e-12)
        d = (p[1:] - a) / length[:, None]
        ad = np.sum(a * d, axis=1)
        a_perp = a - ad[:, None] * d
        self.a, self.d, self.ad, self.a_perp = (x.astype(np.float32) for x in (a, d, ad, a_perp))
        self.length = length.astype(np.float32)
        self.aa = (np.sum(a_perp ** 2, axis=1) - radius_m ** 2).astype(np.float32)  # < 0: imager inside
        self.radius = np.float32(radius_m)

    def hits(self, seg: np.ndarray, ray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Depth (inf where missed) and axial position where each ray meets its segment's tube.

        Ray X = lam * ray on the cylinder |(X - a) - ((X - a).d) d| = r: with d a unit vector
        and a_perp the axis point nearest the imager, this is ww lam^2 - 2 b lam + aa = 0 with
        ww = |ray|^2 - (ray.d)^2 and b = ray.a_perp.
        """
        d = self.d[seg]
        rd = np.einsum("ij,ij->i", ray, d)
        ww = np.einsum("ij,ij->i", ray, ray) - rd * rd
        b = np.einsum("ij,ij->i", ray, self.a_perp[seg])
        aa = self.aa[seg]
        disc = b * b - ww * aa
        ok = (disc >= 0) & (ww > 1e-18) & (aa > 0)
        lam = np.full(len(seg), np.inf, dtype=np.float32)
        lam[ok] = (b[ok] - np.sqrt(disc[ok])) / ww[ok]
        # a missed ray's lam is inf, and inf * 0 (a ray along the axis) would warn: missed rays get mu of lam 0
        mu = np.where(ok, lam, 0) * rd - self.ad[seg]
        ok &= (mu >= -self.radius) & (mu <= self.length[seg] + self.radius) & (lam > NEAR_M)
        lam[~ok] = np.inf
        return lam, mu


#: Faces of a box: (outward local axis, sign) and the four corner sign patterns around it.
_FACES = []
for _axis in range(3):
    for _sign in (-1.0, 1.0):
        _a, _b = [k for k in range(3) if k != _axis]
        _corners = []
        for _sa, _sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            _c = [0.0, 0.0, 0.0]
            _c[_axis], _c[_a], _c[_b] = _sign, _sa, _sb
            _corners.append(_c)
        _FACES.append((_axis, _sign, np.array(_corners)))


def box(view: View, pose_base: np.ndarray, size_m) -> Fragments | None:
    """The box of `size_m` (x, y, z extents in its own frame) centred at `pose_base`.

    A convex box's camera-facing faces do not overlap in the image, so they share one
    face-index canvas.
    """
    to_sensor = view.base_to_sensor @ pose_base
    rotation, centre = to_sensor[:3, :3], to_sensor[:3, 3]
    half = 0.5 * np.asarray(size_m, dtype=np.float64)
    corners = np.array([centre + (pattern * half) @ rotation.T for _, _, pattern in _FACES])  # (6, 4, 3)
    if np.any(corners[:, :, 2] <= NEAR_M):
        return None
    normals = np.array([sign * rotation[:, axis] for axis, sign, _ in _FACES])
    offsets = np.einsum("ij,ij->i", normals, corners[:, 0])  # plane: normal . X = offset
    facing = np.flatnonzero(offsets < 0)  # the imager (origin) is on the outer side
    uv = view.project(corners[facing].reshape(-1, 3)).reshape(len(facing), 4, 2)
    bounds = _bbox(view, uv.reshape(-1, 2), np.zeros(len(facing) * 4))
    if bounds is None:
        return None
    u0, v0, u1, v1 = bounds
    canvas = np.zeros((v1 - v0, u1 - u0), np.uint8)
    for k, face in enumerate(facing):
        cv2.fillConvexPoly(canvas, np.rint((uv[k] - (u0, v0)) * _SCALE).astype(np.int32), int(face + 1),
                           cv2.LINE_8, _SHIFT)
    local = np.flatnonzero(canvas)
    if len(local) == 0:
        return None
    face = canvas.ravel()[local].astype(np.int64) - 1
    flat = _to_image(local, canvas.shape[1], u0, v0, view.shape[1])
    # Depth on each face plane: normal . (lam * ray) = offset, with the ray's z = 1.
    ray_dot = view.ray_table[flat] @ normals.astype(np.float32).T  # (k, 6), cheaper than gathering
    lam = (offsets.astype(np.float32)[face] / ray_dot[np.arange(len(face)), face])
    return Fragments(flat, lam, face=face, face_normals=normals)
