"""Mechanical properties of a DLO for the rod model (SI units) beyond its bending
(`cell.dlos.Dlo.bending_stiffness_nm2`, `weight_n_m`, `bending_length_m`)."""

from __future__ import annotations

from cell.dlos import Dlo

#: GJ = EI / (1 + nu) for a solid round rod; cables' jackets are rubber-like.
POISSON_RATIO = 0.4


def torsional_stiffness_nm2(dlo: Dlo) -> float:
    """GJ (N m^2) of the same solid round rod."""
    return dlo.bending_stiffness_nm2 / (1.0 + POISSON_RATIO)
