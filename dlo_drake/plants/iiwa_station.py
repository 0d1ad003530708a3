"""Two simulated KUKA iiwa 14 arms carrying the DLO (`plant: !IiwaSim {...}`).

Regime: a MultibodyPlant of both arms, tools and table, each arm driven in position mode by
Drake's `SimIiwaDriver`; a differential-IK stage per arm turns the integrated planar gripper
commands (x, y, phi, the tool vertical at the clamp height) into joint positions within the
joint position and velocity limits; the clamp poses measured by forward kinematics drive the
quasi-static mass-spring DLO, which is also SceneGraph geometry (a chain of capsules).

The station exports the same ports as the mass-spring plant (`gripper_velocity_command` in,
`dlo_points` and `gripper_poses` out), so the controller cannot tell them apart, plus
`desired_gripper_poses`, `joint_limit_status`, `query_object` and each arm's `*.state`.

Call `IiwaStation.set_initial_state(station_context)` once on a new context: it puts the
differential-IK integrators at the arms' initial configuration (Drake's integrator starts at
zero otherwise, which would command a jump).
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.manipulation import IiwaDriver, SimIiwaDriver
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
    InverseKinematics,
)
from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.solvers import Solve
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from dlo_drake.dlo import DloParams
from dlo_drake.geometry import gripper_transform
from dlo_drake.models import make_parser, resolve
from dlo_drake.plants.clamp_pose_sensor import ClampPoseSensor, planar_pose
from dlo_drake.plants.dlo_follower import DloFollower
from dlo_drake.plants.dlo_geometry import DloGeometry
from dlo_drake.plants.joint_limit_monitor import JointLimitMonitor
from dlo_drake.plants.mass_spring import MassSpringModel, gripper_poses_from_points
from dlo_drake.plants.planar_command import PlanarCommandIntegrator

# (arm model instance, tool model instance) for gripper 1 (holding c_1) and gripper 2 (c_N).
ARMS = (("iiwa_left", "tool_left"), ("iiwa_right", "tool_right"))
# Seeds for the initial inverse kinematics after the directives' default positions: elbow up
# with the tool down for a standing arm, then variations.
_IK_SEEDS = (
    np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([0.8, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([-0.8, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]),
    np.array([0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 1.5]),
    np.array([0.0, 1.0, 0.0, -1.0, 0.0, 1.0, -1.5]),
)
# Fractions of the joint limits the differential IK may use (margins to the hard limits).
_POSITION_LIMIT_FRACTION = 0.97
_VELOCITY_LIMIT_FRACTION = 0.9


class StationError(ValueError):
    """A station that cannot be built (unreachable pose, bad model); the message says which."""


@dataclasses.dataclass(frozen=True)
class _Arm:
    """One arm: its plant instance, its controller plant (arm + tool) and clamp frames."""

    name: str
    instance: object
    controller_plant: MultibodyPlant
    clamp_frame: object  # in the sim plant
    controller_clamp_frame: object  # in the controller plant
    initial_positions: np.ndarray


class IiwaStation:
    """Builds the two-arm station Diagram; see the module docstring for its ports.

    Args:
        config: the scenario's IiwaSim settings.
        params: the DLO.
        initial_points: the initial shape (N, 2) in m; the arms start clamping its ends.
    """

    def __init__(self, config, params: DloParams, initial_points: np.ndarray):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=config.time_step), builder
        )
        parser = make_parser(plant)
        try:
            directives = LoadModelDirectives(resolve(config.directives, parser.package_map()))
            ProcessModelDirectives(directives, plant, parser)
        except RuntimeError as error:
            raise StationError(f"plant.directives {config.directives!r}: {error}") from None
        plant.Finalize()
        self.plant = plant

        initial_poses = gripper_poses_from_points(initial_points)
        self._arms = [
            self._make_arm(arm, tool, initial_poses[3 * m : 3 * m + 3], config.clamp_height)
            for m, (arm, tool) in enumerate(ARMS)
        ]
        command = builder.AddNamedSystem(
            "gripper_command",
            PlanarCommandIntegrator(initial_poses, config.clamp_height, config.ik_period),
        )
        builder.ExportInput(
            command.GetInputPort("gripper_velocity_command"), "gripper_velocity_command"
        )
        self._integrators = []
        for arm, side in zip(self._arms, ("left", "right"), strict=True):
            plant.SetDefaultPositions(arm.instance, arm.initial_positions)
            driver = SimIiwaDriver.AddToBuilder(
                builder,
                plant,
                arm.instance,
                IiwaDriver(control_mode="position_only"),
                arm.controller_plant,
            )
            driver.set_name(f"{arm.name}.driver")
            integrator = builder.AddNamedSystem(
                f"{arm.name}.differential_ik", self._make_integrator(arm, config.ik_period)
            )
            use_state = builder.AddSystem(ConstantValueSource(AbstractValue.Make(False)))
            builder.Connect(use_state.get_output_port(), integrator.GetInputPort("use_robot_state"))
            builder.Connect(
                plant.get_state_output_port(arm.instance), integrator.GetInputPort("robot_state")
            )
            builder.Connect(
                command.GetOutputPort(f"X_WC_desired_{side}"),
                integrator.GetInputPort("X_AE_desired"),
            )
            builder.Connect(integrator.get_output_port(), driver.GetInputPort("position"))
            builder.ExportOutput(plant.get_state_output_port(arm.instance), f"{arm.name}.state")
            self._integrators.append(integrator)

        sensor = builder.AddNamedSystem(
            "clamp_pose_sensor",
            ClampPoseSensor(plant, tuple(arm.clamp_frame for arm in self._arms)),
        )
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        measured = np.concatenate([_planar_of(plant, arm.clamp_frame) for arm in self._arms])
        model = MassSpringModel(params, max_iterations=1000)
        settled = model.equilibrium(measured, np.asarray(initial_points, dtype=float))
        self.settled_initial_points = settled
        follower = builder.AddNamedSystem("dlo", DloFollower(model, settled, config.dlo_period))
        builder.Connect(sensor.get_output_port(), follower.GetInputPort("gripper_poses"))
        geometry = builder.AddNamedSystem(
            "dlo_geometry",
            DloGeometry(
                scene_graph,
                num_points=params.num_points,
                segment_length=params.segment_length,
                radius=0.5 * params.diameter,
                height=config.clamp_height,
            ),
        )
        builder.Connect(follower.get_output_port(), geometry.GetInputPort("dlo_points"))
        builder.Connect(
            geometry.get_output_port(), scene_graph.get_source_pose_port(geometry.source_id)
        )
        monitor = builder.AddNamedSystem(
            "joint_limit_monitor",
            JointLimitMonitor(plant, [arm.instance for arm in self._arms], config.ik_period),
        )
        builder.Connect(plant.get_state_output_port(), monitor.GetInputPort("state"))
        builder.ExportOutput(follower.get_output_port(), "dlo_points")
        builder.ExportOutput(sensor.get_output_port(), "gripper_poses")
        builder.ExportOutput(
            command.GetOutputPort("desired_gripper_poses"), "desired_gripper_poses"
        )
        builder.ExportOutput(monitor.get_output_port(), "joint_limit_status")
        builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
        self.diagram: Diagram = builder.Build()
        self.diagram.set_name("iiwa_station")
        self.scene_graph = scene_graph

    def set_initial_state(self, station_context) -> None:
        """Start the differential-IK integrators at the arms' initial configurations."""
        for arm, integrator in zip(self._arms, self._integrators, strict=True):
            integrator.SetPositions(
                self.diagram.GetMutableSubsystemContext(integrator, station_context),
                arm.initial_positions,
            )

    def _make_arm(self, arm_name: str, tool_name: str, planar: np.ndarray, height: float) -> _Arm:
        plant = self.plant
        for name in (arm_name, tool_name):
            if not plant.HasModelInstanceNamed(name):
                raise StationError(f"plant.directives: no model instance {name!r}")
        instance = plant.GetModelInstanceByName(arm_name)
        tool = plant.GetModelInstanceByName(tool_name)
        context = plant.CreateDefaultContext()
        base = plant.GetFrameByName("iiwa_link_0", instance)
        flange = plant.GetFrameByName("iiwa_link_ee", instance)
        tool_body = plant.GetBodyByName("tool_body", tool).body_frame()
        X_WB = base.CalcPoseInWorld(context)
        X_ET = flange.CalcPose(context, tool_body)

        controller_plant = MultibodyPlant(0.0)
        parser = make_parser(controller_plant)
        arm_url = "package://dlo_drake_models/iiwa14/iiwa14.sdf"
        (controller_arm,) = parser.AddModels(url=arm_url)
        controller_plant.WeldFrames(
            controller_plant.world_frame(),
            controller_plant.GetFrameByName("iiwa_link_0", controller_arm),
            X_WB,
        )
        # The tool as a rigid payload of the flange (its inertia matters to the driver), with
        # the clamp frame at the same place.
        (controller_tool,) = parser.AddModels(url="package://dlo_drake_models/tools/dlo_tool.sdf")
        controller_plant.WeldFrames(
            controller_plant.GetFrameByName("iiwa_link_ee", controller_arm),
            controller_plant.GetFrameByName("tool_body", controller_tool),
            X_ET,
        )
        controller_plant.Finalize()
        controller_clamp = controller_plant.GetFrameByName("clamp", controller_tool)
        seeds = (plant.GetDefaultPositions(instance), *_IK_SEEDS)
        q0 = _initial_configuration(
            controller_plant, controller_clamp, planar, height, arm_name, seeds
        )
        return _Arm(
            arm_name,
            instance,
            controller_plant,
            plant.GetFrameByName("clamp", tool),
            controller_clamp,
            q0,
        )

    @staticmethod
    def _make_integrator(arm: _Arm, period: float) -> DifferentialInverseKinematicsIntegrator:
        plant = arm.controller_plant
        params = DifferentialInverseKinematicsParameters(
            plant.num_positions(), plant.num_velocities()
        )
        lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        middle, half = 0.5 * (upper + lower), 0.5 * (upper - lower)
        params.set_joint_position_limits(
            (middle - _POSITION_LIMIT_FRACTION * half, middle + _POSITION_LIMIT_FRACTION * half)
        )
        speed = _VELOCITY_LIMIT_FRACTION * plant.GetVelocityUpperLimits()
        params.set_joint_velocity_limits((-speed, speed))
        params.set_nominal_joint_position(arm.initial_positions)
        return DifferentialInverseKinematicsIntegrator(
            plant, plant.world_frame(), arm.controller_clamp_frame, period, params
        )


def _planar_of(plant: MultibodyPlant, frame) -> np.ndarray:
    """The planar pose of a clamp frame in the plant's default configuration."""
    return planar_pose(frame.CalcPoseInWorld(plant.CreateDefaultContext()))


def _initial_configuration(
    plant: MultibodyPlant,
    clamp_frame,
    planar: np.ndarray,
    height: float,
    arm_name: str,
    seeds,
) -> np.ndarray:
    """Joint positions that put the clamp at the planar pose with the tool vertical.

    Raises:
        StationError: no seed reaches it within the joint limits.
    """
    X_WC = gripper_transform(*planar, height)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for seed in seeds:
        ik = InverseKinematics(plant)
        ik.AddPositionConstraint(
            clamp_frame,
            np.zeros(3),
            plant.world_frame(),
            X_WC.translation() - 1e-4,
            X_WC.translation() + 1e-4,
        )
        ik.AddOrientationConstraint(
            plant.world_frame(), X_WC.rotation(), clamp_frame, RigidTransform().rotation(), 1e-3
        )
        q = ik.q()
        ik.prog().AddQuadraticErrorCost(np.eye(len(q)) * 1e-3, seed, q)
        ik.prog().AddBoundingBoxConstraint(
            lower * _POSITION_LIMIT_FRACTION, upper * _POSITION_LIMIT_FRACTION, q
        )
        result = Solve(ik.prog(), seed)
        if result.is_success():
            return result.GetSolution(q)
    raise StationError(
        f"the initial pose of {arm_name}'s clamp (x={planar[0]:.3f} m, y={planar[1]:.3f} m, "
        f"phi={planar[2]:.3f} rad) is out of its reach with the tool vertical"
    )
