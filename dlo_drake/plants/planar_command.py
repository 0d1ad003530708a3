"""Integrates planar gripper velocity commands into desired clamp poses for the arms."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from dlo_drake.geometry import gripper_transform


class PlanarCommandIntegrator(LeafSystem):
    """Every ``period`` seconds, advances the desired planar gripper poses by the commanded
    velocity (``r_d += v dt``) and outputs the desired clamp poses in 3D.

    .. pydrake_system::

        name: PlanarCommandIntegrator
        input_ports:
        - gripper_velocity_command
        output_ports:
        - desired_gripper_poses
        - X_WC_desired_left
        - X_WC_desired_right

    Ports: ``gripper_velocity_command`` (6) m/s and rad/s; ``desired_gripper_poses`` (6) m and
    rad; ``X_WC_desired_*`` RigidTransform of each clamp frame in world.

    Args:
        initial_poses: (6,) the planar poses at start, m and rad.
        height: the clamp height, m.
        period: the integration period, s.
    """

    def __init__(self, initial_poses: np.ndarray, height: float, period: float):
        super().__init__()
        self._height = height
        self._period = period
        self._command_port = self.DeclareVectorInputPort("gripper_velocity_command", 6)
        self._poses_index = self.DeclareDiscreteState(np.asarray(initial_poses, dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._integrate)
        self.DeclareStateOutputPort("desired_gripper_poses", self._poses_index)
        for side, start in (("left", 0), ("right", 3)):
            self.DeclareAbstractOutputPort(
                f"X_WC_desired_{side}",
                lambda: AbstractValue.Make(RigidTransform()),
                lambda context, output, start=start: output.set_value(
                    gripper_transform(*self._poses(context)[start : start + 3], self._height)
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._poses_index)},
            )

    def set_poses(self, context, poses: np.ndarray) -> None:
        """Set the desired planar poses (6) in m and rad, e.g. to the measured ones at start."""
        context.SetDiscreteState(self._poses_index, np.asarray(poses, dtype=float))

    def _poses(self, context) -> np.ndarray:
        return context.get_discrete_state(self._poses_index).get_value()

    def _integrate(self, context, discrete_state):
        poses = self._poses(context) + self._period * self._command_port.Eval(context)
        discrete_state.get_mutable_vector(self._poses_index).SetFromVector(poses)
