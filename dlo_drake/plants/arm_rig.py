"""The two arms' models: loading the directives, one controller plant per arm (arm + tool), the
start-up inverse kinematics and the differential IK. Shared by the simulated station, the fake
LCM station and the LCM interface to the real arms."""

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
    InverseKinematics,
)
from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from dlo_drake.errors import UserError
from dlo_drake.geometry import gripper_transform
from dlo_drake.models import make_parser, resolve

# (arm model instance, tool model instance) for gripper 1 (holding c_1) and gripper 2 (c_N).
ARMS = (("iiwa_left", "tool_left"), ("iiwa_right", "tool_right"))
ARM_URL = "package://dlo_drake_models/iiwa14/iiwa14.sdf"
TOOL_URL = "package://dlo_drake_models/tools/dlo_tool.sdf"
# Seeds for the start-up inverse kinematics after the directives' default positions: elbow up
# with the tool down for a standing arm, then variations.
_IK_SEEDS = (
    np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([0.8, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([-0.8, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 1.5]),
    np.array([0.0, 1.0, 0.0, -1.0, 0.0, 1.0, -1.5]),
)
# Fractions of the joint limits the differential IK may use (margins to the hard limits).
POSITION_LIMIT_FRACTION = 0.97
VELOCITY_LIMIT_FRACTION = 0.9


class StationError(UserError):
    """Arms that cannot be set up (unreachable pose, bad model, silent robot); the message says
    which."""


@dataclasses.dataclass(frozen=True)
class ArmModel:
    """One arm: its model instance in the full plant and its own controller plant (arm + tool,
    base welded where the directives put it) with the clamp frame."""

    name: str
    instance: object
    controller_plant: MultibodyPlant
    clamp_frame: object  # in the full plant
    controller_clamp_frame: object  # in the controller plant
    default_positions: np.ndarray  # the directives' default joint positions, rad


def load_directives(plant: MultibodyPlant, directives: str, *, finalize: bool = True) -> None:
    """Add the models of a directives file (path or package:// URL) to `plant` and finalize it
    (unless `finalize` is False: the caller adds more, then finalizes).

    Raises:
        StationError: naming plant.directives when the file cannot be loaded.
    """
    parser = make_parser(plant)
    try:
        ProcessModelDirectives(
            LoadModelDirectives(resolve(directives, parser.package_map())), plant, parser
        )
    except RuntimeError as error:
        raise StationError(f"plant.directives {directives!r}: {error}") from None
    if finalize:
        plant.Finalize()


def arm_models(plant: MultibodyPlant) -> list[ArmModel]:
    """The two arms of a finalized plant loaded from the directives, gripper 1 first."""
    return [_arm_model(plant, arm, tool) for arm, tool in ARMS]


def _arm_model(plant: MultibodyPlant, arm_name: str, tool_name: str) -> ArmModel:
    for name in (arm_name, tool_name):
        if not plant.HasModelInstanceNamed(name):
            raise StationError(f"plant.directives: no model instance {name!r}")
    instance = plant.GetModelInstanceByName(arm_name)
    tool = plant.GetModelInstanceByName(tool_name)
    context = plant.CreateDefaultContext()
    X_WB = plant.GetFrameByName("iiwa_link_0", instance).CalcPoseInWorld(context)
    X_ET = plant.GetFrameByName("iiwa_link_ee", instance).CalcPose(
        context, plant.GetBodyByName("tool_body", tool).body_frame()
    )
    controller_plant = MultibodyPlant(0.0)
    parser = make_parser(controller_plant)
    (controller_arm,) = parser.AddModels(url=ARM_URL)
    controller_plant.WeldFrames(
        controller_plant.world_frame(),
        controller_plant.GetFrameByName("iiwa_link_0", controller_arm),
        X_WB,
    )
    # The tool as a rigid payload of the flange (its inertia matters to the driver), with the
    # clamp frame where the full plant has it.
    (controller_tool,) = parser.AddModels(url=TOOL_URL)
    controller_plant.WeldFrames(
        controller_plant.GetFrameByName("iiwa_link_ee", controller_arm),
        controller_plant.GetFrameByName("tool_body", controller_tool),
        X_ET,
    )
    controller_plant.Finalize()
    return ArmModel(
        name=arm_name,
        instance=instance,
        controller_plant=controller_plant,
        clamp_frame=plant.GetFrameByName("clamp", tool),
        controller_clamp_frame=controller_plant.GetFrameByName("clamp", controller_tool),
        default_positions=plant.GetDefaultPositions(instance),
    )


def initial_configuration(
    arm: ArmModel, planar: np.ndarray, height: float, what: str = "initial pose"
) -> np.ndarray:
    """Joint positions (rad) that put the clamp at the planar pose (x, y, phi) at `height`
    with the tool vertical, within the joint limits' margin.

    Args:
        arm: the arm.
        planar: the clamp's planar pose [x m, y m, phi rad].
        height: the clamp's height above the table, m.
        what: the pose's name in the error ("initial pose", "desired pose", ...).

    Raises:
        StationError: no seed reaches it.
    """
    plant, clamp = arm.controller_plant, arm.controller_clamp_frame
    X_WC = gripper_transform(*planar, height)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for seed in (arm.default_positions, *_IK_SEEDS):
        ik = InverseKinematics(plant)
        ik.AddPositionConstraint(
            clamp,
            np.zeros(3),
            plant.world_frame(),
            X_WC.translation() - 1e-4,
            X_WC.translation() + 1e-4,
        )
        ik.AddOrientationConstraint(
            plant.world_frame(), X_WC.rotation(), clamp, RigidTransform().rotation(), 1e-3
        )
        q = ik.q()
        ik.prog().AddQuadraticErrorCost(np.eye(len(q)) * 1e-3, seed, q)
        ik.prog().AddBoundingBoxConstraint(
            lower * POSITION_LIMIT_FRACTION, upper * POSITION_LIMIT_FRACTION, q
        )
        result = Solve(ik.prog(), seed)
        if result.is_success():
            return result.GetSolution(q)
    raise StationError(
        f"the {what} of {arm.name}'s clamp (x={planar[0]:.3f} m, y={planar[1]:.3f} m, "
        f"phi={planar[2]:.3f} rad) is out of its reach with the tool vertical"
    )


def require_reachable(directives: str, poses: np.ndarray, height: float, what: str) -> None:
    """Check that both arms of `directives` can put their clamps at `poses` ([x1, y1, phi1,
    x2, y2, phi2], m and rad) at `height` (m) with the tool vertical.

    Raises:
        StationError: naming the arm and the pose out of its reach (`what`, e.g. "desired
            pose").
    """
    plant = MultibodyPlant(0.0)
    load_directives(plant, directives)
    for index, arm in enumerate(arm_models(plant)):
        initial_configuration(arm, poses[3 * index : 3 * index + 3], height, what)


def differential_ik(
    arm: ArmModel, period: float, nominal: np.ndarray
) -> DifferentialInverseKinematicsIntegrator:
    """Drake's differential IK integrator for the arm's clamp frame, within the joint position
    and velocity limits' margins; `nominal` (rad) is the posture it keeps in the null space."""
    plant = arm.controller_plant
    params = DifferentialInverseKinematicsParameters(plant.num_positions(), plant.num_velocities())
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    middle, half = 0.5 * (upper + lower), 0.5 * (upper - lower)
    params.set_joint_position_limits(
        (middle - POSITION_LIMIT_FRACTION * half, middle + POSITION_LIMIT_FRACTION * half)
    )
    speed = VELOCITY_LIMIT_FRACTION * plant.GetVelocityUpperLimits()
    params.set_joint_velocity_limits((-speed, speed))
    params.set_nominal_joint_position(nominal)
    return DifferentialInverseKinematicsIntegrator(
        plant, plant.world_frame(), arm.controller_clamp_frame, period, params
    )
