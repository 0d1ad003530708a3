"""The two real iiwa arms over LCM (`plant: !IiwaLcm {...}`), drake-iiwa-driver protocol.

Per arm: status `IIWA_STATUS<suffix>` in (drake.lcmt_iiwa_status), command
`IIWA_COMMAND<suffix>` out (position mode, Drake's `IiwaCommandSender`, every 5 ms like the
200 Hz status). The status is decoded and validated in Python (`lcm_io.LcmMessageInput`,
`IiwaStatusDecoder`) rather than by Drake's `IiwaStatusReceiver`, which throws on a status of
the wrong size: here a status that does not decode, has the wrong size, holds positions outside
the joint limits, is a duplicate or older than the last one used, or jumps further than the
velocity limits allow, is ignored and counted, and never reaches the controller; when no usable
status arrives for `status_timeout` the watchdog stops the arms. The DLO points come from the
shape channel (drake.lcmt_scope, see lcm_io), stamped by default with their frames' capture time
(`shape_stamps`): then exported with it as ``shape_time`` (s on this diagram's clock), so that the
controller predicts the shape now from a late one, and ignored when stale. Clamp poses are computed
from the measured joint positions by forward kinematics on the project's model; the same
differential IK as the simulated arms turns gripper commands into joint commands, and the safety
module sits between (dlo_drake.hardware.safety). The interface exports the simulated plants' ports
(`gripper_velocity_command` in, `dlo_points`, `gripper_poses` out) plus `fault` (and
`shape_time`).

Layouts: a drake-iiwa-driver per arm (`driver_num_robots: 1`, channels with the left and
right suffixes), or one driver run with `--num_robots 2` for both arms (`driver_num_robots: 2`:
one status and one command channel, `IIWA_STATUS<shared_channel_suffix>`, 14 joints, the left
arm's first; kuka_driver.cc's `KukaLCMClient` copies robot i's joints at offset 7 i).

Start-up: constructing `IiwaLcmInterface(...)` builds the Diagram and subscribes, without
waiting; `connect()` then blocks until every link speaks (clear error naming a silent channel
after `startup_timeout`), before the simulation starts. It follows kuka_driver.cc:
- a status stamped `utime = -1` (`TimeSyncFilter::to_host` before `sync_(200)` measurements)
  is "not synchronized": ignored, never a duplicate; the status stream must then settle on the
  driver's host-time stamps (three consistent statuses in a row);
- no command goes out within `start_command_guard + start_command_margin` of the first status
  this process heard (`KukaLCMClient::HandleCommandMessage` throws "First command received
  within guard time" while `--start_command_guard` runs, which starts at the driver's first
  status: ours can only be later), whichever process started first.
`set_initial_state` then starts every integrator and the first command at the measured
positions: no jump.
"""

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_scope
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcmInterface
from pydrake.manipulation import IiwaCommandSender, IiwaControlMode
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem
from pydrake.systems.primitives import Multiplexer

from dlo_drake.dlo import DloParams
from dlo_drake.hardware.command_timing import CommandTimingRecorder
from dlo_drake.hardware.lcm_io import (
    LcmMessageInput,
    dlo_points_problem,
    iiwa_status_problem,
    joint_motion_problem,
    wait_for_streams,
)
from dlo_drake.hardware.message_stream import Problem
from dlo_drake.hardware.safety import (
    GripperCommandSafety,
    GripperLimits,
    JointCommandSafety,
    LinkWatchdog,
)
from dlo_drake.hardware.shape_stamps import CLOCK_TOLERANCE_S, capture_age_problem
from dlo_drake.plants.arm_command_path import ArmCommandPath
from dlo_drake.plants.arm_rig import ArmModel, arm_models, load_directives
from dlo_drake.plants.clamp_pose_sensor import planar_pose

STATUS = "IIWA_STATUS"
COMMAND = "IIWA_COMMAND"


class JointClampPoseSensor(LeafSystem):
    """Planar gripper poses [x1, y1, phi1, x2, y2, phi2] from the two arms' joint positions by
    forward kinematics of their controller plants.

    .. pydrake_system::

        name: JointClampPoseSensor
        input_ports:
        - iiwa_left.position
        - iiwa_right.position
        output_ports:
        - gripper_poses
    """

    def __init__(self, arms: list[ArmModel]):
        super().__init__()
        self._arms = arms
        self._contexts = [arm.controller_plant.CreateDefaultContext() for arm in arms]
        self._ports = [
            self.DeclareVectorInputPort(
                f"{arm.name}.position", arm.controller_plant.num_positions()
            )
            for arm in arms
        ]
        self.DeclareVectorOutputPort("gripper_poses", 6, self._calc)

    def poses(self, positions: list[np.ndarray]) -> np.ndarray:
        """The planar poses for the joint positions of both arms (rad)."""
        result = []
        for arm, context, q in zip(self._arms, self._contexts, positions, strict=True):
            arm.controller_plant.SetPositions(context, q)
            result.append(planar_pose(arm.controller_clamp_frame.CalcPoseInWorld(context)))
        return np.concatenate(result)

    def _calc(self, context, output):
        output.SetFromVector(self.poses([port.Eval(context) for port in self._ports]))


class IiwaStatusDecoder(LeafSystem):
    """``position_measured`` and ``velocity_estimated`` (7 each, rad and rad/s) of one arm in the
    latest valid lcmt_iiwa_status: joints ``offset .. offset + 6`` (offset 7 for the second arm
    of a `--num_robots 2` driver); ``joints`` (35) the status's position measured and
    commanded, velocity estimated, torque measured and external (rad, rad/s, N m), 7 each (NaN
    for a field the status lacks)."""

    def __init__(self, offset: int = 0):
        super().__init__()
        self._message = self.DeclareAbstractInputPort(
            "message", AbstractValue.Make(lcmt_iiwa_status())
        )
        for name, field in (
            ("position_measured", "joint_position_measured"),
            ("velocity_estimated", "joint_velocity_estimated"),
        ):
            self.DeclareVectorOutputPort(
                name,
                7,
                lambda context, output, field=field: output.SetFromVector(
                    getattr(self._message.Eval(context), field)[offset : offset + 7]
                ),
            )
        self.DeclareVectorOutputPort(
            "joints",
            35,
            lambda context, output: output.SetFromVector(
                status_joints(self._message.Eval(context), offset)
            ),
        )


_STATUS_FIELDS = (
    "joint_position_measured",
    "joint_position_commanded",
    "joint_velocity_estimated",
    "joint_torque_measured",
    "joint_torque_external",
)


def status_joints(status: lcmt_iiwa_status, offset: int = 0) -> np.ndarray:
    """(35,) one arm's [position measured, position commanded, velocity estimated, torque
    measured, torque external] (7 each: rad, rad/s, N m) of a status, joints offset..offset+6;
    NaN where the status has no such values."""
    rows = np.full((5, 7), np.nan)
    for row, field in zip(rows, _STATUS_FIELDS, strict=True):
        values = np.asarray(getattr(status, field), dtype=float)[offset : offset + 7]
        row[: len(values)] = values
    return rows.reshape(-1)


class DloPointsDecoder(LeafSystem):
    """``dlo_points`` (2N, m) from the shape channel's latest lcmt_scope message."""

    def __init__(self, num_points: int):
        super().__init__()
        self._message = self.DeclareAbstractInputPort("message", AbstractValue.Make(lcmt_scope()))
        self.DeclareVectorOutputPort(
            "dlo_points",
            2 * num_points,
            lambda context, output: output.SetFromVector(self._message.Eval(context).value),
        )


class IiwaLcmInterface:
    """Builds the LCM interface Diagram to the two arms; see the module docstring.

    Construction does not wait for the network; call `connect()` before simulating.

    Attributes:
        diagram: the interface Diagram.
        measured_positions: each arm's joint positions (rad) at `connect()`.
        measured_poses: the planar gripper poses (6) at `connect()`, m and rad.
        settled_initial_points: (N, 2) m, the first shape received: NaN until `connect()`
            fills this same array.
        command_timing: the CommandTimingRecorder of every command sent (its `samples()`).

    Args:
        config: the scenario's IiwaLcm settings.
        params: the DLO.
        max_linear_speed, max_angular_speed: the controller's limits (m/s, rad/s), enforced
            again by the safety layer.
        lcm: the arms' LCM bus (the commands go out on it; the links listen on its URL).
    """

    def __init__(
        self,
        config,
        params: DloParams,
        max_linear_speed: float,
        max_angular_speed: float,
        *,
        lcm: DrakeLcmInterface,
    ):
        self._config = config
        lcm_url = lcm.get_lcm_url()
        kinematics = MultibodyPlant(0.0)
        load_directives(kinematics, config.directives)
        self._arms = arm_models(kinematics)
        period = config.ik_period
        builder = DiagramBuilder()
        if config.driver_num_robots == 2:  # One driver, one channel pair, 14 joints.
            suffixes = (config.shared_channel_suffix,)
            self._status_inputs = [
                builder.AddNamedSystem(
                    "status_input", _status_input(config, lcm_url, STATUS + suffixes[0], self._arms)
                )
            ]
        else:
            suffixes = (config.left_channel_suffix, config.right_channel_suffix)
            self._status_inputs = [
                builder.AddNamedSystem(
                    f"{arm.name}.status_input",
                    _status_input(config, lcm_url, STATUS + suffix, [arm]),
                )
                for arm, suffix in zip(self._arms, suffixes, strict=True)
            ]
        self._shape_input = builder.AddNamedSystem(
            "shape_input",
            LcmMessageInput(
                lcm_url,
                config.shape_channel,
                lcmt_scope,
                lambda message: _shape_problem(message, params.num_points, config),
                period,
                clock_slack=_shape_clock_slack(config),
            ),
        )
        self._first_links = None
        self.measured_positions = [arm.default_positions.copy() for arm in self._arms]
        self.settled_initial_points = np.full((params.num_points, 2), np.nan)

        sensor = builder.AddNamedSystem("clamp_pose_sensor", JointClampPoseSensor(self._arms))
        self._sensor = sensor
        self.measured_poses = sensor.poses(self.measured_positions)
        decoder = builder.AddNamedSystem("shape_decoder", DloPointsDecoder(params.num_points))
        builder.Connect(self._shape_input.GetOutputPort("message"), decoder.get_input_port())
        limits = GripperLimits(
            max_linear_speed=max_linear_speed,
            max_angular_speed=max_angular_speed,
            workspace=tuple(config.workspace),
            max_gripper_distance=config.max_gripper_distance_fraction * params.length,
        )
        gripper_safety = builder.AddNamedSystem(
            "gripper_safety", GripperCommandSafety(limits, period)
        )
        self._gripper_safety = gripper_safety
        safe_command = gripper_safety.GetOutputPort("safe_gripper_velocity_command")
        builder.Connect(sensor.get_output_port(), gripper_safety.GetInputPort("gripper_poses"))
        # The IK's nominal posture is the measured one, set by connect().
        self._path = ArmCommandPath(
            builder,
            self._arms,
            self.measured_poses,
            self.measured_positions,
            config.clamp_height,
            period,
        )
        builder.Connect(safe_command, self._path.velocity_input)
        watchdog = builder.AddNamedSystem(
            "watchdog",
            LinkWatchdog(
                [(s.channel, config.status_timeout) for s in self._status_inputs]
                + [(self._shape_input.channel, config.shape_timeout)],
                period,
                labels=_link_labels(self._status_inputs, self._arms),
            ),
        )
        self._watchdog = watchdog
        for link in (*self._status_inputs, self._shape_input):
            for port in ("received_at", "since_used"):
                builder.Connect(
                    link.GetOutputPort(port), watchdog.GetInputPort(f"{link.channel}.{port}")
                )
        self._joint_safety = []
        decoders = []
        for index, arm in enumerate(self._arms):
            status_input = self._status_inputs[index if len(self._status_inputs) == 2 else 0]
            offset = 7 * index if len(self._status_inputs) == 1 else 0
            receiver = builder.AddNamedSystem(
                f"{arm.name}.status_decoder", IiwaStatusDecoder(offset)
            )
            decoders.append(receiver)
            builder.Connect(status_input.GetOutputPort("message"), receiver.get_input_port())
            builder.Connect(
                receiver.GetOutputPort("position_measured"),
                sensor.GetInputPort(f"{arm.name}.position"),
            )
            plant = arm.controller_plant
            safety = builder.AddNamedSystem(
                f"{arm.name}.joint_safety",
                JointCommandSafety(
                    plant.GetPositionLowerLimits(),
                    plant.GetPositionUpperLimits(),
                    plant.GetVelocityUpperLimits(),
                    period,
                    config.joint_limit_margin,
                ),
            )
            builder.Connect(
                self._path.joint_positions(index), safety.GetInputPort("position_desired")
            )
            builder.Connect(watchdog.GetOutputPort("fault"), safety.GetInputPort("fault"))
            self._joint_safety.append(safety)
        command_lcm = lcm  # The arms' bus, shared with the scenario's other users.
        if len(suffixes) == 1:  # Both arms' commands in one message, the left arm's first.
            both = builder.AddNamedSystem("joint_commands", Multiplexer([7, 7]))
            for index, safety in enumerate(self._joint_safety):
                builder.Connect(
                    safety.GetOutputPort("position_command"), both.get_input_port(index)
                )
            command_sources = [("", both.get_output_port(), 14)]
        else:
            command_sources = [
                (f"{arm.name}.", safety.GetOutputPort("position_command"), 7)
                for arm, safety in zip(self._arms, self._joint_safety, strict=True)
            ]
        for (prefix, source, num_joints), suffix in zip(command_sources, suffixes, strict=True):
            sender = builder.AddNamedSystem(
                f"{prefix}command_sender",
                IiwaCommandSender(num_joints, IiwaControlMode.kPositionOnly),
            )
            builder.Connect(source, sender.GetInputPort("position"))
            publisher = builder.AddNamedSystem(
                f"{prefix}command_publisher",
                LcmPublisherSystem.Make(
                    COMMAND + suffix,
                    lcmt_iiwa_command,
                    command_lcm,
                    publish_period=period,
                    use_cpp_serializer=True,
                ),
            )
            builder.Connect(sender.get_output_port(), publisher.get_input_port())
        self.command_timing = builder.AddNamedSystem(
            "command_timing",
            CommandTimingRecorder([link.channel for link in self._status_inputs], period),
        )
        for link in self._status_inputs:
            builder.Connect(
                link.GetOutputPort("used_arrival"),
                self.command_timing.GetInputPort(f"{link.channel}.used_arrival"),
            )
        builder.Connect(safe_command, self.command_timing.GetInputPort("gripper_velocity_command"))
        builder.ExportInput(
            gripper_safety.GetInputPort("gripper_velocity_command"), "gripper_velocity_command"
        )
        builder.ExportOutput(decoder.get_output_port(), "dlo_points")
        self.timed_shapes = config.shape_stamps == "capture"
        if self.timed_shapes:
            builder.ExportOutput(self._shape_input.GetOutputPort("sent_at"), "shape_time")
        builder.ExportOutput(sensor.get_output_port(), "gripper_poses")
        builder.ExportOutput(watchdog.GetOutputPort("fault"), "fault")
        self._export_log_ports(builder, decoders)
        self.diagram: Diagram = builder.Build()
        self.diagram.set_name("iiwa_lcm")

    def _export_log_ports(self, builder: DiagramBuilder, decoders) -> None:
        """Export what the run log records: `<arm>.joints` (35) per arm, the safety events of
        the gripper layer, the joint layers, the watchdog and the links
        (`<name>.safety_events`) and each link's `<channel>.counts` [used, ignored]."""
        for arm, decoder in zip(self._arms, decoders, strict=True):
            builder.ExportOutput(decoder.GetOutputPort("joints"), f"{arm.name}.joints")
        links = (*self._status_inputs, self._shape_input)
        self.safety_event_ports = []
        for system in (self._gripper_safety, *self._joint_safety, self._watchdog, *links):
            name = f"{system.get_name()}.safety_events"
            builder.ExportOutput(system.GetOutputPort("safety_events"), name)
            self.safety_event_ports.append(name)
        self.link_count_ports = {}
        for link in links:
            builder.ExportOutput(link.GetOutputPort("counts"), f"{link.channel}.counts")
            self.link_count_ports[link.channel] = f"{link.channel}.counts"

    @property
    def arm_names(self) -> list[str]:
        """The arms' model instance names, gripper 1 first."""
        return [arm.name for arm in self._arms]

    def connect(self) -> None:
        """Wait (wall clock) until every link speaks and the drivers' start-up passed; take the
        measured joint positions, gripper poses and first shape (see the module docstring).

        Raises:
            StationError: naming a channel whose stream did not settle within
                `startup_timeout` s (and why its messages were ignored, if any were).
        """
        config = self._config
        hold_off = config.start_command_guard + config.start_command_margin
        self._first_links = wait_for_streams(
            [*self._status_inputs, self._shape_input],
            config.startup_timeout,
            [hold_off] * len(self._status_inputs) + [0.0],
        )
        statuses = [
            np.asarray(link.stream.used.message.joint_position_measured)
            for link in self._first_links[:-1]
        ]
        if len(statuses) == 1:
            statuses = [statuses[0][:7], statuses[0][7:14]]
        self.measured_positions = statuses
        self.measured_poses = self._sensor.poses(self.measured_positions)
        self.settled_initial_points[:] = np.reshape(
            self._first_links[-1].stream.used.message.value, (-1, 2)
        )
        for integrator, q in zip(self._path.integrators, statuses, strict=True):
            integrator.get_mutable_parameters().set_nominal_joint_position(q)

    def set_initial_state(self, context) -> None:
        """Start every integrator, the held commands and the inputs at what `connect()`
        measured.

        Raises:
            RuntimeError: `connect()` was not called.
        """
        if self._first_links is None:
            raise RuntimeError("IiwaLcmInterface.connect() must come before set_initial_state")
        diagram = self.diagram
        self._path.set_initial_state(diagram, context, self.measured_positions, self.measured_poses)
        for safety, q in zip(self._joint_safety, self.measured_positions, strict=True):
            safety.start(diagram.GetMutableSubsystemContext(safety, context), q)
        for link, state in zip(
            (*self._status_inputs, self._shape_input), self._first_links, strict=True
        ):
            link.start(diagram.GetMutableSubsystemContext(link, context), state)

    def link_counts(self, context) -> dict[str, dict[str, int]]:
        """{channel: {"used": n, "ignored": m}}: the messages of each link so far."""
        counts = {}
        for link in (*self._status_inputs, self._shape_input):
            used, ignored = link.GetOutputPort("counts").Eval(
                self.diagram.GetSubsystemContext(link, context)
            )
            counts[link.channel] = {"used": int(used), "ignored": int(ignored)}
        return counts

    def fault_message(self, context) -> str | None:
        """Why the watchdog stopped the arms, or None."""
        return self._watchdog.fault_message(
            self.diagram.GetSubsystemContext(self._watchdog, context)
        )


def _shape_clock_slack(config) -> float:
    """How far a shape's utime may advance beyond the time between two arrivals, s. Capture
    stamps advance faster when a late frame is followed by a prompt one: by up to the range of
    the ages the stale check lets through, shape_timeout plus the clock tolerance."""
    if config.shape_stamps == "capture":
        return config.shape_timeout + CLOCK_TOLERANCE_S
    return 0.5 * config.shape_timeout


def _shape_problem(message: lcmt_scope, num_points: int, config) -> Problem | None:
    """Why a shape message cannot be used: its content (`dlo_points_problem`), or, with
    capture stamps, its age (`shape_stamps.capture_age_problem`)."""
    problem = dlo_points_problem(message, num_points)
    if problem is None and config.shape_stamps == "capture":
        return capture_age_problem(message.utime, config.shape_timeout)
    return problem


def _link_labels(status_inputs: list[LcmMessageInput], arms: list[ArmModel]) -> dict[str, str]:
    """Which arms each status channel serves, for the watchdog's message."""
    if len(status_inputs) == 1:
        return {status_inputs[0].channel: f"{arms[0].name} and {arms[1].name}, one driver"}
    return {
        link.channel: f"{arm.name}, gripper {index + 1}"
        for index, (link, arm) in enumerate(zip(status_inputs, arms, strict=True))
    }


def _status_input(config, lcm_url: str, channel: str, arms: list[ArmModel]) -> LcmMessageInput:
    """The status input of one driver serving `arms` (one, or both in order): statuses within
    their joint limits, newer than the last one used and no faster than their velocity limits
    allow."""
    plants = [arm.controller_plant for arm in arms]
    lower = np.concatenate([plant.GetPositionLowerLimits() for plant in plants])
    upper = np.concatenate([plant.GetPositionUpperLimits() for plant in plants])
    velocity_limits = np.concatenate([plant.GetVelocityUpperLimits() for plant in plants])
    return LcmMessageInput(
        lcm_url,
        channel,
        lcmt_iiwa_status,
        lambda message: iiwa_status_problem(message, lower, upper),
        config.ik_period,
        clock_slack=0.5 * config.status_timeout,
        continuity=lambda earlier, later: joint_motion_problem(earlier, later, velocity_limits),
    )
