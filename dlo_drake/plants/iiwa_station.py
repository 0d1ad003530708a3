"""Two simulated KUKA iiwa 14 arms carrying the DLO (`plant: !IiwaSim {...}`).

Regime: a MultibodyPlant of both arms, tools and table, each arm driven in position mode by
Drake's `SimIiwaDriver`; a differential-IK stage per arm turns the integrated planar gripper
commands (x, y, phi, the tool vertical at the clamp height) into joint positions within the
joint position and velocity limits; the clamp poses measured by forward kinematics drive the
quasi-static mass-spring DLO, which is also SceneGraph geometry (a chain of capsules). With
`dlo: multibody` the DLO is instead the physical cable's chain of links in the same plant, welded
to the tools, under gravity on the table (dlo_drake.plants.arms_cable, docs/method.md 5.1).

The station exports the same ports as the mass-spring plant (`gripper_velocity_command` in,
`dlo_points` and `gripper_poses` out), so the controller cannot tell them apart, plus
`desired_gripper_poses`, `joint_limit_status`, `query_object`, each arm's `*.state` and each
arm's `*.joints` (35: the driver's position measured and commanded, velocity estimated, torque
measured and external, 7 each, rad, rad/s, N m; what the real arms' status reports). With a
camera it also exports `color_image`: the station's whole scene (arms, tools, table, gantry and
the DLO) rendered by a `TopCamera` (dlo_drake.perception.camera); the red jaw of gripper 1's tool
is the VFP's marker. `camera_calibration()` maps its pixels to the DLO plane (z =
clamp_height), `camera_spacing_px()` is l_s in pixels, and `CLAMP_HIDDEN_LENGTH` is how far c_1
lies inside the jaw, behind the cable's visible start.

Call `IiwaStation.set_initial_state(station_context)` once on a new context: it puts the
differential-IK integrators at the arms' initial configuration (Drake's integrator starts at
zero otherwise, which would command a jump).
"""

import dataclasses

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.manipulation import IiwaDriver, SimIiwaDriver
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import Multiplexer

from dlo_drake.dlo import DloParams
from dlo_drake.dlo_geometry import add_dlo_geometry
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.camera import TopCamera, add_scene_camera
from dlo_drake.plants.arm_command_path import ArmCommandPath
from dlo_drake.plants.arm_rig import (
    ArmModel,
    StationError,
    arm_models,
    initial_configuration,
    load_directives,
)
from dlo_drake.plants.arms_cable import (
    ChainClampLoads,
    ChainPoints,
    add_arms_cable,
    finish_arms_cable,
    settle_arms_cable,
)
from dlo_drake.plants.clamp_pose_sensor import ClampPoseSensor, planar_pose
from dlo_drake.plants.dlo_follower import DloFollower
from dlo_drake.plants.joint_limit_monitor import JointLimitMonitor
from dlo_drake.plants.mass_spring import MassSpringModel, gripper_poses_from_points
from dlo_drake.plants.multibody_cable_model import add_cable_model_instances_rest

__all__ = ["CLAMP_HIDDEN_LENGTH", "FRONT_CAMERA", "IiwaStation", "StationError", "add_arms_and_dlo"]

# The driver's outputs in an arm's `*.joints` port, in order (the lcmt_iiwa_status fields).
DRIVER_JOINT_OUTPUTS = (
    "position_measured",
    "position_commanded",
    "velocity_estimated",
    "torque_measured",
    "torque_external",
)

# The cable's length inside a tool's jaw, from the clamp point c_1 to the jaw's face the cable
# leaves through, m: half the jaw's 0.04 m along the heading (models/tools/*.sdf).
CLAMP_HIDDEN_LENGTH = 0.02

# A camera for the layout of models/dual_iiwa_table.dmd.yaml: the arms hang from a beam, so it
# stands in front of the table (y = -0.78 m, 0.95 m up), below the beam, and looks across the
# workspace at 42 deg from straight down; the arms come down behind and beside the cable.
# Rendered at pixel centres only (pixel_samples 1): the fake station renders it live. A shared
# config: copy it with dataclasses.replace, never change it.
FRONT_CAMERA = TopCamera(
    center=[0.33, 0.08],
    height=0.95,
    yaw_deg=0.0,
    width=640,
    height_px=480,
    focal_px=615.0,
    tilt_deg=42.0,
    pixel_samples=1,
)


class IiwaStation:
    """Builds the two-arm station Diagram; see the module docstring for its ports.

    Args:
        config: the arms' settings (dlo_drake.plants.configs.ArmsConfig, e.g. IiwaSim).
        params: the DLO.
        initial_points: the initial shape (N, 2) in m; the arms start clamping its ends.
        camera: a camera rendering the station's scene to the output `color_image`, or None.
    """

    def __init__(
        self,
        config,
        params: DloParams,
        initial_points: np.ndarray,
        camera: TopCamera | None = None,
    ):
        builder = DiagramBuilder()
        arms_and_dlo = add_arms_and_dlo(builder, config, params, initial_points)
        self.plant = arms_and_dlo.plant
        self.camera = camera
        self._clamp_height = config.clamp_height
        self._segment_length = params.segment_length
        if camera is not None:
            sensor = add_scene_camera(builder, arms_and_dlo.scene_graph, camera, "camera")
            builder.ExportOutput(sensor.GetOutputPort("color_image"), "color_image")
        self.settled_initial_points = arms_and_dlo.settled_initial_points
        self._arms = arms_and_dlo.arms
        self._initial_positions = arms_and_dlo.initial_positions
        self._path = ArmCommandPath(
            builder,
            self._arms,
            gripper_poses_from_points(initial_points),
            self._initial_positions,
            config.clamp_height,
            config.ik_period,
        )
        builder.ExportInput(self._path.velocity_input, "gripper_velocity_command")
        for index, arm in enumerate(self._arms):
            driver = SimIiwaDriver.AddToBuilder(
                builder,
                self.plant,
                arm.instance,
                IiwaDriver(control_mode="position_only"),
                arm.controller_plant,
            )
            driver.set_name(f"{arm.name}.driver")
            builder.Connect(self._path.joint_positions(index), driver.GetInputPort("position"))
            joints = builder.AddNamedSystem(f"{arm.name}.joints", Multiplexer([7] * 5))
            for port, name in enumerate(DRIVER_JOINT_OUTPUTS):
                builder.Connect(driver.GetOutputPort(name), joints.get_input_port(port))
            builder.ExportOutput(joints.get_output_port(), f"{arm.name}.joints")
        builder.ExportOutput(
            self._path.command.GetOutputPort("desired_gripper_poses"), "desired_gripper_poses"
        )
        self.diagram: Diagram = builder.Build()
        self.diagram.set_name("iiwa_station")
        self.arm_names = [arm.name for arm in self._arms]

    def set_initial_state(self, station_context) -> None:
        """Start the differential-IK integrators at the arms' initial configurations."""
        self._path.set_initial_state(self.diagram, station_context, self._initial_positions)

    def camera_calibration(self) -> PlaneCalibration:
        """Pixels of `color_image` <-> metres on the DLO plane, z = clamp_height.

        Raises:
            StationError: the station has no camera.
        """
        if self.camera is None:
            raise StationError("the station has no camera (IiwaStation(..., camera=None))")
        return self.camera.calibration(self._clamp_height)

    def camera_spacing_px(self) -> float:
        """l_s in pixels at the camera's look-at point: the VFP's mask radius."""
        return self.camera_calibration().spacing_px(self._segment_length, self.camera.center)


@dataclasses.dataclass(frozen=True)
class ArmsAndDlo:
    """What `add_arms_and_dlo` built: the plant, the arms, where they start and the DLO."""

    plant: MultibodyPlant
    scene_graph: SceneGraph  # The plant's; the DLO is in it too (illustration and perception).
    arms: list[ArmModel]
    initial_positions: list[np.ndarray]  # rad, per arm
    settled_initial_points: np.ndarray  # (N, 2) in m
    dlo_points: OutputPort  # the DLO's points (2N) in m
    # With the multibody cable, its wrenches on the two clamps (ChainClampLoads), else None.
    cable_wrenches: OutputPort | None = None


def add_arms_and_dlo(builder: DiagramBuilder, config, params: DloParams, initial_points):
    """Add the physical side to `builder`: the plant of the directives with the arms at the
    initial shape's clamp poses, the clamp pose sensor, the DLO following it (also as SceneGraph
    geometry) and the joint-limit monitor; export `dlo_points`, `gripper_poses`,
    `joint_limit_status`, `query_object` and each arm's `*.state`. The arms' actuation is left
    to the caller (a simulated driver, or the LCM driver of the fake station).

    Args:
        config: the arms' settings (dlo_drake.plants.configs.ArmsConfig).
        params: the DLO.
        initial_points: (N, 2) in m.
    """
    multibody = config.dlo == "multibody"
    plant_config = MultibodyPlantConfig(time_step=config.time_step)
    if multibody:  # The cable's implicit bending joints and weld need SAP.
        plant_config.discrete_contact_approximation = "sap"
    plant, scene_graph = AddMultibodyPlant(plant_config, builder)
    load_directives(plant, config.directives, finalize=not multibody)
    if multibody:
        chain = add_arms_cable(plant, config.cable, params)
        plant.Finalize()
        finish_arms_cable(plant, scene_graph, config.cable, chain)
    arms = arm_models(plant)
    initial_poses = gripper_poses_from_points(initial_points)
    initial_positions = [
        initial_configuration(arm, initial_poses[3 * m : 3 * m + 3], config.clamp_height)
        for m, arm in enumerate(arms)
    ]
    for arm, q0 in zip(arms, initial_positions, strict=True):
        plant.SetDefaultPositions(arm.instance, q0)
        builder.ExportOutput(plant.get_state_output_port(arm.instance), f"{arm.name}.state")
    sensor = builder.AddNamedSystem(
        "clamp_pose_sensor", ClampPoseSensor(plant, tuple(arm.clamp_frame for arm in arms))
    )
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    points = np.asarray(initial_points, dtype=float)
    if multibody:
        dlo_points, settled = _add_chain_points(builder, plant, chain, config, params, points)
    else:
        dlo_points, settled = _add_follower(builder, sensor, arms, config, params, points)
        add_dlo_geometry(builder, scene_graph, params, dlo_points, config.clamp_height)
    monitor = builder.AddNamedSystem(
        "joint_limit_monitor",
        JointLimitMonitor(plant, [arm.instance for arm in arms], config.ik_period),
    )
    builder.Connect(plant.get_state_output_port(), monitor.GetInputPort("state"))
    builder.ExportOutput(dlo_points, "dlo_points")
    builder.ExportOutput(sensor.get_output_port(), "gripper_poses")
    builder.ExportOutput(monitor.get_output_port(), "joint_limit_status")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    wrenches = None
    if multibody:
        loads = builder.AddNamedSystem("cable_clamp_loads", ChainClampLoads(plant, chain))
        builder.Connect(plant.get_body_poses_output_port(), loads.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_reaction_forces_output_port(), loads.GetInputPort("reaction_forces")
        )
        wrenches = loads.get_output_port()
    return ArmsAndDlo(plant, scene_graph, arms, initial_positions, settled, dlo_points, wrenches)


def _add_follower(builder, sensor, arms, config, params, initial_points):
    """The mass-spring DLO following the measured clamp poses (the plant's default state);
    returns its points' port and its settled initial shape."""
    context = arms[0].clamp_frame.GetParentPlant().CreateDefaultContext()
    measured = np.concatenate(
        [planar_pose(arm.clamp_frame.CalcPoseInWorld(context)) for arm in arms]
    )
    model = MassSpringModel(params, max_iterations=1000)
    settled = model.equilibrium(measured, initial_points)
    follower = builder.AddNamedSystem("dlo", DloFollower(model, settled, config.dlo_period))
    builder.Connect(sensor.get_output_port(), follower.GetInputPort("gripper_poses"))
    return follower.get_output_port(), settled


def _add_chain_points(builder, plant, chain, config, params, initial_points):
    """Settle the multibody cable between the arms' initial clamp poses into the plant's default
    positions, hold its bending springs' rest and add its points; returns the points' port and
    the settled initial shape."""
    context = plant.CreateDefaultContext()
    clamps = [frame.CalcPoseInWorld(context) for frame in (chain.start_frame, chain.end_frame)]
    angles, settled = settle_arms_cable(config.cable, params, clamps, initial_points)
    for joint, angle in zip(chain.chain_joints, angles, strict=True):
        joint.set_default_angle(angle)
    points = builder.AddNamedSystem("dlo", ChainPoints(plant, chain, params, config.cable))
    builder.Connect(plant.get_body_poses_output_port(), points.GetInputPort("body_poses"))
    add_cable_model_instances_rest(builder, plant, chain)
    return points.GetOutputPort("dlo_points"), settled
