"""The mass-spring DLO following measured clamp poses, as a Drake system."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from dlo_drake.plants.mass_spring import MassSpringModel


class DloFollower(LeafSystem):
    """Every ``period`` seconds, settles the DLO to the equilibrium of the measured gripper
    poses, warm-started from the previous one (the shape follows its branch).

    .. pydrake_system::

        name: DloFollower
        input_ports:
        - gripper_poses
        output_ports:
        - dlo_points

    Ports: ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m and rad; ``dlo_points``
    [x1, y1, ...] in m (2N).

    Args:
        model: the mass-spring model.
        initial_points: the settled shape at the initial gripper poses, (N, 2) in m.
        period: update period in s.
    """

    def __init__(self, model: MassSpringModel, initial_points: np.ndarray, period: float):
        super().__init__()
        self._model = model
        self._poses_port = self.DeclareVectorInputPort("gripper_poses", 6)
        self._points_index = self.DeclareDiscreteState(np.asarray(initial_points).reshape(-1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._follow)
        self.DeclareStateOutputPort("dlo_points", self._points_index)

    def _follow(self, context, discrete_state):
        points = context.get_discrete_state(self._points_index).get_value().reshape(-1, 2)
        settled = self._model.equilibrium(self._poses_port.Eval(context), points)
        discrete_state.get_mutable_vector(self._points_index).SetFromVector(settled.reshape(-1))
