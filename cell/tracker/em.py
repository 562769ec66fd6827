"""The EM steps of the curve model's registration (`cell.tracker.curve.register`), compiled.

Each step is a (points x nodes) Gaussian and two 40 x 40 solves: a few tens of thousands of
floating-point operations. Written with NumPy it is some forty array calls a step, and their
dispatch cost more than the arithmetic (1.1 ms of a frame's 1.8 ms fit at p50, 848x480). Here
the same arithmetic runs as compiled loops (Numba, `cache=True`: compiled once per machine,
then loaded from the cache next to this file or the user's cache directory).

The M-step's matrix is pentadiagonal (bending couples a node with the two on each side,
length and the clamps with one), so it is solved by a banded Cholesky factorisation in
O(K), where LAPACK's dense one (dposv) did O(K^3). Rounding differs from the NumPy steps in
the last bits (sums in another order); a matrix that is not positive definite (no grip point
and no point assigned) falls back to Gaussian elimination with partial pivoting.
No fast-math: the same frame gives the same bits on every run, which replay checks. NumPy's
error model: a division by zero gives inf or NaN (the pipeline then reports the fit as not
finite) where Python's would raise.
"""

from __future__ import annotations

import numba
import numpy as np

#: exponents below this weigh nothing beside the outlier term (and exp() of them would be
#: slow: subnormal results); most of a frame's point-node pairs are that far apart
_MIN_EXPONENT = -40.0
_MIN_WEIGHT = float(np.exp(_MIN_EXPONENT))


@numba.njit(cache=True, error_model="numpy")
def em_steps(x, y, fixed, target, sigma2, floor2, outlier, stretch, length_m, rest_gain_max, depth_weight,
             steps, tol_m):
    """The EM steps of `cell.tracker.curve.register` from the chain `y` (K, 3), camera frame.

    x: the points (M, 3) with their depth already weighted by sqrt(depth_weight); fixed (K, K)
    and target (K, 3): the M-step's terms that do not depend on the points (bending, length's
    matrix, grips, clamps, gravity); sigma2: the start's width (m^2); outlier: the uniform
    term's density; length_m: the held length, NaN for the chain's own. Returns the nodes and
    the steps taken."""
    m, k = x.shape[0], y.shape[0]
    wz = np.sqrt(depth_weight)
    y = y.copy()
    d2m = np.empty((m, k))
    _squared_distances(x, y, wz, d2m)
    p = np.empty((m, k))
    links = np.empty((k - 1, 3))
    norms = np.empty(k - 1)
    rest_gain = 1.0
    taken = 0
    for step in range(1, steps + 1):
        taken = step
        # E-step: each point's share of every node, and what every node gathers
        uniform = outlier * sigma2 ** 1.5
        scale = -0.5 / sigma2
        p1 = np.zeros(k)
        px = np.zeros((k, 3))
        for i in range(m):
            total = uniform
            for j in range(k):
                exponent = d2m[i, j] * scale
                g = np.exp(exponent) if exponent > _MIN_EXPONENT else _MIN_WEIGHT
                p[i, j] = g
                total += g
            for j in range(k):
                share = p[i, j] / total
                p[i, j] = share
                p1[j] += share
                px[j, 0] += share * x[i, 0]
                px[j, 1] += share * x[i, 1]
                px[j, 2] += share * x[i, 2]
        # M-step: the links' rest length, their pull, then one solve for x, y and one for z
        chain_m = 0.0
        for j in range(k - 1):
            for d in range(3):
                links[j, d] = y[j + 1, d] - y[j, d]
            norms[j] = np.sqrt(links[j, 0] ** 2 + links[j, 1] ** 2 + links[j, 2] ** 2)
            chain_m += norms[j]
        if np.isnan(length_m):
            link_m = chain_m / (k - 1)
        else:
            rest_gain = min(max(rest_gain * length_m / max(chain_m, 1e-9), 1.0), rest_gain_max)
            link_m = length_m / (k - 1) * rest_gain
        rhs = np.empty((k, 3))
        for j in range(k):
            rhs[j, 0] = target[j, 0] + px[j, 0] / sigma2
            rhs[j, 1] = target[j, 1] + px[j, 1] / sigma2
            rhs[j, 2] = target[j, 2] + px[j, 2] * wz / sigma2
        for j in range(k - 1):
            along = stretch * link_m / max(norms[j], 1e-12)
            for d in range(3):
                pull = along * links[j, d]  # each link pulls its two nodes apart
                rhs[j, d] -= pull
                rhs[j + 1, d] += pull
        new = np.empty((k, 3))
        a = np.empty((k, k))
        for first, last, weight in ((0, 2, 1.0), (2, 3, depth_weight)):
            a[:, :] = fixed
            for j in range(k):
                a[j, j] += p1[j] * weight / sigma2
            new[:, first:last] = _solve_spd(a, rhs[:, first:last].copy())
        moved = np.max(np.abs(new - y))
        y = new
        _squared_distances(x, y, wz, d2m)
        # the M-step's own width (CPD's update) at the new nodes, never wider than before, above the floor
        n_p = np.sum(p1)
        if n_p > 1e-12:
            sigma2 = max(min(np.sum(p * d2m) / (3.0 * n_p), sigma2), floor2)
        if moved < tol_m and step > 2:
            break
    return y, taken


@numba.njit(cache=True, error_model="numpy")
def _squared_distances(x, y, wz, out):
    """|x_m - W y_k|^2 into `out` (M, K), W = diag(1, 1, wz)."""
    for i in range(x.shape[0]):
        for j in range(y.shape[0]):
            dx = x[i, 0] - y[j, 0]
            dy = x[i, 1] - y[j, 1]
            dz = x[i, 2] - y[j, 2] * wz
            out[i, j] = dx * dx + dy * dy + dz * dz


@numba.njit(cache=True, error_model="numpy")
def _solve_spd(a, b):
    """a^-1 b for a symmetric `a` whose entries beyond two off the diagonal are 0: banded
    Cholesky, or Gaussian elimination where `a` is not positive definite."""
    k = a.shape[0]
    diag, sub1, sub2 = np.zeros(k), np.zeros(k), np.zeros(k)  # L[i, i], L[i, i-1], L[i, i-2]
    for i in range(k):
        if i >= 2:
            sub2[i] = a[i, i - 2] / diag[i - 2]
        if i >= 1:
            sub1[i] = (a[i, i - 1] - (sub2[i] * sub1[i - 1] if i >= 2 else 0.0)) / diag[i - 1]
        pivot = a[i, i] - sub1[i] * sub1[i] - sub2[i] * sub2[i]
        if not pivot > 0.0:
            return _solve_general(a, b)
        diag[i] = np.sqrt(pivot)
    out = np.empty_like(b)
    z = np.empty(k)
    for c in range(b.shape[1]):
        for i in range(k):  # L z = b
            s = b[i, c]
            if i >= 1:
                s -= sub1[i] * z[i - 1]
            if i >= 2:
                s -= sub2[i] * z[i - 2]
            z[i] = s / diag[i]
        for i in range(k - 1, -1, -1):  # L' out = z
            s = z[i]
            if i + 1 < k:
                s -= sub1[i + 1] * out[i + 1, c]
            if i + 2 < k:
                s -= sub2[i + 2] * out[i + 2, c]
            out[i, c] = s / diag[i]
    return out


@numba.njit(cache=True, error_model="numpy")
def _solve_general(a, b):
    """a^-1 b by Gaussian elimination with partial pivoting (NaN where `a` is singular)."""
    a, b = a.copy(), b.copy()
    k, n = a.shape[0], b.shape[1]
    for col in range(k):
        best = col
        for r in range(col + 1, k):
            if abs(a[r, col]) > abs(a[best, col]):
                best = r
        if best != col:
            for c in range(k):
                a[col, c], a[best, c] = a[best, c], a[col, c]
            for c in range(n):
                b[col, c], b[best, c] = b[best, c], b[col, c]
        for r in range(col + 1, k):
            f = a[r, col] / a[col, col]
            for c in range(col, k):
                a[r, c] -= f * a[col, c]
            for c in range(n):
                b[r, c] -= f * b[col, c]
    out = np.empty_like(b)
    for c in range(n):
        for i in range(k - 1, -1, -1):
            s = b[i, c]
            for j in range(i + 1, k):
                s -= a[i, j] * out[j, c]
            out[i, c] = s / a[i, i]
    return out
