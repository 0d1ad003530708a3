"""Measures the planar gripper poses from the arms' clamp frames by forward kinematics."""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem


def planar_pose(X_WC: RigidTransform) -> np.ndarray:
    """(x, y, phi) of a clamp frame: its origin in the table plane and the heading of its x
    axis projected on it (m, rad)."""
    x_axis = X_WC.rotation().matrix()[:, 0]
    p = X_WC.translation()
    return np.array([p[0], p[1], np.arctan2(x_axis[1], x_axis[0])])


class ClampPoseSensor(LeafSystem):
    """Outputs [x1, y1, phi1, x2, y2, phi2] of two clamp frames from the plant's body poses.

    .. pydrake_system::

        name: ClampPoseSensor
        input_ports:
        - body_poses
        output_ports:
        - gripper_poses

    Args:
        plant: the (finalized) plant whose ``get_body_poses_output_port()`` feeds ``body_poses``.
        clamp_frames: the two clamp frames, gripper 1 first.
    """

    def __init__(self, plant: MultibodyPlant, clamp_frames: tuple[Frame, Frame]):
        super().__init__()
        self._bodies = [frame.body().index() for frame in clamp_frames]
        self._X_BC = [frame.GetFixedPoseInBodyFrame() for frame in clamp_frames]
        self._body_poses_port = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("gripper_poses", 6, self._calc)

    def _calc(self, context, output):
        X_WB = self._body_poses_port.Eval(context)
        output.SetFromVector(
            np.concatenate(
                [
                    planar_pose(X_WB[int(b)] @ X_BC)
                    for b, X_BC in zip(self._bodies, self._X_BC, strict=True)
                ]
            )
        )
