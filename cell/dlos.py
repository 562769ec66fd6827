"""The DLOs of the thesis (table 3.2) with their HSV thresholds (table 6.1).

`rigidity_pa` is the order of magnitude the thesis gives (Young's modulus, Pa,
table 3.2: low ~1e6 Pa, middle ~1e7 Pa, high > 1e7 Pa). A cable is a composite
(copper strands, insulation, braid) whose effective bending modulus is well above
its jacket's; `EFFECTIVE_MODULUS_SCALE` maps the catalogue value to the modulus of
a solid rod of the same diameter that bends like the cable. It is one number for
all DLOs, set so the simulated shapes show the height variations the thesis
measured (chapter 6): it keeps the catalogue's order of stiffness. The simulated
cell's rod model bends by `bending_stiffness_nm2`; the tracker's curve model bends
its chain by `bending_length_m`.
`color_bgr` is the base colour the synthetic camera renders the DLO with, chosen
inside the DLO's HSV band so that the thesis's thresholds segment it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY_M_S2 = 9.81
EFFECTIVE_MODULUS_SCALE = 12.0


@dataclass(frozen=True)
class Dlo:
    name: str
    what: str
    diameter_m: float
    length_m: float
    rigidity_pa: float
    hsv_lower: tuple[int, int, int]
    hsv_upper: tuple[int, int, int]
    color_bgr: tuple[int, int, int]
    translucent: bool = False
    reflective: bool = False
    linear_density_kg_m: float = 0.05

    @property
    def bending_stiffness_nm2(self) -> float:
        """EI (N m^2): effective modulus times the second moment of area of a solid round rod."""
        second_moment_m4 = math.pi * self.diameter_m ** 4 / 64.0
        return EFFECTIVE_MODULUS_SCALE * self.rigidity_pa * second_moment_m4

    @property
    def weight_n_m(self) -> float:
        """Weight per unit length (N/m)."""
        return self.linear_density_kg_m * GRAVITY_M_S2

    @property
    def bending_length_m(self) -> float:
        """(EI / w)^(1/3): spans much longer than this hang like a chain, shorter ones stay straight."""
        return (self.bending_stiffness_nm2 / self.weight_n_m) ** (1.0 / 3.0)


CATALOGUE: dict[str, Dlo] = {
    d.name: d
    for d in (
        Dlo("DLO1", "black branched SDLO", 0.012, 1.55, 1e6, (0, 0, 0), (179, 255, 53),
            (28, 26, 30), linear_density_kg_m=0.12),
        Dlo("DLO2", "black power cord", 0.007, 1.95, 1e7, (106, 0, 0), (179, 255, 135),
            (60, 38, 45), linear_density_kg_m=0.06),
        Dlo("DLO3", "white power cord", 0.008, 2.36, 1e7, (138, 14, 150), (179, 255, 255),
            (222, 205, 226), linear_density_kg_m=0.07),
        Dlo("DLO4", "compressed-air hose, translucent", 0.008, 0.78, 5e7, (138, 14, 125),
            (179, 255, 255), (205, 185, 212), translucent=True, linear_density_kg_m=0.04),
        Dlo("DLO5", "compressed-air hose, translucent", 0.006, 0.61, 5e7, (138, 0, 125),
            (179, 255, 255), (210, 196, 214), translucent=True, linear_density_kg_m=0.025),
        Dlo("DLO6", "compressed-air hose, translucent", 0.004, 0.85, 5e7, (138, 0, 125),
            (179, 255, 255), (212, 200, 215), translucent=True, linear_density_kg_m=0.012),
        Dlo("DLO7", "white Ethernet cable", 0.006, 1.53, 3e7, (138, 14, 125), (179, 255, 255),
            (214, 196, 222), linear_density_kg_m=0.035),
        Dlo("DLO8", "motorbike brake hose, metallic, reflective", 0.0075, 0.72, 2e8,
            (0, 16, 34), (20, 84, 255), (120, 140, 170), reflective=True,
            linear_density_kg_m=0.09),
    )
}
