"""Wires the closed loop of a scenario into one Drake Diagram.

    plant.dlo_points ──▶ planner ──target_points, done──▶ controller ──velocity──▶ plant
    plant.gripper_poses ───────────────────────────────▶ controller

This is the only place that connects systems; the scenario decides which plant is used (the
mass-spring model or the two simulated iiwa arms): both have the same ports.
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from dlo_drake.control.controller import ShapeController
from dlo_drake.hardware.lcm_iiwa import IiwaLcmInterface
from dlo_drake.io.mcap_log import McapLogger
from dlo_drake.perception.camera import TopCamera, add_top_camera, centreline_height
from dlo_drake.perception.frame_faults import FrameFaultInjector, FrameFaults
from dlo_drake.perception.vfp_system import VfpShapeSource
from dlo_drake.planning.isg_system import IntermediaryShapePlanner
from dlo_drake.plants.feature_points import FeaturePoints
from dlo_drake.plants.gripper_slip import Slip
from dlo_drake.plants.iiwa_station import CLAMP_HIDDEN_LENGTH, IiwaStation
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.plants.mass_spring_system import MassSpringPlant
from dlo_drake.scenario import Camera, IiwaLcm, IiwaSim, Scenario
from dlo_drake.shapes import resample_by_arc_length
from dlo_drake.task import plant_initial_shape
from dlo_drake.viz.meshcat_viz import DloMeshcatVisualizer


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """The built diagram and the subsystems a run reads from."""

    diagram: Diagram
    plant: System  # MassSpringPlant, or the iiwa station's Diagram.
    truth: System  # Outputs the true dlo_points at the controller's N: the plant or its sampler.
    planner: IntermediaryShapePlanner
    controller: ShapeController
    initial_points: np.ndarray  # The commanded initial shape, (N, 2) in m.
    settled_initial_points: np.ndarray  # The equilibrium it settled to, (N, 2) in m.
    desired_points: np.ndarray  # (N, 2) in m.
    # Samples at every control tick, before its updates (what the controller saw at the tick).
    points_log: VectorLogSink  # dlo_points
    status_log: VectorLogSink  # plan_status [kappa, K, iterations]
    targets_log: VectorLogSink  # target_points
    poses_log: VectorLogSink  # gripper_poses
    commands_log: VectorLogSink  # gripper_velocity_command (held since the previous tick)
    solver_log: VectorLogSink  # solver_status
    station: IiwaStation | IiwaLcmInterface | None = None  # The arms, simulated or real.
    logger: McapLogger | None = None  # The run's MCAP log, when one is written.

    def set_initial_state(self, root_context) -> None:
        """Complete a new context's initial state (the arms' IK integrators); call once."""
        if self.station is not None:
            self.station.set_initial_state(self.plant.GetMyMutableContextFromRoot(root_context))


def build_diagram(
    scenario: Scenario,
    initial_points: np.ndarray,
    desired_points: np.ndarray,
    *,
    log_path: Path | None = None,
    meshcat: Meshcat | None = None,
) -> ClosedLoop:
    """Build the closed loop of `scenario` from its task shapes (see dlo_drake.task).

    Args:
        scenario: a validated scenario.
        initial_points, desired_points: (N, 2) shapes in m.
        log_path: write the run's MCAP log there (the file is created now).
        meshcat: draw the run live in this Meshcat (and the arms, when there are arms).
    """
    params = scenario.dlo_params()
    control = scenario.controller
    builder = DiagramBuilder()
    plant, station, settled = _add_plant(builder, scenario, initial_points)
    # The true shape at the controller's N points: the plant's, or its feature points when the
    # plant simulates the DLO with another number of masses (plant_dlo).
    truth = plant
    plant_params = scenario.plant_dlo_params()
    if plant_params.num_points != params.num_points:
        truth = builder.AddNamedSystem(
            "feature_points", FeaturePoints(plant_params.num_points, params.num_points)
        )
        builder.Connect(plant.GetOutputPort("dlo_points"), truth.GetInputPort("plant_dlo_points"))
        settled = resample_by_arc_length(settled, params.num_points)
    planner = builder.AddNamedSystem(
        "planner",
        IntermediaryShapePlanner(
            desired_points,
            step=scenario.isg.step,
            method=scenario.isg.method,
            pivot=scenario.isg.pivot,
            period=control.period,
            intermediary_tolerance=control.intermediary_tolerance,
            iterations_per_intermediary=control.iterations_per_intermediary,
            threshold=scenario.threshold(),
            budget_per_shape=control.budget_per_shape,
        ),
    )
    controller = builder.AddNamedSystem(
        "controller",
        ShapeController(
            num_points=params.num_points,
            segment_length=params.segment_length,
            period=control.period,
            max_linear_speed=control.max_linear_speed,
            max_angular_speed=control.max_angular_speed,
            cost=control.cost,
            solver=control.solver,
            rigidity_decay=control.rigidity_decay,
            broyden_rate=control.broyden_rate,
        ),
    )
    # What the loop sees: the true points, or the camera's VFP estimate of them.
    shape_source, camera_sensor = truth, None
    if isinstance(scenario.shape_source, Camera):
        shape_source, camera_sensor = _add_camera(
            builder, scenario.shape_source, params, plant_params, plant, station, control.period
        )
        builder.Connect(
            shape_source.GetOutputPort("shape_valid"), controller.GetInputPort("shape_valid")
        )
    builder.Connect(shape_source.GetOutputPort("dlo_points"), planner.GetInputPort("dlo_points"))
    builder.Connect(shape_source.GetOutputPort("dlo_points"), controller.GetInputPort("dlo_points"))
    builder.Connect(plant.GetOutputPort("gripper_poses"), controller.GetInputPort("gripper_poses"))
    builder.Connect(
        planner.GetOutputPort("target_points"), controller.GetInputPort("target_points")
    )
    builder.Connect(planner.GetOutputPort("done"), controller.GetInputPort("done"))
    builder.Connect(
        controller.GetOutputPort("gripper_velocity_command"),
        plant.GetInputPort("gripper_velocity_command"),
    )
    for system, port in (
        (shape_source, "dlo_points"),
        (plant, "gripper_poses"),
        (planner, "target_points"),
        (planner, "desired_points"),
        (planner, "done"),
        (planner, "plan_status"),
        (planner, "planned_shapes"),
        (controller, "gripper_velocity_command"),
        (controller, "solver_status"),
    ):
        builder.ExportOutput(system.GetOutputPort(port), port)
    if shape_source is not truth:
        builder.ExportOutput(truth.GetOutputPort("dlo_points"), "true_dlo_points")
    if isinstance(station, IiwaStation):
        builder.ExportOutput(plant.GetOutputPort("joint_limit_status"), "joint_limit_status")
    if isinstance(station, IiwaLcmInterface):
        builder.ExportOutput(plant.GetOutputPort("fault"), "fault")
    logger = None
    if log_path is not None:
        logger = builder.AddNamedSystem(
            "mcap_logger",
            McapLogger(
                log_path,
                num_points=params.num_points,
                period=control.period,
                scenario_yaml=yaml_dump_typed(scenario),
                camera=None if camera_sensor is None else shape_source.calibration,
            ),
        )
        sources = (shape_source, plant, planner, controller, camera_sensor)
        _connect_by_name(
            builder,
            [s for s in sources if s is not None],
            logger,
            {"true_dlo_points": truth.GetOutputPort("dlo_points")},
        )
    if meshcat is not None:
        visualizer = builder.AddNamedSystem(
            "dlo_visualizer",
            DloMeshcatVisualizer(
                meshcat,
                num_points=params.num_points,
                period=control.period,
                dlo_radius=0.5 * scenario.dlo.diameter,
                height=scenario.plant.clamp_height if station else 0.0,
                table=not isinstance(station, IiwaStation),
            ),
        )
        _connect_by_name(builder, (shape_source, plant, planner), visualizer)
        if isinstance(station, IiwaStation):
            MeshcatVisualizer.AddToBuilder(
                builder,
                plant.GetOutputPort("query_object"),
                meshcat,
                MeshcatVisualizerParams(publish_period=control.period / 10),
            )
    logs = {}
    for name, port in (
        ("points_log", shape_source.GetOutputPort("dlo_points")),
        ("status_log", planner.GetOutputPort("plan_status")),
        ("targets_log", planner.GetOutputPort("target_points")),
        ("poses_log", plant.GetOutputPort("gripper_poses")),
        ("commands_log", controller.GetOutputPort("gripper_velocity_command")),
        ("solver_log", controller.GetOutputPort("solver_status")),
    ):
        logs[name] = LogVectorOutput(port, builder, control.period)
        logs[name].set_name(name)
    diagram = builder.Build()
    diagram.set_name("dlo_shape_control")
    return ClosedLoop(
        diagram,
        plant,
        truth,
        planner,
        controller,
        initial_points,
        settled,
        desired_points,
        **logs,
        station=station,
        logger=logger,
    )


def _add_plant(builder: DiagramBuilder, scenario: Scenario, initial_points: np.ndarray):
    """The scenario's plant, its station (arms) if any, and the settled initial shape (in the
    plant's number of points)."""
    control = scenario.controller
    params = scenario.dlo_params()
    plant_params = scenario.plant_dlo_params()
    if plant_params != params:
        initial_points = plant_initial_shape(scenario)
    if isinstance(scenario.plant, IiwaSim):
        camera = scenario.shape_source
        station = IiwaStation(
            scenario.plant,
            plant_params,
            initial_points,
            camera=TopCamera.from_config(camera) if isinstance(camera, Camera) else None,
        )
    elif isinstance(scenario.plant, IiwaLcm):  # Waits for both arms and the shape.
        station = IiwaLcmInterface(
            scenario.plant, params, control.max_linear_speed, control.max_angular_speed
        )
    else:
        slips = tuple(
            Slip(slip.time, slip.gripper, np.deg2rad(slip.angle_deg))
            for slip in scenario.gripper_slips
        )
        plant = MassSpringPlant(
            plant_params,
            initial_points,
            gripper_poses_from_points(initial_points),
            period=control.period,
            slips=slips,
        )
        builder.AddNamedSystem("plant", plant)
        return plant, None, plant.settled_initial_points()
    plant = builder.AddNamedSystem("plant", station.diagram)
    return plant, station, station.settled_initial_points


def _add_camera(
    builder: DiagramBuilder,
    config: Camera,
    params,
    plant_params,
    plant,
    station,
    period: float,
) -> tuple[VfpShapeSource, System]:
    """The simulated camera's frames of the plant's DLO (`plant_params`: the DLO as it is),
    the faults injected into them if any, and the VFP on them (`params`: the DLO as the
    controller assumes it). With the simulated arms the station renders its whole scene; with
    the mass-spring plant a scene of the table, the DLO and a marker disk is added. Returns the
    VFP and the system whose ``color_image`` it sees."""
    if isinstance(station, IiwaStation):
        frames = plant  # The station exports its camera's color_image.
        calibration = station.camera_calibration()
        spacing_px = station.camera_spacing_px()
        start_offset = -CLAMP_HIDDEN_LENGTH  # c_1 lies inside the red jaw.
    else:
        camera = TopCamera.from_config(config)
        frames = add_top_camera(
            builder,
            camera,
            plant_params,
            plant.GetOutputPort("dlo_points"),
            plant.GetOutputPort("gripper_poses"),
        )
        calibration = camera.calibration(centreline_height(plant_params))
        spacing_px = calibration.spacing_px(params.segment_length, config.center)
        start_offset = 0.5 * params.diameter  # The capsule's end cap shows before c_1.
    if config.faults != FrameFaults():
        injector = builder.AddNamedSystem(
            "frame_faults",
            FrameFaultInjector(
                config.faults,
                calibration,
                plant_params.num_points,
                period,
                config.marker_radius,
                plant_params.diameter,
            ),
        )
        builder.Connect(frames.GetOutputPort("color_image"), injector.GetInputPort("color_image"))
        builder.Connect(plant.GetOutputPort("dlo_points"), injector.GetInputPort("dlo_points"))
        frames = injector
    vfp = builder.AddNamedSystem(
        "vfp",
        VfpShapeSource(
            calibration,
            params.num_points,
            params.segment_length,
            spacing_px,
            start_offset=start_offset,
            period=period,
            config=config.vfp,
        ),
    )
    builder.Connect(frames.GetOutputPort("color_image"), vfp.GetInputPort("color_image"))
    return vfp, frames


def _connect_by_name(builder: DiagramBuilder, sources, sink, named=None) -> None:
    """Connect each input port of `sink` to the output port `named[name]`, or else to the
    output port of the same name of the first source that has one."""
    named = named or {}
    for index in range(sink.num_input_ports()):
        name = sink.get_input_port(index).get_name()
        if name in named:
            output = named[name]
        else:
            output = next(s for s in sources if s.HasOutputPort(name)).GetOutputPort(name)
        builder.Connect(output, sink.get_input_port(index))
