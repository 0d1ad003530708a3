"""Gripper slip: the DLO's end turned in a tool, as an offset of its clamp heading."""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Slip:
    """From `time` (s) on, the DLO end in tool `gripper` (1 or 2) is turned by `angle` (rad,
    counter-clockwise) from the tool's heading."""

    time: float
    gripper: int
    angle: float


def clamp_poses(gripper_poses: np.ndarray, slips: tuple[Slip, ...], time: float) -> np.ndarray:
    """The poses [x1, y1, phi1, x2, y2, phi2] (m, rad) at which the DLO is clamped at `time` (s):
    the grippers' poses with the headings of every slip that has happened added."""
    poses = np.array(gripper_poses, dtype=float)
    for slip in slips:
        if time >= slip.time:
            poses[3 * (slip.gripper - 1) + 2] += slip.angle
    return poses
