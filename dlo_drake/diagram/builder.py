"""Builds the closed loop of a scenario into one Drake Diagram.

    plant.dlo_points ──▶ shape source ──▶ planner ──target_points, done──▶ controller ──▶ plant
    plant.gripper_poses ───────────────────────────────────────────────────▶ controller

The steps, as in Drake's `examples/hardware_sim`: the plant, the shape source, the planner and
the controller, the loop's connections and exported ports, the logs (with the arms, when the
plant has them), the visualization. The
scenario decides which plant and shape source (dlo_drake.registry); they all have the same
ports, so the rest of the loop never asks which one it has.
"""

import copy
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput

from dlo_drake import registry
from dlo_drake.control.controller import ShapeController
from dlo_drake.diagram.closed_loop import ClosedLoop
from dlo_drake.diagram.parts import ArmPorts, Plant, PlantRequest, ShapeSource, ShapeSourceRequest
from dlo_drake.io.arm_logger import ArmLogger
from dlo_drake.io.mcap_log import McapLogger
from dlo_drake.planning.isg_system import IntermediaryShapePlanner
from dlo_drake.plants.feature_points import FeaturePoints
from dlo_drake.scenario import Scenario
from dlo_drake.viz.meshcat_viz import DloMeshcatVisualizer


def build_diagram(
    scenario: Scenario,
    initial_points: np.ndarray,
    desired_points: np.ndarray,
    *,
    plant_initial_points: np.ndarray | None = None,
    log_path: Path | None = None,
    meshcat: Meshcat | None = None,
) -> ClosedLoop:
    """Build the closed loop of `scenario` from its task shapes (see dlo_drake.task).

    Args:
        scenario: a validated scenario.
        initial_points, desired_points: (N, 2) shapes in m.
        plant_initial_points: the initial shape made for the plant's DLO when `plant_dlo`
            differs from `dlo` (dlo_drake.task.plant_initial_shape), (N', 2) in m; None when it
            does not (the plant then starts from `initial_points`).
        log_path: write the run's MCAP log there (the file is created now).
        meshcat: draw the run live in this Meshcat (and the arms, when there are arms).

    Raises:
        ValueError: `plant_dlo` differs from `dlo` and no `plant_initial_points` is given.
    """
    if plant_initial_points is None:
        if scenario.plant_dlo_params() != scenario.dlo_params():
            raise ValueError("build_diagram: plant_dlo differs from dlo: give plant_initial_points")
        plant_initial_points = initial_points
    builder = DiagramBuilder()
    source_type = registry.shape_source_type(scenario.shape_source)
    camera = scenario.shape_source if source_type.renders else None
    plant_type = registry.plant_type(scenario.plant)
    request = PlantRequest(
        scenario,
        np.asarray(plant_initial_points, dtype=float),
        camera,
        lcm=_add_lcm_bus(builder, scenario) if plant_type.lcm else None,
        desired_points=np.asarray(desired_points, dtype=float),
    )
    plant = registry.adder(plant_type)(builder, request)
    true_points = _add_true_points(builder, scenario, plant)
    source = registry.adder(source_type)(builder, ShapeSourceRequest(scenario, plant, true_points))
    planner, controller = _add_planner_and_controller(
        builder, scenario, desired_points, timed_shapes=source.shape_time is not None
    )
    _connect_loop(builder, plant, source, planner, controller)
    ports = _loop_ports(plant, source, planner, controller, true_points)
    _export_ports(builder, ports, plant, source)
    logger = None
    if log_path is not None:
        logger = _add_mcap_logger(builder, scenario, log_path, ports, source)
        if plant.arms is not None:
            _add_arm_logger(builder, logger, plant.arms)
    if meshcat is not None:
        _add_visualization(builder, scenario, meshcat, ports, plant)
    logs = _add_tick_logs(builder, scenario.controller.period, ports)
    diagram = builder.Build()
    diagram.set_name("dlo_shape_control")
    return ClosedLoop(
        diagram=diagram,
        plant=plant,
        shape_source=source,
        planner=planner,
        controller=controller,
        true_points=true_points,
        initial_points=initial_points,
        desired_points=desired_points,
        simulator_config=_simulator_config(scenario, plant_type),
        logger=logger,
        **logs,
    )


def _simulator_config(scenario: Scenario, plant_type: registry.PlantType) -> SimulatorConfig:
    """The scenario's simulator settings; real arms run at real time (the robots' clock is the
    wall's)."""
    config = copy.copy(scenario.simulator_config)
    if plant_type.wall_clock:
        config.target_realtime_rate = 1.0
    return config


def _add_lcm_bus(builder: DiagramBuilder, scenario: Scenario) -> DrakeLcmInterface:
    """The plant's LCM bus: one DrakeLcm of its params, for the plant's publishers.

    Not Drake's ApplyLcmBusConfig: its LcmInterfaceSystem pumps the bus at every simulator
    step, and this bus has no subscriptions (the LCM links receive on their own), so pumping
    would only read and drop every status, shape and frame packet on the group."""
    return DrakeLcm(scenario.plant_lcm_bus())


def _add_true_points(builder: DiagramBuilder, scenario: Scenario, plant: Plant) -> OutputPort:
    """The true shape at the controller's N points: the plant's, or its feature points when the
    plant simulates the DLO with another number of masses (plant_dlo)."""
    plant_n, n = scenario.plant_dlo_params().num_points, scenario.dlo_params().num_points
    if plant_n == n:
        return plant.dlo_points
    sampler = builder.AddNamedSystem("feature_points", FeaturePoints(plant_n, n))
    builder.Connect(plant.dlo_points, sampler.GetInputPort("plant_dlo_points"))
    return sampler.GetOutputPort("dlo_points")


def _add_planner_and_controller(
    builder: DiagramBuilder, scenario: Scenario, desired_points: np.ndarray, timed_shapes: bool
) -> tuple[IntermediaryShapePlanner, ShapeController]:
    """The ISG planner and the OCP shape controller of the scenario (compensating the shapes'
    latency when they come with their time and the scenario asks for it)."""
    params, control = scenario.dlo_params(), scenario.controller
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
            stop=control.stop,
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
            max_separation_m=control.max_separation * params.length,
            compensate_latency=timed_shapes and control.compensate_latency,
        ),
    )
    return planner, controller


def _connect_loop(builder, plant: Plant, source: ShapeSource, planner, controller) -> None:
    """Close the loop: shape source -> planner -> controller -> plant."""
    if source.shape_valid is not None:
        builder.Connect(source.shape_valid, controller.GetInputPort("shape_valid"))
    if controller.HasInputPort("shape_time"):
        builder.Connect(source.shape_time, controller.GetInputPort("shape_time"))
    builder.Connect(source.dlo_points, planner.GetInputPort("dlo_points"))
    builder.Connect(source.dlo_points, controller.GetInputPort("dlo_points"))
    builder.Connect(plant.gripper_poses, controller.GetInputPort("gripper_poses"))
    for name in ("target_points", "done"):
        builder.Connect(planner.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(controller.GetOutputPort("gripper_velocity_command"), plant.command)


def _loop_ports(plant: Plant, source: ShapeSource, planner, controller, true_points) -> dict:
    """{name: output port} of the loop's signals, named as the architecture's ports."""
    ports = {
        "dlo_points": source.dlo_points,
        "gripper_poses": plant.gripper_poses,
        "true_dlo_points": true_points,
    }
    for name in ("target_points", "desired_points", "done", "plan_status", "planned_shapes"):
        ports[name] = planner.GetOutputPort(name)
    for name in ("gripper_velocity_command", "solver_status"):
        ports[name] = controller.GetOutputPort(name)
    if source.shape_valid is not None:
        ports["shape_valid"] = source.shape_valid
    if source.color_image is not None:
        ports["color_image"] = source.color_image
    return ports


def _export_ports(builder: DiagramBuilder, ports: dict, plant: Plant, source: ShapeSource):
    """Export the loop's ports (the same names for every plant), plus the true points when the
    loop sees an estimate of them and the plant's joint-limit status and fault, when it has
    them."""
    names = [
        "dlo_points",
        "gripper_poses",
        "target_points",
        "desired_points",
        "done",
        "plan_status",
        "planned_shapes",
        "gripper_velocity_command",
        "solver_status",
    ]
    for name in names:
        builder.ExportOutput(ports[name], name)
    if not _same_port(source.dlo_points, ports["true_dlo_points"]):
        builder.ExportOutput(ports["true_dlo_points"], "true_dlo_points")
    if plant.joint_limit_status is not None:
        builder.ExportOutput(plant.joint_limit_status, "joint_limit_status")
    if plant.fault is not None:
        builder.ExportOutput(plant.fault, "fault")


def _add_mcap_logger(builder, scenario: Scenario, path: Path, ports: dict, source: ShapeSource):
    """The run's MCAP log of the loop's ports (and of the camera's frames, with a camera)."""
    logger = builder.AddNamedSystem(
        "mcap_logger",
        McapLogger(
            path,
            num_points=scenario.dlo.num_points,
            period=scenario.controller.period,
            scenario_yaml=yaml_dump_typed(scenario),
            camera=source.calibration,
        ),
    )
    _connect_inputs(builder, ports, logger)
    return logger


def _add_arm_logger(builder, logger: McapLogger, arms: ArmPorts) -> ArmLogger:
    """The arms in the run's MCAP log: joints, links, safety events and LCM link counts."""
    arm_logger = builder.AddNamedSystem(
        "arm_logger",
        ArmLogger(
            logger.writer,
            arms.directives,
            list(arms.joints),
            num_safety_sources=len(arms.safety_events),
            link_channels=tuple(arms.link_counts),
        ),
    )
    for name, port in arms.joints.items():
        builder.Connect(port, arm_logger.GetInputPort(f"{name}.joints"))
    for index, port in enumerate(arms.safety_events):
        builder.Connect(port, arm_logger.GetInputPort(f"safety_events_{index}"))
    for channel, port in arms.link_counts.items():
        builder.Connect(port, arm_logger.GetInputPort(f"{channel}.counts"))
    return arm_logger


def _add_visualization(builder, scenario: Scenario, meshcat: Meshcat, ports, plant: Plant):
    """The DLO, target and desired shapes in Meshcat, and the plant's scene when it has one."""
    period = scenario.controller.period
    visualizer = builder.AddNamedSystem(
        "dlo_visualizer",
        DloMeshcatVisualizer(
            meshcat,
            num_points=scenario.dlo.num_points,
            period=period,
            dlo_radius=0.5 * scenario.dlo.diameter,
            height=plant.dlo_height,
            table=plant.scene is None,
        ),
    )
    _connect_inputs(builder, ports, visualizer)
    if plant.scene is not None:
        MeshcatVisualizer.AddToBuilder(
            builder, plant.scene, meshcat, MeshcatVisualizerParams(publish_period=period / 10)
        )


def _add_tick_logs(builder: DiagramBuilder, period: float, ports: dict) -> dict:
    """A VectorLogSink per signal the run's record needs, sampled at every control tick."""
    logs = {}
    for name, port in (
        ("points_log", "dlo_points"),
        ("status_log", "plan_status"),
        ("targets_log", "target_points"),
        ("poses_log", "gripper_poses"),
        ("commands_log", "gripper_velocity_command"),
        ("solver_log", "solver_status"),
    ):
        logs[name] = LogVectorOutput(ports[port], builder, period)
        logs[name].set_name(name)
    return logs


def _same_port(a: OutputPort, b: OutputPort) -> bool:
    return a.get_system() is b.get_system() and a.get_index() == b.get_index()


def _connect_inputs(builder: DiagramBuilder, ports: dict, sink) -> None:
    """Connect each input port of `sink` to the loop's port of the same name."""
    for index in range(sink.num_input_ports()):
        port = sink.get_input_port(index)
        builder.Connect(ports[port.get_name()], port)
