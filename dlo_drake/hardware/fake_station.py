"""A stand-in for the two robots that speaks their LCM protocol (`dlo-drake fake-station`).

Both arms in a MultibodyPlant, each under Drake's `SimIiwaDriver` (the robot's position
control), behind an emulation of drake-iiwa-driver's `kuka_driver.cc`
(dlo_drake.hardware.kuka_driver_emulator: its clock-sync stamps, start-command guard, entry
hold, joint-limit clamp, external-torque stop and telemetry): a driver per arm on
IIWA_STATUS<suffix> / IIWA_COMMAND<suffix> / IIWA_STATUS_TELEMETRY<suffix>, or one for both
(`driver_num_robots: 2`, as `--num_robots 2`), status every 5 ms. The mass-spring DLO follows
the tools, pulls on them (dlo_drake.hardware.tool_loads: a load in the reported external
torques, with an optional push on one tool, also on the plant), and its true points go out on
the shape channel as drake.lcmt_scope; with `dlo: multibody` the cable is a chain of links in
the plant, welded to the tools, and its real pull is in the reported torques. It runs paced at
real time (or faster) until stopped, or until a driver aborts (`DriverAbort`, as the real
driver's process would).

With a camera (`CameraFeed`) the station stands in for the camera too: frames of its whole
scene go out as JPEG lcmt_image_array (dlo_drake.hardware.station_camera, rendered in a process
of their own so that the status keeps its 200 Hz), and the true points are NOT published on the
shape channel: a camera process (`dlo-drake camera-shapes ... --source lcm:DLO_CAMERA`) finds
them in the frames, as with real arms. `truth_channel` publishes the true points elsewhere, to
measure that process's error.
"""

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaDriver, SimIiwaDriver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus

from dlo_drake import stop
from dlo_drake.dlo import DloParams
from dlo_drake.hardware.kuka_driver_emulator import DriverBehaviour, KukaDriverEmulator
from dlo_drake.hardware.lcm_io import DloPointsPublisher
from dlo_drake.hardware.station_camera import CameraFeed, CameraStats, StationCamera
from dlo_drake.hardware.tool_loads import ToolLoads, ToolPush
from dlo_drake.plants.iiwa_station import add_arms_and_dlo
from dlo_drake.plants.mass_spring import MassSpringModel

STATUS, COMMAND, TELEMETRY = "IIWA_STATUS", "IIWA_COMMAND", "IIWA_STATUS_TELEMETRY"
DRIVER_OUTPUTS = (
    "position_measured",
    "velocity_estimated",
    "position_commanded",
    "torque_measured",
    "torque_commanded",
)


class FakeStation:
    """The fake station's Diagram and Simulator (and its camera process, with a camera).

    Use it in a ``with`` block (or call `close`) when it has a camera.

    Args:
        config: the scenario's IiwaLcm settings (URL, channels, the simulation's time step).
        params: the DLO.
        initial_points: the initial shape (N, 2) in m: the arms start clamping its ends.
        camera: the camera's frames to publish, or None (then the true points go on the shape
            channel).
        truth_channel: with a camera, also publish the true points on this channel (None: not
            at all).
        behaviour: which of the real driver's behaviours the drivers follow (None: all).
        push: a push on one tool, or None.
        realtime_rate: the station's pace, x real time (0: as fast as possible).
        lcm_url: the LCM URL of the arms' bus (the scenario's `plant_lcm_bus().lcm_url`).

    Raises:
        ValueError: a truth channel without a camera, or the shape channel as truth channel.
    """

    def __init__(
        self,
        config,
        params: DloParams,
        initial_points: np.ndarray,
        camera: CameraFeed | None = None,
        truth_channel: str | None = None,
        behaviour: DriverBehaviour | None = None,
        push: ToolPush | None = None,
        *,
        realtime_rate: float = 1.0,
        lcm_url: str,
    ):
        if truth_channel is not None and camera is None:
            raise ValueError("a truth channel needs a camera (without one the truth is the shape)")
        if truth_channel == config.shape_channel:
            raise ValueError(
                f"the truth channel must differ from the shape channel {config.shape_channel!r}"
                " (the camera process publishes there)"
            )
        self._config = config
        builder = DiagramBuilder()
        arms_and_dlo = add_arms_and_dlo(builder, config, params, initial_points)
        plant, arms = arms_and_dlo.plant, arms_and_dlo.arms
        physical_cable = arms_and_dlo.cable_wrenches is not None
        model = None if physical_cable else MassSpringModel(params)
        loads = builder.AddNamedSystem("tool_loads", ToolLoads(plant, arms, model, push))
        builder.Connect(plant.get_state_output_port(), loads.GetInputPort("plant_state"))
        if physical_cable:
            builder.Connect(arms_and_dlo.cable_wrenches, loads.GetInputPort("cable_wrenches"))
        else:
            builder.Connect(arms_and_dlo.dlo_points, loads.GetInputPort("dlo_points"))
        if push is not None:  # Else no load on the plant: spare its every step the port.
            builder.Connect(
                loads.GetOutputPort("applied_spatial_force"),
                plant.get_applied_spatial_force_input_port(),
            )
        lcm = DrakeLcm(lcm_url)
        self.lcm = lcm  # The drivers' bus (with memq://, the only one that reaches them).
        behaviour = behaviour or DriverBehaviour()
        if config.driver_num_robots == 2:  # One driver for both arms (--num_robots 2).
            groups = [(config.shared_channel_suffix, [0, 1])]
        else:
            groups = [(config.left_channel_suffix, [0]), (config.right_channel_suffix, [1])]
        self.drivers = []
        for suffix, members in groups:
            driver = builder.AddNamedSystem(
                f"driver{suffix}",
                KukaDriverEmulator(
                    lcm,
                    (STATUS + suffix, COMMAND + suffix, TELEMETRY + suffix),
                    [arms[m].name for m in members],
                    [arms_and_dlo.initial_positions[m] for m in members],
                    behaviour,
                    f"driver of {STATUS + suffix}",
                    config.ik_period,
                ),
            )
            for m in members:
                arm = arms[m]
                sim_driver = SimIiwaDriver.AddToBuilder(
                    builder,
                    plant,
                    arm.instance,
                    IiwaDriver(control_mode="position_only"),
                    arm.controller_plant,
                )
                sim_driver.set_name(f"{arm.name}.sim_driver")
                builder.Connect(
                    driver.GetOutputPort(f"{arm.name}.position"),
                    sim_driver.GetInputPort("position"),
                )
                for port in DRIVER_OUTPUTS:
                    builder.Connect(
                        sim_driver.GetOutputPort(port),
                        driver.GetInputPort(f"{arm.name}.{port}"),
                    )
                builder.Connect(
                    sim_driver.GetOutputPort("torque_external"),
                    loads.GetInputPort(f"{arm.name}.contact_torque"),
                )
                builder.Connect(
                    loads.GetOutputPort(f"{arm.name}.torque_external"),
                    driver.GetInputPort(f"{arm.name}.torque_external"),
                )
            self.drivers.append(driver)
        points_channel = config.shape_channel if camera is None else truth_channel
        if points_channel is not None:
            publisher = builder.AddNamedSystem(
                "dlo_points_publisher",
                DloPointsPublisher(lcm_url, points_channel, params.num_points, config.dlo_period),
            )
            builder.Connect(arms_and_dlo.dlo_points, publisher.get_input_port())
        self.camera = None
        if camera is not None:
            plant = arms_and_dlo.plant
            self.camera = StationCamera(
                camera,
                lcm_url,
                config.directives,
                params,
                config.clamp_height,
                plant.num_positions(),
            )
            writer = builder.AddNamedSystem(
                "camera_snapshot",
                self.camera.snapshot_writer(plant.num_multibody_states()),
            )
            builder.Connect(plant.get_state_output_port(), writer.GetInputPort("plant_state"))
            builder.Connect(arms_and_dlo.dlo_points, writer.GetInputPort("dlo_points"))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.simulator.set_monitor(
            lambda context: (
                EventStatus.ReachedTermination(self.diagram, "stop requested")
                if stop.requested()
                else EventStatus.Succeeded()
            )
        )
        self.simulator.Initialize()  # Writes the first snapshot, for the camera to render.
        if self.camera is not None:
            self.camera.start()

    def camera_stats(self) -> CameraStats | None:
        """What the camera process did so far, or None without a camera."""
        return None if self.camera is None else self.camera.stats()

    def run(self, duration: float = float("inf")) -> float:
        """Simulate until `duration` s of simulated time or until interrupted; returns the time
        reached."""
        with stop.running():
            self.simulator.AdvanceTo(duration)
        return self.simulator.get_context().get_time()

    def close(self) -> None:
        """End the camera process, if any (idempotent)."""
        if self.camera is not None:
            self.camera.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
