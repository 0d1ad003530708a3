"""Counts joint-limit violations and tracks the largest joint speed of the arms."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem


def limit_status(
    q: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray, speed: np.ndarray
) -> tuple[bool, float]:
    """(any position outside [lower, upper], max |v| / speed limit) of one sample."""
    return bool(np.any((q < lower) | (q > upper))), float(np.max(np.abs(v) / speed))


class JointLimitMonitor(LeafSystem):
    """Samples the arms' joints every ``period`` seconds.

    .. pydrake_system::

        name: JointLimitMonitor
        input_ports:
        - state
        output_ports:
        - joint_limit_status

    ``joint_limit_status`` is [samples with a joint outside its position limits, the largest
    |qdot| / velocity limit seen over all joints and samples, samples taken].

    Args:
        plant: the plant whose full state feeds ``state``.
        instances: the arms' model instances.
        period: the sampling period in s.
    """

    def __init__(self, plant: MultibodyPlant, instances, period: float):
        super().__init__()
        nq = plant.num_positions()
        self._q = np.concatenate([_position_indices(plant, i) for i in instances])
        self._v = nq + np.concatenate([_velocity_indices(plant, i) for i in instances])
        self._lower = plant.GetPositionLowerLimits()[self._q]
        self._upper = plant.GetPositionUpperLimits()[self._q]
        self._speed = plant.GetVelocityUpperLimits()[self._v - nq]
        self._state_port = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities()
        )
        self._status_index = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        self.DeclareStateOutputPort("joint_limit_status", self._status_index)

    def _sample(self, context, discrete_state):
        x = self._state_port.Eval(context)
        violated, speed = limit_status(
            x[self._q], x[self._v], self._lower, self._upper, self._speed
        )
        count, fastest, samples = context.get_discrete_state(self._status_index).get_value()
        discrete_state.get_mutable_vector(self._status_index).SetFromVector(
            [count + violated, max(fastest, speed), samples + 1]
        )


def _position_indices(plant: MultibodyPlant, instance) -> np.ndarray:
    return np.array(
        [
            plant.get_joint(j).position_start()
            for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_positions() == 1
        ],
        dtype=int,
    )


def _velocity_indices(plant: MultibodyPlant, instance) -> np.ndarray:
    return np.array(
        [
            plant.get_joint(j).velocity_start()
            for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_velocities() == 1
        ],
        dtype=int,
    )
