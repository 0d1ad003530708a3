"""The quasi-static mass-spring plant as a Drake system."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from dlo_drake.dlo import DloParams
from dlo_drake.plants.gripper_slip import Slip, clamp_poses
from dlo_drake.plants.mass_spring import MassSpringModel


class MassSpringPlant(LeafSystem):
    """Two grippers holding a quasi-static mass-spring DLO.

    Every ``period`` seconds, at half a period after each control tick, the plant applies the
    held gripper velocity over one period (`r += v dt`) and settles the DLO to the equilibrium of
    the new clamp poses, warm-started from the previous one (the shape follows its branch). So
    the controller at each tick sees the shape its last command produced. A slip turns the DLO's
    end in its tool from the slip's time on: the DLO is then clamped at a heading off the
    gripper's (``gripper_poses`` stay the grippers').

    .. pydrake_system::

        name: MassSpringPlant
        input_ports:
        - gripper_velocity_command
        output_ports:
        - dlo_points
        - gripper_poses

    Ports: ``gripper_velocity_command`` (6) in m/s and rad/s; ``dlo_points`` [x1, y1, ...] in m
    (2N); ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m and rad.

    Args:
        params: the DLO.
        initial_points: the shape to settle from at start, (N, 2) in m; the grippers take its
            clamp poses and the default state is the equilibrium reached from it.
        initial_gripper_poses: (6,) the grippers' poses at start.
        period: the control period in s.
        slips: gripper slips injected during the run.
    """

    def __init__(
        self,
        params: DloParams,
        initial_points: np.ndarray,
        initial_gripper_poses: np.ndarray,
        period: float,
        slips: tuple[Slip, ...] = (),
    ):
        super().__init__()
        # Snap-through (a branch ending) takes Newton a long way to the next equilibrium.
        self._model = MassSpringModel(params, max_iterations=1000)
        self._period = period
        self._slips = tuple(slips)
        poses = np.asarray(initial_gripper_poses, dtype=float)
        settled = self._model.equilibrium(
            clamp_poses(poses, self._slips, 0.0), np.asarray(initial_points, dtype=float)
        )
        self._settled = settled
        self._command_port = self.DeclareVectorInputPort("gripper_velocity_command", 6)
        self._poses_index = self.DeclareDiscreteState(poses)
        self._points_index = self.DeclareDiscreteState(settled.reshape(-1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.5 * period, self._step)
        self.DeclareStateOutputPort("dlo_points", self._points_index)
        self.DeclareStateOutputPort("gripper_poses", self._poses_index)

    @property
    def model(self) -> MassSpringModel:
        """The mass-spring model the plant settles."""
        return self._model

    def settled_initial_points(self) -> np.ndarray:
        """(N, 2) the equilibrium the DLO settled to from the initial shape, in m."""
        return self._settled.copy()

    def _step(self, context, discrete_state):
        poses = context.get_discrete_state(self._poses_index).get_value()
        points = context.get_discrete_state(self._points_index).get_value().reshape(-1, 2)
        poses = poses + self._period * self._command_port.Eval(context)
        settled = self._model.equilibrium(
            clamp_poses(poses, self._slips, context.get_time()), points
        )
        discrete_state.get_mutable_vector(self._poses_index).SetFromVector(poses)
        discrete_state.get_mutable_vector(self._points_index).SetFromVector(settled.reshape(-1))
