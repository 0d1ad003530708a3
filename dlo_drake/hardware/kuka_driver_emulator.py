"""The fake station's drake-iiwa-driver: what `kuka-driver/kuka_driver.cc` does on the LCM side,
in front of Drake's `SimIiwaDriver` (the robot's own position control).

Each behaviour follows the driver's source and can be switched off (`DriverBehaviour`):
- clock: `KukaLCMClient::UpdateRobotState` stamps each status with `TimeSyncFilter::to_host`
  of the robot's time, which is -1 until the filter holds `sync_(200)` measurements (the
  filter counts the first, so 199 statuses go out at -1), then host-epoch microseconds (the
  robot's clock plus the exponentially filtered host - robot offset, `filter_(0.99)`);
- start guard: `HandleCommandMessage` throws "First command received within guard time.
  Aborting." for a command before `PublishStateUpdate` has run for `--start_command_guard`
  (0.25 s) since the first status: the fake station exits (`DriverAbort`);
- hold: `KukaFRIClient::command` commands `joint_position_when_command_entered_` until a
  command with `utime != -1` arrived, and then always the latest one, however old
  (`sub->setQueueCapacity(1)`, no age check);
- clamp: `ApplyJointLimits` clamps each commanded joint 1 degree inside +-170, 120, 170, 120,
  170, 120, 175 degrees (`kJointLimitSafetyMarginDegree`);
- torque stop: `CheckSafety` after every robot update; an external joint torque above its limit
  (`--ext_trq_limit` 60 N m x `kJointTorqueSafetyMarginScale` 1, 1, 1, 0.5, 0.2, 0.2, 0.1, or
  `--joint_ext_trq_limit`) makes `monitor`/`command` throw "Robot<id> is in an unsafe state."
  after `PrintRobotState`: that driver stops (no more status), its arms hold their last
  command; another driver's arm goes on;
- telemetry: `PublishStateUpdate` also publishes `lcmt_iiwa_status_telemetry` (host and robot
  utime, the filtered offset) on `--lcm_status_telemetry_channel`;
- `--num_robots 2`: one driver, one channel pair, 14 joints per status and command, robot i's
  joints at offset 7 i (`joint_offset = robot_id * kNumJoints`).
Not emulated: the FRI session states (re-entering the command state holds and ignores LCM
unless `--restart_fri`), torque mode, real-time scheduling, and the two-robot driver's extra
statuses (it publishes after either robot's step, keeping robot 0's stamp; here both robots
step together, one status per period).
"""

import dataclasses
import sys
import time

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_iiwa_status_telemetry
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import LeafSystem

from dlo_drake.errors import LinkError

NUM_JOINTS = 7
# KukaFRIClient's joint limits, +- degrees from centre, and ApplyJointLimits' margin.
DRIVER_JOINT_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)
JOINT_LIMIT_MARGIN_DEG = 1.0
# --ext_trq_limit's default (kJointTorqueSafetyMarginNm) and its per-joint scale.
EXT_TRQ_LIMIT = 60.0
EXT_TRQ_SCALE = (1.0, 1.0, 1.0, 0.5, 0.2, 0.2, 0.1)
GUARD_MESSAGE = "First command received within guard time.  Aborting."


class DriverAbort(LinkError):
    """The emulated driver aborted as kuka_driver.cc does (the message is the driver's)."""


@dataclasses.dataclass(frozen=True)
class DriverBehaviour:
    """Which of kuka_driver.cc's behaviours the fake station's drivers follow (module
    docstring); the defaults are the driver's."""

    sync_measurements: int = 200  # TimeSyncFilter's count; 0: host time from the first status.
    start_command_guard: float = 0.25  # --start_command_guard, s; 0: no guard.
    hold_entry_position: bool = True  # False: command the measured position until a command.
    clamp_joint_limits: bool = True  # ApplyJointLimits.
    torque_stop: bool = True  # CheckSafety.
    ext_trq_limit: float = EXT_TRQ_LIMIT  # --ext_trq_limit, N m.
    joint_ext_trq_limit: tuple[float, ...] | None = None  # --joint_ext_trq_limit, N m (7).
    telemetry: bool = True  # lcmt_iiwa_status_telemetry beside the status.

    def torque_limits(self) -> np.ndarray:
        """The external torque limit of each joint, N m (KukaLCMClient's constructor)."""
        if self.joint_ext_trq_limit is not None:
            return np.asarray(self.joint_ext_trq_limit, dtype=float)
        return self.ext_trq_limit * np.asarray(EXT_TRQ_SCALE)


def parse_joint_ext_trq_limit(text: str) -> tuple[float, ...]:
    """--joint_ext_trq_limit's value, e.g. "100,100,53.7,30,30,28.5,10" (N m).

    Raises:
        ValueError: with the driver's message when it is not 7 comma-separated numbers.
    """
    parts = text.split(",")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) != NUM_JOINTS:
        raise ValueError("--joint_ext_trq_limit must contain 7 comma delimited values")
    return values


def clamp_to_driver_limits(q: np.ndarray) -> np.ndarray:
    """KukaFRIClient::ApplyJointLimits: each joint within +-(limit - 1 degree), rad."""
    bound = np.deg2rad(np.asarray(DRIVER_JOINT_LIMITS_DEG) - JOINT_LIMIT_MARGIN_DEG)
    return np.clip(q, -bound, bound)


def unsafe_joint(torque_external: np.ndarray, limits: np.ndarray) -> int | None:
    """KukaLCMClient::CheckSafety: the first joint (0-based) whose |external torque| exceeds
    its limit (N m), or None when the robot is safe."""
    over = np.flatnonzero(np.abs(torque_external) > limits)
    return int(over[0]) if len(over) else None


class TimeSync:
    """kuka_driver.cc's TimeSyncFilter: the host - robot clock offset, exponentially filtered
    (alpha 0.99, started at the first measurement); `to_host` is -1 until `num_measurements`
    were added (us throughout)."""

    def __init__(self, num_measurements: int, alpha: float = 0.99):
        self._needed = num_measurements
        self._alpha = alpha
        self._count = 0
        self._offset = 0.0

    def add_measurement(self, remote: int, host: int) -> None:
        difference = float(host - remote)
        if self._count == 0:
            self._offset = difference
        self._offset = self._alpha * self._offset + (1 - self._alpha) * difference
        if self._count < self._needed:
            self._count += 1

    def offset(self) -> int:
        """The estimated host - robot offset, us."""
        return int(self._offset)

    def to_host(self, remote: int) -> int:
        return -1 if self._count < self._needed else self.offset() + remote


@dataclasses.dataclass
class _DriverProcess:
    """The emulated driver's process state (kept in the system: like the real driver's
    process, it lives outside any context and talks to the network)."""

    sync: TimeSync
    first_publish: float | None = None  # time.monotonic() of the first status, s.
    command_started: bool = False
    command: lcmt_iiwa_command | None = None  # The latest command received.
    stopped: str = ""  # Why the driver stopped ("" while it runs).
    telemetry: tuple[int, int, int] = (0, 0, 0)  # host utime, robot utime, offset (us).
    statuses: int = 0
    commands: int = 0


class KukaDriverEmulator(LeafSystem):
    """One drake-iiwa-driver process for one or two arms (see the module docstring).

    .. pydrake_system::

        name: KukaDriverEmulator
        input_ports:
        - <arm>.position_measured
        - <arm>.velocity_estimated
        - <arm>.position_commanded
        - <arm>.torque_measured
        - <arm>.torque_commanded
        - <arm>.torque_external
        output_ports:
        - <arm>.position

    Per arm (in robot order): the SimIiwaDriver's outputs (rad, rad/s, N m; the external torque
    with the cable's and any push's share added) in, the position command to it out (rad).
    Every `period` it handles the latest command, checks safety and publishes the status.

    Args:
        lcm: the bus.
        channels: (status, command, telemetry) channel names.
        arm_names: the arms, robot 0 first.
        initial_positions: each arm's joint positions at start, rad (the position at which the
            driver entered the command state).
        behaviour: which behaviours to follow.
        name: for messages, e.g. "driver IIWA_STATUS_LEFT".
        period: the status period, s (kTimeStep).
    """

    def __init__(
        self,
        lcm: DrakeLcm,
        channels: tuple[str, str, str],
        arm_names: list[str],
        initial_positions: list[np.ndarray],
        behaviour: DriverBehaviour,
        name: str,
        period: float = 0.005,
    ):
        super().__init__()
        self._lcm = lcm
        self._status_channel, command_channel, self._telemetry_channel = channels
        self._arms = arm_names
        self._behaviour = behaviour
        self._name = name
        self._limits = behaviour.torque_limits()
        self._entry = [np.asarray(q, dtype=float) for q in initial_positions]
        self.process = _DriverProcess(TimeSync(behaviour.sync_measurements))
        self._inbox: list[bytes] = []
        lcm.Subscribe(command_channel, self._inbox.append)
        fields = (
            "position_measured",
            "velocity_estimated",
            "position_commanded",
            "torque_measured",
            "torque_commanded",
            "torque_external",
        )
        self._inputs = [
            {field: self.DeclareVectorInputPort(f"{arm}.{field}", NUM_JOINTS) for field in fields}
            for arm in arm_names
        ]
        self._position_index = self.DeclareDiscreteState(np.concatenate(self._entry))
        for index, arm in enumerate(arm_names):
            self.DeclareVectorOutputPort(
                f"{arm}.position",
                NUM_JOINTS,
                lambda context, output, index=index: output.SetFromVector(
                    context.get_discrete_state(self._position_index).get_value()[
                        NUM_JOINTS * index : NUM_JOINTS * (index + 1)
                    ]
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._position_index)},
            )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._step)

    def _step(self, context, discrete_state):
        process = self.process
        if process.stopped:
            return  # The driver is gone: no status; the arm holds its last command.
        # The driver's poll loop: LCM commands first, then the robots' step, then the status.
        self._lcm.HandleSubscriptions(0)
        if self._inbox:
            if self._behaviour.start_command_guard > 0 and not process.command_started:
                process.stopped = GUARD_MESSAGE
                raise DriverAbort(f"{self._name}: {GUARD_MESSAGE}")
            process.command = lcmt_iiwa_command.decode(self._inbox[-1])  # Queue capacity 1.
            process.commands += len(self._inbox)
            self._inbox.clear()
        status = self._status(context)
        for robot in range(len(self._arms)):
            joint = unsafe_joint(self._robot(status.joint_torque_external, robot), self._limits)
            if self._behaviour.torque_stop and joint is not None:
                process.stopped = f"Robot{robot} is in an unsafe state."
                print(self._robot_state(status, robot, joint), file=sys.stderr)
                print(f"dlo-drake: {self._name}: {process.stopped}", file=sys.stderr)
                return
        command = np.concatenate([self._command(robot, status) for robot in range(len(self._arms))])
        discrete_state.get_mutable_vector(self._position_index).SetFromVector(command)
        self._publish(status)

    def _command(self, robot: int, status: lcmt_iiwa_status) -> np.ndarray:
        """KukaFRIClient::command: the entry position until a valid command (without the
        hold: the measured one), then the latest command's joints of this robot, clamped."""
        command = self.process.command
        if command is None or command.utime == -1:
            if self._behaviour.hold_entry_position:
                return self._entry[robot]
            return np.asarray(self._robot(status.joint_position_measured, robot))
        q = np.asarray(self._robot(command.joint_position, robot), dtype=float)
        if len(q) != NUM_JOINTS:  # The driver asserts num_joints >= its joints.
            raise DriverAbort(
                f"{self._name}: a command with {command.num_joints} joints, expected "
                f"{NUM_JOINTS * len(self._arms)}"
            )
        return clamp_to_driver_limits(q) if self._behaviour.clamp_joint_limits else q

    @staticmethod
    def _robot(values, robot: int):
        return list(values)[NUM_JOINTS * robot : NUM_JOINTS * (robot + 1)]

    def _status(self, context) -> lcmt_iiwa_status:
        """UpdateRobotState for every robot: the status to publish, stamped by the clock sync
        of robot 0 (the robot's clock is the simulation's)."""
        remote = round(context.get_time() * 1e6)
        host = round(time.time() * 1e6)
        process = self.process
        process.sync.add_measurement(remote, host)
        process.telemetry = (host, remote, process.sync.offset())
        status = lcmt_iiwa_status()
        status.utime = process.sync.to_host(remote)
        status.num_joints = NUM_JOINTS * len(self._arms)
        for field, port in (
            ("joint_position_measured", "position_measured"),
            ("joint_velocity_estimated", "velocity_estimated"),
            ("joint_position_commanded", "position_commanded"),
            ("joint_torque_measured", "torque_measured"),
            ("joint_torque_commanded", "torque_commanded"),
            ("joint_torque_external", "torque_external"),
        ):
            values = np.concatenate([inputs[port].Eval(context) for inputs in self._inputs])
            setattr(status, field, values.tolist())
        status.joint_position_ipo = [float("nan")] * status.num_joints
        return status

    def _publish(self, status: lcmt_iiwa_status) -> None:
        """PublishStateUpdate: the guard's clock starts at the first status."""
        process = self.process
        now = time.monotonic()
        if process.first_publish is None:
            process.first_publish = now
        process.command_started = now - process.first_publish >= self._behaviour.start_command_guard
        self._lcm.Publish(self._status_channel, status.encode())
        process.statuses += 1
        if self._behaviour.telemetry:
            telemetry = lcmt_iiwa_status_telemetry()
            host, remote, offset = process.telemetry
            telemetry.host_utime, telemetry.iiwa_utime = host, remote
            telemetry.estimated_dt_host_minus_iiwa = offset
            self._lcm.Publish(self._telemetry_channel, telemetry.encode())

    def _robot_state(self, status: lcmt_iiwa_status, robot: int, joint: int) -> str:
        """PrintRobotState's lines, with the joint over its limit."""

        def row(values) -> str:
            return ", ".join(f"{v:.4g}" for v in self._robot(values, robot))

        return "\n".join(
            (
                f"Robot: {robot} ({self._arms[robot]}), joint {joint + 1} external torque "
                f"{self._robot(status.joint_torque_external, robot)[joint]:.3g} N m, limit "
                f"{self._limits[joint]:.3g} N m",
                f"Position: {row(status.joint_position_measured)}",
                f"Velocity: {row(status.joint_velocity_estimated)}",
                f"Ext Torque: {row(status.joint_torque_external)}",
                f"Torque: {row(status.joint_torque_measured)}",
            )
        )
