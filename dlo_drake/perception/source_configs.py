"""The scenario's shape sources (`shape_source: !GroundTruth {}` or `!Camera {...}`): where the
controller's DLO points come from. Built by dlo_drake.diagram.shape_sources."""

import dataclasses

from dlo_drake.perception.camera import TopCamera
from dlo_drake.perception.frame_faults import FrameFaults, frame_faults_problem
from dlo_drake.perception.vfp_config import VfpConfig, VfpConfigError


@dataclasses.dataclass
class GroundTruth:
    """`shape_source: !GroundTruth {}`: the controller reads the plant's true DLO points."""

    def problem(self, field: str) -> str | None:
        """Nothing to check: no fields."""
        return None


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
