"""The discretised rod of `rod.py`: energy, gradient, constraints and Hessian.

N equal edges of length l; nodes 0, 1, N-1, N are held by the clamps, nodes
2..N-2 are free. Constraint j keeps edge j (node j -> j + 1, j = 1..N-2) at
length l: c_j = |x_(j+1) - x_j|^2 - l^2. Base frame, SI units.
"""

from __future__ import annotations

import numpy as np

from cell.dlos import Dlo
from cell.sim.material import torsional_stiffness_nm2
from cell.sim.twist import twist_angle_rad, twist_gradient


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


class RodProblem:
    """Constant parts of one rod discretisation between two clamp poses."""

    def __init__(self, n_edges: int, length_m: float, dlo: Dlo, right: np.ndarray, left: np.ndarray,
                 twist_guess_rad: float = 0.0):
        self.n = n_edges
        self.l = length_m / n_edges
        self.kb = dlo.bending_stiffness_nm2 / self.l ** 3
        self.kt = torsional_stiffness_nm2(dlo) / length_m
        self.node_weight_n = dlo.weight_n_m * self.l
        self.normals = (unit(right[:3, 2]), unit(left[:3, 2]))
        self.twist_guess = twist_guess_rad  # unwraps the twist towards the previous frame's
        self._twist_cache = None  # (nodes, twist) of the last evaluation
        n = n_edges
        second = np.zeros((n - 1, n + 1))
        rows = np.arange(n - 1)
        second[rows, rows], second[rows, rows + 1], second[rows, rows + 2] = 1.0, -2.0, 1.0
        q = second.T @ second  # bending Hessian per coordinate, all nodes
        self.free = np.arange(2, n - 1)
        self.m = len(self.free)
        self.q_ff = q[np.ix_(self.free, self.free)]
        self.q_fx = q[self.free]  # rows of the free nodes, all columns
        self.edges = np.arange(1, n - 1)
        self.clamped = np.array([
            right[:3, 3], right[:3, 3] + self.l * unit(right[:3, 0]),
            left[:3, 3] - self.l * unit(left[:3, 0]), left[:3, 3]])

    @property
    def inner_length_m(self) -> float:
        """Arc length between the two clamped edges."""
        return self.l * (self.n - 2)

    def twist(self, nodes: np.ndarray) -> float:
        if self._twist_cache is not None and np.array_equal(self._twist_cache[0], nodes):
            return self._twist_cache[1]
        wrapped = twist_angle_rad(nodes, *self.normals)
        twist = self.twist_guess + float(np.angle(np.exp(1j * (wrapped - self.twist_guess))))
        self._twist_cache = (nodes.copy(), twist)
        return twist

    def energy(self, nodes: np.ndarray) -> float:
        """Bending + twist + gravity (z = 0 as reference), joules."""
        bend = 0.5 * self.kb * float(np.sum(np.square(np.diff(nodes, 2, axis=0))))
        return bend + 0.5 * self.kt * self.twist(nodes) ** 2 + self.node_weight_n * float(nodes[1:-1, 2].sum())

    def gradient(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Energy gradient on the free nodes (m, 3) and the twist's gradient there (for Gauss-Newton)."""
        twist_grad = twist_gradient(nodes)[self.free]
        grad = self.kb * (self.q_fx @ nodes)
        grad[:, 2] += self.node_weight_n
        return grad + self.kt * self.twist(nodes) * twist_grad, twist_grad

    def constraints(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(c_j, edge vectors e_j) of the constrained edges."""
        e = nodes[self.edges + 1] - nodes[self.edges]
        return np.einsum("ij,ij->i", e, e) - self.l ** 2, e

    def node_hessian(self, multipliers: np.ndarray) -> np.ndarray:
        """(m, m) Hessian of the Lagrangian per coordinate (it is this matrix times I3)."""
        j = self.edges
        diag = np.zeros(self.n + 1)
        np.add.at(diag, j, multipliers)
        np.add.at(diag, j + 1, multipliers)
        s = self.kb * self.q_ff + 2.0 * np.diag(diag[self.free])
        off = multipliers[1:-1]  # edges joining two free nodes: free k - 1 and k
        k = np.arange(1, self.m)
        s[k - 1, k] -= 2.0 * off
        s[k, k - 1] -= 2.0 * off
        return s

    def length_error_m(self, nodes: np.ndarray) -> float:
        return float(np.max(np.abs(np.linalg.norm(np.diff(nodes, axis=0), axis=1) - self.l)))
