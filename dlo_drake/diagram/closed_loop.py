"""The built closed loop and typed handles to what a run reads from it."""

import dataclasses

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import Context, Diagram, OutputPort
from pydrake.systems.primitives import VectorLogSink

from dlo_drake.control.controller import ShapeController
from dlo_drake.diagram.parts import Plant, ShapeSource
from dlo_drake.io.mcap_log import McapLogger
from dlo_drake.planning.isg_system import IntermediaryShapePlanner
from dlo_drake.shapes import resample_by_arc_length
from dlo_drake.status import JointLimitStatus, is_set


def eval_port(port: OutputPort, root_context: Context) -> np.ndarray:
    """A subsystem's vector output port evaluated in the diagram's context."""
    return port.Eval(port.get_system().GetMyContextFromRoot(root_context))


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """The built diagram and handles to the subsystems and ports a run reads.

    Ports are the subsystems' own (evaluate them with `eval_port` in the diagram's context);
    the optional handles are None when the loop has no such part.
    """

    diagram: Diagram
    plant: Plant
    shape_source: ShapeSource
    planner: IntermediaryShapePlanner
    controller: ShapeController
    true_points: OutputPort  # The true dlo_points at the controller's N (2N, m).
    initial_points: np.ndarray  # The commanded initial shape, (N, 2) in m.
    desired_points: np.ndarray  # (N, 2) in m.
    # Samples at every control tick, before its updates (what the controller saw at the tick).
    points_log: VectorLogSink  # dlo_points
    status_log: VectorLogSink  # plan_status (a PlanStatus)
    targets_log: VectorLogSink  # target_points
    poses_log: VectorLogSink  # gripper_poses
    commands_log: VectorLogSink  # gripper_velocity_command (held since the previous tick)
    solver_log: VectorLogSink  # solver_status (a SolverStatus)
    # How to simulate it: the scenario's simulator settings (real arms at real time).
    simulator_config: SimulatorConfig = dataclasses.field(default_factory=SimulatorConfig)
    logger: McapLogger | None = None  # The run's MCAP log, when one is written.

    @property
    def settled_initial_points(self) -> np.ndarray:
        """The equilibrium the initial shape settled to, at the controller's N, (N, 2) in m."""
        settled = self.plant.settled_initial_points()
        if len(settled) != len(self.desired_points):
            settled = resample_by_arc_length(settled, len(self.desired_points))
        return settled

    @property
    def measures_from_frames(self) -> bool:
        """Whether the loop sees the VFP's estimate (not the true points)."""
        return self.shape_source.vfp is not None

    def connect(self) -> None:
        """Wait for the hardware the plant talks to, if any; call before the simulator starts."""
        if self.plant.connect is not None:
            self.plant.connect()

    def set_initial_state(self, root_context: Context) -> None:
        """Complete a new context's initial state (the arms' IK integrators); call once."""
        if self.plant.set_initial_state is not None:
            system = self.plant.command.get_system()
            self.plant.set_initial_state(system.GetMyMutableContextFromRoot(root_context))

    def true_dlo_points(self, root_context: Context) -> np.ndarray:
        """The true DLO shape at the controller's N, (N, 2) in m."""
        return eval_port(self.true_points, root_context).reshape(-1, 2)

    def fault(self, root_context: Context) -> bool:
        """Whether the plant's watchdog stopped the arms (False for plants without one)."""
        return self.plant.fault is not None and is_set(eval_port(self.plant.fault, root_context))

    def fault_message(self, root_context: Context) -> str | None:
        """Why the plant's watchdog stopped the arms, or None."""
        if self.plant.fault_message is None:
            return None
        return self.plant.fault_message(self._plant_context(root_context))

    def joint_limit_status(self, root_context: Context) -> JointLimitStatus | None:
        """The simulated arms' joint-limit status, or None without simulated arms."""
        if self.plant.joint_limit_status is None:
            return None
        return JointLimitStatus(eval_port(self.plant.joint_limit_status, root_context))

    def lcm_link_counts(self, root_context: Context) -> dict[str, dict[str, int]] | None:
        """{channel: {"used": n, "ignored": m}} of the plant's LCM links, or None without."""
        if self.plant.lcm_link_counts is None:
            return None
        return self.plant.lcm_link_counts(self._plant_context(root_context))

    def _plant_context(self, root_context: Context) -> Context:
        return self.plant.command.get_system().GetMyContextFromRoot(root_context)
