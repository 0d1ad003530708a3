"""What loads the fake station's tools: the cable's pull and an optional push, in the external
joint torques the iiwa reports (and the push also on the MultibodyPlant).

The quasi-static DLO (dlo_drake.plants.mass_spring) holds each gripper's two clamped points:
the cable's force on a clamped point c_k is -dE/dc_k, so gripper 1 (c_1, c_2) feels the planar
force F = -(g_1 + g_2) at c_1 and the moment M_z = cross(c_2 - c_1, -g_2) about it (gripper 2,
c_N and c_{N-1}, likewise). A push is a constant force (N) on one tool's clamp point from a
time on: someone leaning on an arm. The plant's own contact forces reach the external torque
through SimIiwaDriver's `torque_external`; the cable and the push through the clamp frame's
Jacobian, tau = J^T [M; F] (the torque the arm's sensors attribute to an outside load). The
cable's load is not applied to the plant: the DLO follows the clamps at its own period, and a
stiff spring sampled that late would drive the arms unstably, while the stiff position control
resists a load of this size with no visible motion anyway. With the physical cable in the plant
(`dlo: multibody`) the cable's load is real: the plant applies it, and its wrenches on the
clamps (dlo_drake.plants.arms_cable.ChainClampLoads) replace the mass-spring estimate in the
reported torques, so it is counted once.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from dlo_drake.plants.arm_rig import ArmModel
from dlo_drake.plants.mass_spring import MassSpringModel


@dataclasses.dataclass(frozen=True)
class ToolPush:
    """A constant force on one tool's clamp point from `start` on.

    Attributes:
        arm: 0 (gripper 1, the left arm) or 1.
        start: s of simulated time.
        force: [fx, fy, fz] in the world frame, N.
    """

    arm: int
    start: float
    force: tuple[float, float, float]


def cable_end_wrenches(model: MassSpringModel, points: np.ndarray) -> np.ndarray:
    """The cable's planar wrench on each gripper, [[fx, fy, mz], ...] (N, N, N m), about the
    clamp points c_1 and c_N of `points` ((N, 2), m; see the module docstring)."""
    points = np.asarray(points, dtype=float)
    g = model.gradient(points).reshape(-1, 2)
    wrenches = []
    for clamp, inner in ((0, 1), (-1, -2)):
        force = -(g[clamp] + g[inner])
        arm = points[inner] - points[clamp]
        moment = arm[0] * -g[inner][1] - arm[1] * -g[inner][0]
        wrenches.append([force[0], force[1], moment])
    return np.array(wrenches)


class ToolLoads(LeafSystem):
    """The cable's and the push's loads on the two tools.

    .. pydrake_system::

        name: ToolLoads
        input_ports:
        - plant_state
        - dlo_points (or cable_wrenches)
        - <arm>.contact_torque
        output_ports:
        - applied_spatial_force
        - load_torques
        - <arm>.torque_external

    ``plant_state`` the plant's state; ``dlo_points`` (2N, m), with a mass-spring `model`;
    ``cable_wrenches`` (12) without one: the physical cable's wrenches on the clamps,
    ``[tau (3), f (3)]`` each, world frame, N m and N; ``<arm>.contact_torque`` (7,
    N m) SimIiwaDriver's external torque from contact; ``applied_spatial_force`` the loads for
    the plant; ``load_torques`` (14, N m) J^T (cable + push) of both arms;
    ``<arm>.torque_external`` (7, N m) the contact torque plus its share of ``load_torques``.

    Args:
        plant: the station's plant (finalized).
        arms: the two arms, gripper 1 first.
        model: the DLO model the follower settles, or None when the plant simulates the cable
            (then the cable's load is read from ``cable_wrenches``).
        push: a push, or None.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        arms: list[ArmModel],
        model: MassSpringModel | None,
        push: ToolPush | None = None,
    ):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._arms = arms
        self._model = model
        self._push = push
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        if model is None:
            self._cable = self.DeclareVectorInputPort("cable_wrenches", 12)
        else:
            self._points = self.DeclareVectorInputPort("dlo_points", 2 * model.params.num_points)
        self._contact = [
            self.DeclareVectorInputPort(f"{arm.name}.contact_torque", 7) for arm in arms
        ]
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
        )
        # J^T (cable + push) of both arms, computed once per context (a cached output).
        self._load_torques = self.DeclareVectorOutputPort(
            "load_torques",
            14,
            lambda context, output: output.SetFromVector(np.concatenate(self._torques(context))),
        )
        for index, arm in enumerate(arms):
            self.DeclareVectorOutputPort(
                f"{arm.name}.torque_external",
                7,
                lambda context, output, index=index: output.SetFromVector(
                    self._contact[index].Eval(context)
                    + self._load_torques.Eval(context)[7 * index : 7 * index + 7]
                ),
            )

    def _wrenches(self, context, cable: bool = True) -> np.ndarray:
        """[tau_x, tau_y, tau_z, f_x, f_y, f_z] on each tool's clamp point, world frame: the
        push's, and the cable's when `cable`."""
        wrenches = np.zeros((2, 6))
        if cable and self._model is None:
            wrenches += self._cable.Eval(context).reshape(2, 6)
        elif cable:
            points = self._points.Eval(context).reshape(-1, 2)
            planar = cable_end_wrenches(self._model, points)
            wrenches[:, 2] = planar[:, 2]
            wrenches[:, 3:5] = planar[:, :2]
        push = self._push
        if push is not None and context.get_time() >= push.start:
            wrenches[push.arm, 3:] += push.force
        return wrenches

    def _calc_forces(self, context, output):
        forces = []
        for arm, wrench in zip(self._arms, self._wrenches(context, cable=False), strict=True):
            force = ExternallyAppliedSpatialForce()
            force.body_index = arm.clamp_frame.body().index()
            force.p_BoBq_B = arm.clamp_frame.GetFixedPoseInBodyFrame().translation()
            force.F_Bq_W = SpatialForce(wrench[:3], wrench[3:])
            forces.append(force)
        output.set_value(forces)

    def _torques(self, context) -> list[np.ndarray]:
        plant, plant_context = self._plant, self._context
        plant.SetPositionsAndVelocities(plant_context, self._state.Eval(context))
        torques = []
        for arm, wrench in zip(self._arms, self._wrenches(context), strict=True):
            J = plant.CalcJacobianSpatialVelocity(
                plant_context,
                JacobianWrtVariable.kV,
                arm.clamp_frame,
                np.zeros(3),
                plant.world_frame(),
                plant.world_frame(),
            )
            torques.append(plant.GetVelocitiesFromArray(arm.instance, J.T @ wrench))
        return torques
