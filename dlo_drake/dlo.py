"""Physical parameters of a deformable linear object (docs/method.md, Plant and Parameters).

A DLO of length L and circular cross-section of diameter d, Young's modulus E, is represented by
N points spaced `segment_length = L / (N - 1)` apart. The mass-spring stiffnesses follow
Lv et al. (2017): `ks = E A / l_s` (N/m) and `kb = 3 E I / l_s` (N m / rad).
"""

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class DloParams:
    """A DLO's geometry and material.

    Args:
        length: L, the DLO's length in m.
        diameter: d, the cross-section diameter in m.
        youngs_modulus: E in Pa.
        num_points: N, the number of points that represent the DLO (at least 5, so that the two
            clamped pairs of points at the ends never coincide).
    """

    length: float
    diameter: float
    youngs_modulus: float
    num_points: int

    def __post_init__(self):
        for name in ("length", "diameter", "youngs_modulus"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"dlo.{name} must be a finite number > 0, got {value!r}")
        if isinstance(self.num_points, bool) or not isinstance(self.num_points, int):
            raise ValueError(f"dlo.num_points must be an integer, got {self.num_points!r}")
        if self.num_points < 5:
            raise ValueError(f"dlo.num_points must be at least 5, got {self.num_points}")

    @property
    def segment_length(self) -> float:
        """l_s = L / (N - 1), in m."""
        return self.length / (self.num_points - 1)

    @property
    def area(self) -> float:
        """Cross-section area A = pi d^2 / 4, in m^2."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def second_moment_of_area(self) -> float:
        """I = pi d^4 / 64, in m^4."""
        return math.pi * self.diameter**4 / 64.0

    @property
    def ks(self) -> float:
        """Linear (stretch) spring stiffness E A / l_s, in N/m."""
        return self.youngs_modulus * self.area / self.segment_length

    @property
    def kb(self) -> float:
        """Torsion (bending) spring stiffness 3 E I / l_s, in N m / rad."""
        return 3.0 * self.youngs_modulus * self.second_moment_of_area / self.segment_length

    def with_num_points(self, num_points: int) -> "DloParams":
        """The same DLO represented by another number of points."""
        return dataclasses.replace(self, num_points=num_points)


# Paper Table 5: the two simulated DLOs, at the paper's default N = 10.
DLO1 = DloParams(length=0.700, diameter=0.007, youngs_modulus=126e6, num_points=10)
DLO2 = DloParams(length=0.500, diameter=0.004, youngs_modulus=100e6, num_points=10)
# The hardware cable (L = 350 mm, d = 9 mm). The paper gives no modulus; 50 MPa is the order of
# a PVC-jacketed multi-core cable of that diameter (soft PVC jackets are 10-100 MPa, the copper
# strands add little bending stiffness because they slide). It only matters in simulation.
REAL = DloParams(length=0.350, diameter=0.009, youngs_modulus=50e6, num_points=10)

PRESETS = {"DLO1": DLO1, "DLO2": DLO2, "REAL": REAL}
