"""Twist of a discrete rod between its two clamps (isotropic rod, uniform twist).

The right clamp's material normal is parallel-transported along the centreline
edges; the twist is the signed angle about the last edge's tangent from the
transported normal to the left clamp's normal. The transport is computed with a
reference frame (a fixed axis projected onto each edge) and the reference twist
of each vertex, so every step is vectorised. Its gradient with respect to the
node positions is the sum of the curvature binormals of the vertices next to each
edge (Bergou et al. 2010, "Discrete viscous threads", the reference-twist variation).
"""

from __future__ import annotations

import numpy as np


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (np.cross's axis handling costs more than the product)."""
    # the rod's calls pass equal shapes: np.broadcast_shapes costs as much as one of the products below
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle from a to b about axis (rows), all three (k, 3), a and b perpendicular to axis."""
    return np.arctan2(_dot_rows(cross_rows(a, b), axis), _dot_rows(a, b))


def _transport(vectors: np.ndarray, t_from: np.ndarray, t_to: np.ndarray) -> np.ndarray:
    """Parallel transport (the minimal rotation taking t_from to t_to) of each row of `vectors`."""
    axis = cross_rows(t_from, t_to)
    cos = _dot_rows(t_from, t_to)[:, None]
    # Rodrigues for the rotation taking t_from to t_to, written without the angle.
    return vectors * cos + cross_rows(axis, vectors) + axis * (_dot_rows(axis, vectors)[:, None] / (1.0 + cos))


def reference_axis(tangents: np.ndarray) -> np.ndarray:
    """The base axis farthest from parallel to every tangent, for the reference frame."""
    # |tangents . axis| for the three base axes is |tangents| column by column
    return np.eye(3)[int(np.argmin(np.max(np.abs(tangents), axis=0)))]


def twist_angle_rad(nodes: np.ndarray, right_normal: np.ndarray, left_normal: np.ndarray) -> float:
    """Twist (rad, in (-pi, pi]) the clamps impose on the rod with these centreline nodes."""
    edges = np.diff(nodes, axis=0)
    t = edges / np.linalg.norm(edges, axis=1, keepdims=True)
    a = reference_axis(t)
    ref = a - (t @ a)[:, None] * t
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    carried = _transport(ref[:-1], t[:-1], t[1:])
    reference_twist = _signed_angle(carried, ref[1:], t[1:]).sum()
    # both clamps in one call (a call's overhead is most of a row's cost): rows 0 (right) and -1 (left)
    start, end = _signed_angle(ref[[0, -1]], np.stack([right_normal, left_normal]), t[[0, -1]])
    return float(np.angle(np.exp(1j * (end - start - reference_twist))))


def twist_gradient(nodes: np.ndarray) -> np.ndarray:
    """d(twist)/d(node positions), (N + 1, 3), for equal-length edges."""
    edges = np.diff(nodes, axis=0)
    lengths = np.linalg.norm(edges, axis=1)
    t = edges / lengths[:, None]
    kb = 2.0 * cross_rows(t[:-1], t[1:]) / (1.0 + _dot_rows(t[:-1], t[1:]))[:, None]
    per_edge = np.zeros_like(edges)
    per_edge[:-1] += kb / (2.0 * lengths[:-1, None])
    per_edge[1:] += kb / (2.0 * lengths[1:, None])
    grad = np.zeros_like(nodes)
    grad[1:] -= per_edge
    grad[:-1] += per_edge
    return grad
