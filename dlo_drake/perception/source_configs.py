"""The scenario's shape sources (`shape_source: !GroundTruth {}` or `!Camera {...}`): where the
controller's DLO points come from. Built by dlo_drake.diagram.shape_sources."""

import dataclasses
import math

from dlo_drake.perception.camera import TopCamera
from dlo_drake.perception.frame_faults import FrameFaults, frame_faults_problem
from dlo_drake.perception.vfp_config import VfpConfig, VfpConfigError


@dataclasses.dataclass
class GroundTruth:
    """`shape_source: !GroundTruth {}`: the controller reads the plant's true DLO points; with
    `latency` or `noise`, as a sensor with that delay and error would report them
    (dlo_drake.perception.late_points: a camera's latency and VFP error rehearsed on a
    simulated plant)."""

    latency: float = 0.0  # s: the points the loop reads are this old.
    noise: float = 0.0  # m: Gaussian error of each coordinate (standard deviation).
    seed: int = 0  # The noise's seed.

    def problem(self, field: str) -> str | None:
        """The first field that is not a finite number >= 0 (an integer seed), or None."""
        for name in ("latency", "noise"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{field}.{name}: expected a finite number >= 0, got {value!r}"
            if not (math.isfinite(value) and value >= 0):
                return f"{field}.{name}: expected a finite number >= 0, got {value!r}"
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            return f"{field}.seed: expected an integer >= 0, got {self.seed!r}"
        return None

    @property
    def ideal(self) -> bool:
        """Whether the loop reads the true points as they are (no latency, no noise)."""
        return self.latency == 0 and self.noise == 0


@dataclasses.dataclass
class Camera(TopCamera):
    """`shape_source: !Camera {...}`: the controller reads the DLO points found by the VFP in a
    rendered frame of this camera (dlo_drake.perception). With the mass-spring plant the scene is
    the table, the cable and a red marker disk under gripper 1; with the simulated arms it is the
    whole station (arms, tools, gantry), so the camera must see the cable past the arms: a
    tilted camera in front of the table (see diagrams/iiwa_camera.yaml)."""

    # Faults injected into the rendered frames before the VFP (reliability studies).
    faults: FrameFaults = dataclasses.field(default_factory=FrameFaults)
    # The VFP's settings (dlo_drake.perception.vfp_config.VfpConfig; a VFP.yaml's fields).
    # Default: the grey "background" segmentation, which the rendered scenes (a dark cable on
    # a grey table, light arms and tools beside it) are drawn for; real frames: `table`.
    vfp: VfpConfig = dataclasses.field(
        default_factory=lambda: VfpConfig(threshold_method="background")
    )

    def problem(self, field: str) -> str | None:
        """The camera's problem (TopCamera.problem), else its faults', else its VFP's."""
        problem = super().problem(field) or frame_faults_problem(self.faults, f"{field}.faults")
        if problem:
            return problem
        try:
            self.vfp.validate()
        except VfpConfigError as error:
            return f"{field}.vfp: {error}"
        return None
