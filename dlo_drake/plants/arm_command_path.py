"""From planar gripper velocities to joint position commands for the two arms: the command
integrator and one differential IK per arm, as used by the simulated and the real arms."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import ConstantValueSource

from dlo_drake.plants.arm_rig import ArmModel, differential_ik
from dlo_drake.plants.planar_command import PlanarCommandIntegrator


class ArmCommandPath:
    """Adds `gripper_command` (PlanarCommandIntegrator) and `<arm>.differential_ik` to a builder.

    Args:
        builder: where to add the systems.
        arms: the two arms, gripper 1 first.
        initial_poses: (6,) the planar gripper poses at start, m and rad.
        initial_positions: each arm's joint positions at start, rad (the IK's nominal posture).
        height: the clamp height, m.
        period: the integration and IK period, s (the iiwa status period, 5 ms).
    """

    def __init__(
        self,
        builder: DiagramBuilder,
        arms: list[ArmModel],
        initial_poses: np.ndarray,
        initial_positions: list[np.ndarray],
        height: float,
        period: float,
    ):
        self.command = builder.AddNamedSystem(
            "gripper_command", PlanarCommandIntegrator(initial_poses, height, period)
        )
        hold = builder.AddNamedSystem(
            "ik_integrates_its_own_state", ConstantValueSource(AbstractValue.Make(False))
        )
        self.integrators = []
        for arm, side, q0 in zip(arms, ("left", "right"), initial_positions, strict=True):
            integrator = builder.AddNamedSystem(
                f"{arm.name}.differential_ik", differential_ik(arm, period, q0)
            )
            builder.Connect(hold.get_output_port(), integrator.GetInputPort("use_robot_state"))
            builder.Connect(
                self.command.GetOutputPort(f"X_WC_desired_{side}"),
                integrator.GetInputPort("X_AE_desired"),
            )
            self.integrators.append(integrator)

    @property
    def velocity_input(self) -> InputPort:
        """The planar gripper velocity command (6) in m/s and rad/s."""
        return self.command.GetInputPort("gripper_velocity_command")

    def joint_positions(self, arm_index: int) -> OutputPort:
        """The joint position command (7) of arm 0 or 1, rad."""
        return self.integrators[arm_index].get_output_port()

    def set_initial_state(
        self,
        diagram: Diagram,
        context: Context,
        positions: list[np.ndarray],
        poses: np.ndarray | None = None,
    ) -> None:
        """Start the integrators at `positions` (rad) and, if given, the desired planar poses at
        `poses` (m, rad), in `context` of `diagram` (the diagram holding these systems)."""
        for integrator, q in zip(self.integrators, positions, strict=True):
            integrator.SetPositions(diagram.GetMutableSubsystemContext(integrator, context), q)
        if poses is not None:
            self.command.set_poses(diagram.GetMutableSubsystemContext(self.command, context), poses)
