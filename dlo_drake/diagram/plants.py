"""The registered plants' adders (dlo_drake.registry): each adds its plant to the builder and
returns its `Plant` handles."""

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from dlo_drake.diagram.parts import ArmPorts, Plant, PlantCamera, PlantRequest
from dlo_drake.hardware.lcm_iiwa import IiwaLcmInterface
from dlo_drake.plants.arm_rig import require_reachable
from dlo_drake.plants.gripper_slip import Slip
from dlo_drake.plants.iiwa_station import CLAMP_HIDDEN_LENGTH, IiwaStation
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.plants.mass_spring_system import MassSpringPlant


def add_mass_spring(builder: DiagramBuilder, request: PlantRequest) -> Plant:
    """`!MassSpring`: the quasi-static mass-spring plant, with the scenario's gripper slips."""
    scenario = request.scenario
    slips = tuple(
        Slip(slip.time, slip.gripper, np.deg2rad(slip.angle_deg)) for slip in scenario.gripper_slips
    )
    plant = builder.AddNamedSystem(
        "plant",
        MassSpringPlant(
            scenario.plant_dlo_params(),
            request.initial_points,
            gripper_poses_from_points(request.initial_points),
            period=scenario.controller.period,
            slips=slips,
        ),
    )
    return Plant(
        command=plant.GetInputPort("gripper_velocity_command"),
        dlo_points=plant.GetOutputPort("dlo_points"),
        gripper_poses=plant.GetOutputPort("gripper_poses"),
        settled_initial_points=plant.settled_initial_points,
    )


def add_multibody_cable(builder: DiagramBuilder, request: PlantRequest) -> Plant:
    """`!MultibodyCable`: the cable as rigid links in a MultibodyPlant, on the table under
    gravity with friction, its ends clamped in two tools the command moves."""
    from dlo_drake.plants.multibody_cable import add_multibody_cable as add_cable

    scenario = request.scenario
    plant, settled = add_cable(
        builder,
        scenario.plant,
        scenario.plant_dlo_params(),
        request.initial_points,
        scenario.controller.period,
    )
    return Plant(
        command=plant.GetInputPort("gripper_velocity_command"),
        dlo_points=plant.GetOutputPort("dlo_points"),
        gripper_poses=plant.GetOutputPort("gripper_poses"),
        settled_initial_points=lambda: settled,
        dlo_height=0.5 * scenario.plant_dlo_params().diameter,
    )


def add_iiwa_sim(builder: DiagramBuilder, request: PlantRequest) -> Plant:
    """`!IiwaSim`: the two simulated iiwa arms' station, rendering the camera if there is one."""
    config = request.scenario.plant
    _require_desired_reach(request)
    station = IiwaStation(
        config, request.scenario.plant_dlo_params(), request.initial_points, request.camera
    )
    system = builder.AddNamedSystem("plant", station.diagram)
    camera = None
    if request.camera is not None:
        camera = PlantCamera(
            color_image=system.GetOutputPort("color_image"),
            calibration=station.camera_calibration(),
            spacing_px=station.camera_spacing_px(),
            start_offset=-CLAMP_HIDDEN_LENGTH,  # c_1 lies inside the red jaw.
        )
    return Plant(
        command=system.GetInputPort("gripper_velocity_command"),
        dlo_points=system.GetOutputPort("dlo_points"),
        gripper_poses=system.GetOutputPort("gripper_poses"),
        settled_initial_points=lambda: station.settled_initial_points,
        dlo_height=config.clamp_height,
        scene=system.GetOutputPort("query_object"),
        camera=camera,
        joint_limit_status=system.GetOutputPort("joint_limit_status"),
        set_initial_state=station.set_initial_state,
        arms=ArmPorts(
            config.directives,
            {name: system.GetOutputPort(f"{name}.joints") for name in station.arm_names},
        ),
    )


def add_iiwa_lcm(builder: DiagramBuilder, request: PlantRequest) -> Plant:
    """`!IiwaLcm`: the LCM interface to the two real arms (or the fake station). Its `connect`
    waits for both arms, a settled status clock, the drivers' start guard and the shape."""
    scenario = request.scenario
    _require_desired_reach(request)
    interface = IiwaLcmInterface(
        scenario.plant,
        scenario.dlo_params(),
        scenario.controller.max_linear_speed,
        scenario.controller.max_angular_speed,
        lcm=request.lcm,
    )
    system = builder.AddNamedSystem("plant", interface.diagram)
    return Plant(
        command=system.GetInputPort("gripper_velocity_command"),
        dlo_points=system.GetOutputPort("dlo_points"),
        shape_time=system.GetOutputPort("shape_time") if interface.timed_shapes else None,
        gripper_poses=system.GetOutputPort("gripper_poses"),
        settled_initial_points=lambda: interface.settled_initial_points,
        dlo_height=scenario.plant.clamp_height,
        fault=system.GetOutputPort("fault"),
        connect=interface.connect,
        set_initial_state=interface.set_initial_state,
        fault_message=interface.fault_message,
        lcm_link_counts=interface.link_counts,
        arms=ArmPorts(
            scenario.plant.directives,
            {name: system.GetOutputPort(f"{name}.joints") for name in interface.arm_names},
            tuple(system.GetOutputPort(name) for name in interface.safety_event_ports),
            {
                channel: system.GetOutputPort(name)
                for channel, name in interface.link_count_ports.items()
            },
        ),
    )


def _require_desired_reach(request: PlantRequest) -> None:
    """The arms must reach the desired shape's clamp poses: else a StationError now, not a run
    that tries for its whole budget."""
    if request.desired_points is not None:
        config = request.scenario.plant
        require_reachable(
            config.directives,
            gripper_poses_from_points(request.desired_points),
            config.clamp_height,
            "desired pose",
        )
