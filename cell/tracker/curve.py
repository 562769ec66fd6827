"""The curve model: any smooth curve from one grip point to the other (beyond the thesis).

The DLO is a chain of `curve_nodes` nodes by arc length, camera frame, from the right
grip point to the left one. It is not a function of any axis: a loop, a full-period S or
a U hanging below the grippers are all chains.

Start. With no last shape (a first frame, a lost track) the voxel centres and the grip
points are ordered along their Euclidean minimum spanning tree: the tree's path from the
right grip point to the left one follows the DLO and leaves side branches (the free end
past a gripper, a stray blob) off it, as TrackDLO's and CDCPD's initialisations do. With a
last shape, the chain starts from it moved with the grippers (`cell.tracker.prior`).

Registration. A few EM steps in the manner of CPD: the E-step softly assigns each cloud
point to the nodes (Gaussian of width sigma, a uniform share for outliers; the depth
weighs DEPTH_WEIGHT of the image coordinates); the M-step moves every node at once by
banded linear solves (one for x and y, one for z) that balance

    the assigned points   sum_mk P_mk |W (x_m - y_k)|^2 / sigma^2,  W = diag(1, 1, sqrt(DEPTH_WEIGHT))
    bending               b / s0^2 (v / l)^3 sum_k |y_k-1 - 2 y_k + y_k+1|^2,  b = curve_bending max(1, L / L_ref)^3
    length                curve_stretch / s0^2 * sum_k |(y_k+1 - y_k) - l t_k|^2
    the grip points       |y_0 - g_right|^2 / grip_sigma^2, |y_K-1 - g_left|^2 / grip_sigma^2
    the clamps (if known) curve_clamp x bending's weight x (|y_1 - y_0 - l0 t_right|^2 + |y_K-1 - y_K-2 - l0 t_left|^2)
    gravity (cold start)  - SAG_M / s0^2 sum_k y_k . down

where t_right, t_left are the DLO's directions at the grip points where the gripper reply
gives them (a gripper holds the DLO along its own axis: without them each end leaves its grip
point as straight as bending lets it, the natural end of a spline, while the DLO arches out
of the grip; with them the ghost node y_-1 = y_0 - l0 t_right of a clamped rod makes the
bending term hold the end's direction), l0 the links' share of the held length,
L the DLO's bending length (EI / w)^(1/3) and L_ref = BENDING_REFERENCE_M (a DLO stiffer against its
own weight bends less between the same grip points: its bending energy grows with EI / w, the
length cubed), l is the held length over the links (the rest length, grown by up to REST_GAIN_MAX
where bending holds the chain shorter), t_k the link's direction at the last step (the
length term made linear), v the voxel size and s0 the noise floor (a third of a voxel). sigma shrinks from
the start's misfit to that floor. Nodes no point is assigned to (a hand, an arm, a box of
the DLO's colour) follow bending and length alone: the gap is bridged. The cost is a
(points x nodes) Gaussian and two banded 40 x 40 solves per step, compiled (`cell.tracker.em`):
a few tens of microseconds a step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree, shortest_path

from cell.tracker.em import em_steps
from cell.tracker.prior import squared_distance_to_polyline

#: E-step: the weight of the uniform outlier component (CPD's w; 0.5 measured better than 0.1
#: on the scoreboard: the translucent hoses' stray depths)
OUTLIER_WEIGHT = 0.5
#: EM steps from a warm start and from the spanning tree; stop earlier when no node moves
#: more than STEP_TOL_M
WARM_STEPS, COLD_STEPS, STEP_TOL_M = 10, 30, 3e-4
#: gravity in a cold start: every node is pulled down (the base frame's -z) as far as this (m)
#: would move it against one point at the noise floor. Beside the cloud it is nothing; where
#: a stretch is unseen (a translucent hose's depth holes) the chain at its held length hangs
#: there as a DLO does, rather than bulge any way. A warm start keeps the last shape's
#: instead: an end under an arm, a stiff hose arched up under a hand do not hang
SAG_M = 1.5e-4
#: the weight of a point's depth (the camera frame's z) against its image coordinates (x, y),
#: in the E-step's distances and in the M-step's pull alike: a D435's depth is noisier than
#: where the pixel lies, and a translucent hose's stray depths (pass-through, hole edges) are
#: off along the ray. A tenth: 119 of the scoreboard's 140 bounded runs within the bounds,
#: 108 with 1; with 0.25 the translucent quadratic_dlo4's clean run reached 11.6 mm (0.1: 9.1)
DEPTH_WEIGHT = 0.1
#: the links' rest length may grow to this times their share of the held length. The bending
#: term pulls a curved chain shorter than its length term holds it (the 6 cm loop under a hand
#: came out 140 of its 150 mm, cutting across the hidden stretch); each step scales the rest
#: length by held / current, so that the chain settles at the held length. Beyond about 1.1
#: the unseen bottom of the loop sagged away from the camera instead (19 mm off)
REST_GAIN_MAX = 1.08
#: the stretch at each end whose direction the clamp term holds, in proportion to how much of it
#: no cloud point is near: a seen end follows its points (the reported direction carries the
#: grasp's few degrees of error; held where seen, it bent the loop's and the S's ends, 0.4 mm more
#: mean under a hand), a hidden one (an arm over it, the grippers' housings) the gripper's axis
CLAMP_REACH_M = 0.02
#: the bending length (m) up to which `curve_bending` alone weighs the chain's bending: the white
#: Ethernet cable's (DLO7, 0.405 m), the 6 cm loop on which it was tuned (stiffer bent the loop
#: less: 8.8 to 11.1 mm max). The hoses and the brake hose (DLO4, 5, 8: 0.54 to 0.75 m) bridged a
#: hand or the gap at a grip as the Ethernet cable would, sagging 9 to 14 mm below their arch
BENDING_REFERENCE_M = 0.41


@dataclass(frozen=True)
class CurveFit:
    nodes_cam_m: np.ndarray  # (K, 3) right grip point first
    length_m: float  # arc length of the chain
    start: str  # "last shape" or "spanning tree"
    steps: int  # EM steps taken
    explained: float  # fraction of the cloud points within two voxels of a node


def order_by_tree(points_cam_m: np.ndarray, right_cam_m, left_cam_m) -> np.ndarray:
    """The voxel centres on their spanning tree's path between the ones nearest the two grip
    points, right first, with the grip points at its ends (a missing grip point: the tree's
    far end). The grip points are not in the tree: a hidden stretch wider than their
    distance must not join them directly."""
    points = np.asarray(points_cam_m, float).reshape(-1, 3)
    grips = [None if g is None else np.asarray(g, float).reshape(3) for g in (right_cam_m, left_cam_m)]
    if len(points) < 2:
        return np.vstack([g for g in grips[:1] if g is not None] + [points] + [g for g in grips[1:] if g is not None])
    dist = np.sqrt(squared_distances(points, points)) + 1e-9  # 0 means "no edge" to csgraph
    np.fill_diagonal(dist, 0.0)
    tree = minimum_spanning_tree(dist)
    ends = [None if g is None else int(np.argmin(squared_distances(g[None], points)[0])) for g in grips]
    if ends[0] is None:
        ends[0] = _farthest(tree, ends[1] if ends[1] is not None else 0)
    if ends[1] is None:
        ends[1] = _farthest(tree, ends[0])
    _, parent = breadth_first_order(tree, ends[0], directed=False, return_predecessors=True)
    path = [ends[1]]
    while path[-1] != ends[0] and parent[path[-1]] >= 0:
        path.append(int(parent[path[-1]]))
    return np.vstack([g for g in grips[:1] if g is not None] + [points[path[::-1]]]
                     + [g for g in grips[1:] if g is not None])


def _farthest(tree, start: int) -> int:
    """The node of the tree farthest from `start` along it."""
    along = shortest_path(tree, directed=False, indices=start)
    return int(np.argmax(np.where(np.isfinite(along), along, -1.0)))


def resample(polyline_m: np.ndarray, n: int) -> np.ndarray:
    """`n` points evenly spaced by arc length along a polyline (its ends included)."""
    polyline_m = np.asarray(polyline_m, float)
    if len(polyline_m) == 1:
        return np.repeat(polyline_m, n, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline_m, axis=0), axis=1))])
    s = np.linspace(0.0, arc[-1], n)
    return np.stack([np.interp(s, arc, polyline_m[:, k]) for k in range(3)], axis=1)


def arc_length_m(polyline_m: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(polyline_m, axis=0), axis=1).sum()) if len(polyline_m) > 1 else 0.0


@functools.lru_cache(maxsize=8)
def _difference_squares(k: int) -> tuple[np.ndarray, np.ndarray]:
    """D1' D1 and D2' D2 of the (k - 1, k) and (k - 2, k) forward-difference matrices: the length
    and bending terms' matrices, the same every frame (read-only)."""
    d1, d2 = (np.diff(np.eye(k), n=order, axis=0) for order in (1, 2))
    squares = d1.T @ d1, d2.T @ d2
    for square in squares:
        square.flags.writeable = False
    return squares


def register(points_cam_m: np.ndarray, start_cam_m: np.ndarray, right_cam_m, left_cam_m, params,
             length_m: float | None, steps: int, down_cam=None, tangents_cam=(None, None)) -> tuple[np.ndarray, int]:
    """EM registration of the chain `start_cam_m` (K, 3) onto the points; returns the nodes
    and the steps taken. `length_m` None: the links keep the chain's own length. `down_cam`:
    gravity's direction in the camera frame (unit vector), if known. `tangents_cam`: the DLO's
    direction at the right and at the left grip point (unit vectors, right to left), each
    None where it is not known."""
    w = np.array([1.0, 1.0, np.sqrt(DEPTH_WEIGHT)])
    x = np.asarray(points_cam_m, float).reshape(-1, 3) * w
    y = np.asarray(start_cam_m, float).copy()
    k = len(y)
    floor2 = (params.voxel_size_m / 3.0) ** 2
    d1d1, d2d2 = _difference_squares(k)
    stretch = params.curve_stretch / floor2
    # second differences grow as the link squared for one curvature, and the cloud's pull on a
    # node as the link: (voxel / link)^3 keeps the smoothing one length in metres, whatever
    # the nodes' spacing
    link0_m = max((length_m if length_m is not None else arc_length_m(y)) / (k - 1), 1e-4)
    bending = bending_weight(params) / floor2 * (params.voxel_size_m / link0_m) ** 3
    fixed = bending * d2d2 + stretch * d1d1
    target = np.zeros((k, 3))
    grip_w = 1.0 / params.grip_sigma_m ** 2
    if down_cam is not None:
        target += (SAG_M / floor2) * np.asarray(down_cam, float)
    for index, grip in ((0, right_cam_m), (k - 1, left_cam_m)):
        if grip is not None:
            fixed[index, index] += grip_w
            target[index] += grip_w * np.asarray(grip, float)
    start_d2 = squared_distances(x, y * w)
    if params.curve_clamp > 0 and any(t is not None for t in tangents_cam):
        # only then: the replies of the RAPID link carry no directions, and a frame should not pay for them
        _add_clamps(fixed, target, tangents_cam, bending * params.curve_clamp, link0_m,
                    _unseen_ends(start_d2, params.voxel_size_m, link0_m))
    # CPD's outlier term for sigma^3, with the uniform density over the cloud's bounding box
    # (m^-3) where CPD, on data scaled to unit size, takes 1 / M: in metres 1 / M made a point
    # an outlier only beyond six sigma
    extent = np.maximum(np.ptp(x, axis=0), params.voxel_size_m) if len(x) else np.full(3, params.voxel_size_m)
    outlier = (2.0 * np.pi) ** 1.5 * OUTLIER_WEIGHT / (1.0 - OUTLIER_WEIGHT) * k / float(np.prod(extent))
    # the start's misfit, robust to the points it should ignore (a free end, a blob)
    sigma2 = max(median(start_d2.min(axis=1)) if len(x) else floor2, floor2)
    # the E- and M-steps (cell.tracker.em): the rest length grows by up to REST_GAIN_MAX where
    # bending holds the chain shorter than the held length; sigma follows CPD's update, never
    # wider than before (points it let in would widen it further: a free end, a blob)
    return em_steps(np.ascontiguousarray(x), y, fixed, target, sigma2, floor2, outlier, stretch,
                    float("nan") if length_m is None else float(length_m), REST_GAIN_MAX, DEPTH_WEIGHT, steps,
                    STEP_TOL_M)


def bending_weight(params) -> float:
    """`curve_bending`, times (dlo_bending_length_m / BENDING_REFERENCE_M)^3 where the DLO's bending
    length is the longer (unset: curve_bending alone)."""
    length_m = params.dlo_bending_length_m
    return params.curve_bending * max((length_m or 0.0) / BENDING_REFERENCE_M, 1.0) ** 3


def _unseen_ends(d2: np.ndarray, voxel_m: float, link_m: float) -> tuple[float, float]:
    """The share of the chain's first and last CLAMP_REACH_M without a cloud point within two voxels;
    `d2` (M, K): the squared distances from the points to the nodes."""
    m, k = d2.shape
    n = int(min(max(np.ceil(CLAMP_REACH_M / max(link_m, 1e-6)), 1), k))
    if m == 0:
        return 1.0, 1.0
    near = d2.min(axis=0) <= (2.0 * voxel_m) ** 2
    return 1.0 - float(near[:n].mean()), 1.0 - float(near[k - n:].mean())


def _add_clamps(fixed: np.ndarray, target: np.ndarray, tangents_cam, weight: float, link_m: float,
                unseen=(1.0, 1.0)) -> None:
    """weight |y_j - y_i - link t|^2 for each end link (i, j) whose direction t is known (a chain has at
    least 8 nodes: `curve_nodes`)."""
    k = len(fixed)
    for (i, j), tangent, share in zip(((0, 1), (k - 2, k - 1)), tangents_cam, unseen):
        if tangent is None:
            continue
        weight_end = weight * share
        pull = (weight_end * link_m) * np.asarray(tangent, float)
        fixed[i, i] += weight_end
        fixed[j, j] += weight_end
        fixed[i, j] -= weight_end
        fixed[j, i] -= weight_end
        target[i] -= pull
        target[j] += pull


def median(values: np.ndarray) -> float:
    """float(np.median(values)) of a 1-D array without NaN, by one partition: np.median's
    checks and dispatch took four times as long on a frame's hundred values."""
    half = values.size // 2
    if values.size % 2:
        return float(np.partition(values, half)[half])
    part = np.partition(values, (half - 1, half))
    return float((part[half - 1] + part[half]) / 2)  # np.median's mean of the middle two


def squared_distances(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """|x_m - y_k|^2 (M, K) by one matrix product, in place."""
    d2 = x @ (-2.0 * y.T)
    d2 += np.einsum("md,md->m", x, x)[:, None]
    d2 += np.einsum("kd,kd->k", y, y)[None, :]
    return np.maximum(d2, 0.0, out=d2)


def explained_fraction(points_cam_m: np.ndarray, nodes_cam_m: np.ndarray, radius_m: float) -> float:
    """The fraction of the points within `radius_m` of a node of the chain."""
    if len(points_cam_m) == 0:
        return 0.0
    return float(np.mean(squared_distances(points_cam_m, nodes_cam_m).min(axis=1) <= radius_m * radius_m))


def fit_chain(points_cam_m: np.ndarray, right_cam_m, left_cam_m, expected_cam_m: np.ndarray | None, params,
              length_m: float | None, down_cam=None, tangents_cam=(None, None)) -> CurveFit:
    """The chain through the cloud from the right grip point to the left one: warm-started
    from `expected_cam_m` (the last shape moved with the grippers) when there is one, and
    from the spanning tree when there is none or the warm start explains the cloud poorly.
    `down_cam`: gravity's direction in the camera frame, if known: the cold start hangs
    its unseen stretches along it (`SAG_M`). `tangents_cam`: as for `register`."""
    k = params.curve_nodes
    radius = 2.0 * params.voxel_size_m
    if len(points_cam_m) == 0:
        # nothing seen: the last shape as the grippers moved it, or the straight line between them
        nodes = resample(expected_cam_m if expected_cam_m is not None else order_by_tree(points_cam_m, right_cam_m,
                                                                                          left_cam_m), k)
        return CurveFit(nodes, arc_length_m(nodes), "last shape" if expected_cam_m is not None else "grip points", 0,
                        0.0)
    tries = []
    if expected_cam_m is not None:
        nodes, steps = register(points_cam_m, resample(expected_cam_m, k), right_cam_m, left_cam_m, params, length_m,
                                WARM_STEPS, tangents_cam=tangents_cam)
        tries.append(CurveFit(nodes, arc_length_m(nodes), "last shape", steps,
                              explained_fraction(points_cam_m, nodes, radius)))
    if not tries or tries[0].explained < 0.5:
        path = order_by_tree(points_cam_m, right_cam_m, left_cam_m)
        if len(path) >= 2:
            start = resample(path, k)
            # only the points along the path: a side branch (a free end past a gripper, a blob)
            # would draw the chain's end along it, one captured point after the next
            near = squared_distances(points_cam_m, start).min(axis=1) <= radius * radius
            nodes, steps = register(points_cam_m[near], start, right_cam_m, left_cam_m, params, length_m,
                                    COLD_STEPS, down_cam, tangents_cam)
            tries.append(CurveFit(nodes, arc_length_m(nodes), "spanning tree", steps,
                                  explained_fraction(points_cam_m, nodes, radius)))
    return max(tries, key=lambda t: t.explained)


def misfit_m2(points_cam_m: np.ndarray, nodes_cam_m: np.ndarray, cap_m: float) -> float:
    """The mean squared distance (m^2) of the points to the chain's polyline, each capped at
    `cap_m` (a point of something else counts once, however far it is)."""
    return float(np.minimum(squared_distance_to_polyline(points_cam_m, nodes_cam_m), cap_m * cap_m).mean())


def longest_unseen_m(samples_cam_m: np.ndarray, points_cam_m: np.ndarray, radius_m: float) -> float:
    """The longest stretch of the curve (m of arc) with no cloud point within `radius_m`."""
    if len(samples_cam_m) < 2:
        return 0.0
    seg = np.linalg.norm(np.diff(samples_cam_m, axis=0), axis=1)
    if len(points_cam_m) == 0:
        return float(seg.sum())
    seen = squared_distances(samples_cam_m, np.asarray(points_cam_m, float)).min(axis=1) <= radius_m * radius_m
    hidden = ~(seen[:-1] & seen[1:])  # a link is seen when both its ends are
    total = np.cumsum(np.where(hidden, seg, 0.0))
    # the run ending at each link: the total since the last seen link
    runs = total - np.maximum.accumulate(np.where(hidden, 0.0, total))
    return float(runs.max())
