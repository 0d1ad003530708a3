"""The scenario's shape sources (`shape_source: !GroundTruth {}` or `!Camera {...}`): where the
controller's DLO points come from. Built by dlo_drake.diagram.shape_sources."""

import dataclasses

from dlo_drake.perception.camera import TopCamera
from dlo_drake.perception.frame_faults import FrameFaults, frame_faults_problem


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

    def problem(self, field: str) -> str | None:
        """The camera's problem (TopCamera.problem), else its faults'."""
        return super().problem(field) or frame_faults_problem(self.faults, f"{field}.faults")
