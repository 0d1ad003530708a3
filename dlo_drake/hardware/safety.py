"""Safety between the controller and the robots, in one place.

Two layers, each a pure function and the Drake system that applies it:

- gripper level (`limit_gripper_velocity`, `GripperCommandSafety`): speed limits, a workspace box
  for the clamp points, and the distance between the grippers kept below a fraction of the DLO
  length (never stretch the cable): a velocity component that would leave the box or separate
  the grippers further past the limit is removed; a non-finite command is no motion
  (`gripper_velocity_clips` also says which limit changed what).
- joint level (`limit_joint_step`, `JointCommandSafety`): per-cycle joint steps within the
  velocity limits and positions within the limits less a margin, whatever the input (a
  non-finite target holds); on a fault (`fault` input set, e.g. by the watchdog) the command
  holds its last value: where the arm was told to be, within a tracking lag of where it is,
  and never a step back to a measurement that may be stale or wrong.

The watchdog (`LinkWatchdog`) latches a fault when a robot's status or the shape has not
brought a usable message for longer than its timeout, and says which link and what arrived
instead.

Events. The gripper layer, the joint layer and the watchdog count what they did (clipped
commands, held steps, a trip) in their state and expose it on output ``safety_events``: a tuple
of `SafetyTally`, one per kind of event, with the total so far and the latest one's time,
reason and values. A reader (the run log, dlo_drake.io.arm_logger) writes the events that are
new since it last looked.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


@dataclasses.dataclass(frozen=True)
class SafetyTally:
    """How often one kind of safety event happened so far, and the latest one.

    Attributes:
        source: who saw it (a system's name or an LCM channel).
        kind: "clip", "hold", "watchdog trip", "ignored: <problem kind>".
        total: how many so far (ticks, trips or messages).
        time_s: when the latest happened, s on the diagram's clock (NaN when unknown).
        reason: why, for people.
        values: the latest one's numbers (SI units).
    """

    source: str
    kind: str
    total: int
    time_s: float
    reason: str = ""
    values: dict = dataclasses.field(default_factory=dict)


# The reasons of a clip, by the code JointCommandSafety keeps in its state.
_CLIP_REASONS = (
    "the step exceeded the velocity limit",
    "the target was outside the position limits less the margin",
    "the target was not finite (held)",
)


def _clip_reason(command, last, max_step, lower, upper) -> tuple[int, int] | None:
    """(reason code, first joint) of why `limit_joint_step` changed `command`, or None."""
    command = np.asarray(command, dtype=float)
    finite = np.isfinite(command)
    if not np.all(finite):
        return 2, int(np.flatnonzero(~finite)[0])
    outside = np.flatnonzero((command < lower) | (command > upper))
    if len(outside):
        return 1, int(outside[0])
    too_far = np.flatnonzero(np.abs(command - last) > max_step)
    if len(too_far):
        return 0, int(too_far[0])
    return None


@dataclasses.dataclass(frozen=True)
class GripperLimits:
    """Args:
    max_linear_speed, max_angular_speed: m/s and rad/s.
    workspace: [x_min, x_max, y_min, y_max] of the clamp points, m.
    max_gripper_distance: the largest allowed distance between the clamp points, m.
    """

    max_linear_speed: float
    max_angular_speed: float
    workspace: tuple[float, float, float, float]
    max_gripper_distance: float


# The gripper layer's limits, in the order they act: each is a SafetyTally "clip: <limit>".
GRIPPER_LIMITS = ("not finite", "speed", "workspace", "gripper distance")
_GRIPPER_REASONS = {
    "not finite": "the command or a gripper pose was not finite (no motion)",
    "speed": "a velocity component exceeded its speed limit",
    "workspace": "a clamp point at the workspace box's edge was commanded outwards",
    "gripper distance": "the grippers at the distance limit were commanded apart",
}
# The components of a planar gripper velocity command and of the gripper poses.
VELOCITY_COMPONENTS = ("vx1", "vy1", "wphi1", "vx2", "vy2", "wphi2")
POSE_COMPONENTS = ("x1", "y1", "phi1", "x2", "y2", "phi2")
# A speed at most this much (relative) over its limit, or a separating speed this fraction of
# the linear speed limit, is rounding (the controller's bounded step / period), not a clip: it
# is clipped all the same, but not reported.
_ROUNDING = 1e-9
_CLIP_RECORD = 14  # GripperCommandSafety's state per limit: total, time, command (6), poses (6).


def limit_gripper_velocity(
    velocity: np.ndarray, poses: np.ndarray, limits: GripperLimits
) -> np.ndarray:
    """The safe planar velocity (6) for the measured gripper poses (6), m/s and rad/s."""
    return gripper_velocity_clips(velocity, poses, limits)[0]


def gripper_velocity_clips(
    velocity: np.ndarray, poses: np.ndarray, limits: GripperLimits
) -> tuple[np.ndarray, dict[str, dict]]:
    """The safe planar velocity (6, m/s and rad/s) and what each limit changed.

    Returns:
        (velocity, clips): clips maps each limit of GRIPPER_LIMITS that changed the command to
        the values of its first change (SI, the unit ending each key): ``component`` (of
        VELOCITY_COMPONENTS, or ``pose`` of POSE_COMPONENTS when a pose was not finite), the
        ``requested_*`` value reaching the limit (after the limits before it), the
        ``applied_*`` value leaving it, and the limit itself (``limit_*``, ``bound_m`` with the
        clamp point's ``position_m``, or ``distance_m`` and ``limit_m``).
    """
    v = np.array(velocity, dtype=float)
    poses = np.asarray(poses, dtype=float)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(poses))):
        if not np.all(np.isfinite(v)):
            where = {"component": VELOCITY_COMPONENTS[int(np.flatnonzero(~np.isfinite(v))[0])]}
        else:
            where = {"pose": POSE_COMPONENTS[int(np.flatnonzero(~np.isfinite(poses))[0])]}
        return np.zeros(6), {"not finite": where}
    clips = {}
    speed = np.tile([limits.max_linear_speed] * 2 + [limits.max_angular_speed], 2)
    clipped = np.clip(v, -speed, speed)
    over = np.flatnonzero(np.abs(v) > speed * (1 + _ROUNDING))
    if len(over):
        i = int(over[0])
        unit = "rad_s" if i % 3 == 2 else "m_s"
        clips["speed"] = {
            "component": VELOCITY_COMPONENTS[i],
            f"requested_{unit}": float(v[i]),
            f"applied_{unit}": float(clipped[i]),
            f"limit_{unit}": float(speed[i]),
        }
    v = clipped
    x_min, x_max, y_min, y_max = limits.workspace
    box = ((x_min, x_max), (y_min, y_max))
    for i, (low, high) in zip((0, 1, 3, 4), box * 2, strict=True):
        position = poses[i]
        if (position <= low and v[i] < 0) or (position >= high and v[i] > 0):
            clips.setdefault(
                "workspace",
                {
                    "component": VELOCITY_COMPONENTS[i],
                    "position_m": float(position),
                    "bound_m": float(low if v[i] < 0 else high),
                    "requested_m_s": float(v[i]),
                    "applied_m_s": 0.0,
                },
            )
            v[i] = 0.0
    chord = poses[3:5] - poses[0:2]
    distance = float(np.linalg.norm(chord))
    if distance >= limits.max_gripper_distance and distance > 0:
        direction = chord / distance
        separating = float((v[3:5] - v[0:2]) @ direction)
        if separating > 0:  # Remove the separating part, shared by both grippers.
            v[0:2] += 0.5 * separating * direction
            v[3:5] -= 0.5 * separating * direction
            if separating > _ROUNDING * limits.max_linear_speed:
                clips["gripper distance"] = {
                    "distance_m": distance,
                    "limit_m": float(limits.max_gripper_distance),
                    "requested_separating_m_s": separating,
                    "applied_separating_m_s": float((v[3:5] - v[0:2]) @ direction),
                }
    return v, clips


def limit_joint_step(
    command: np.ndarray,
    last: np.ndarray,
    max_step: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """The next joint command (rad): towards `command`, at most `max_step` from `last`, within
    [lower, upper]; a joint whose command is not finite holds."""
    command = np.asarray(command, dtype=float)
    finite = np.isfinite(command)
    step = np.clip(np.where(finite, command, last) - last, -max_step, max_step)
    return np.clip(last + step, lower, upper)


class GripperCommandSafety(LeafSystem):
    """Applies `limit_gripper_velocity` (direct feedthrough), and every ``period`` seconds (when
    the command path integrates the command) counts the limits that changed it.

    .. pydrake_system::

        name: GripperCommandSafety
        input_ports:
        - gripper_velocity_command
        - gripper_poses
        output_ports:
        - safe_gripper_velocity_command
        - safety_events

    Ports: ``gripper_velocity_command`` (6) m/s and rad/s, ``gripper_poses`` (6) m and rad,
    ``safe_gripper_velocity_command`` (6) m/s and rad/s. ``safety_events`` (abstract) is a
    SafetyTally "clip: <limit>" per limit of GRIPPER_LIMITS: the updates it changed the command
    at, with the latest one's values (`gripper_velocity_clips`).

    Args:
        limits: the speed, workspace and distance limits.
        period: the counting period, s (the command integrator's).
    """

    def __init__(self, limits: GripperLimits, period: float):
        super().__init__()
        self._limits = limits
        self._velocity = self.DeclareVectorInputPort("gripper_velocity_command", 6)
        self._poses = self.DeclareVectorInputPort("gripper_poses", 6)
        self._safe = self.DeclareVectorOutputPort(
            "safe_gripper_velocity_command",
            6,
            lambda context, output: output.SetFromVector(
                limit_gripper_velocity(
                    self._velocity.Eval(context), self._poses.Eval(context), self._limits
                )
            ),
        )
        # Per limit of GRIPPER_LIMITS: [updates it clipped at, the latest's time (s), and its
        # command (6) and poses (6)], from which `_calc_events` recomputes the latest's values.
        self._clips_index = self.DeclareDiscreteState(
            np.tile(np.r_[0.0, np.full(_CLIP_RECORD - 1, np.nan)], len(GRIPPER_LIMITS))
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._count)
        self.DeclareAbstractOutputPort(
            "safety_events",
            lambda: AbstractValue.Make(()),
            self._calc_events,
            prerequisites_of_calc={self.discrete_state_ticket(self._clips_index)},
        )

    def _count(self, context, discrete_state):
        requested, poses = self._velocity.Eval(context), self._poses.Eval(context)
        if np.array_equal(self._safe.Eval(context), requested) and np.all(np.isfinite(poses)):
            return  # Unchanged (the usual tick): no second pass through the limits.
        _, clips = gripper_velocity_clips(requested, poses, self._limits)
        if not clips:
            return
        records = context.get_discrete_state(self._clips_index).get_value().copy()
        records = records.reshape(len(GRIPPER_LIMITS), _CLIP_RECORD)
        for row, limit in zip(records, GRIPPER_LIMITS, strict=True):
            if limit in clips:
                row[:] = np.r_[row[0] + 1, context.get_time(), requested, poses]
        discrete_state.get_mutable_vector(self._clips_index).SetFromVector(records.reshape(-1))

    def _calc_events(self, context, output):
        records = context.get_discrete_state(self._clips_index).get_value()
        tallies = []
        for row, limit in zip(
            records.reshape(len(GRIPPER_LIMITS), _CLIP_RECORD), GRIPPER_LIMITS, strict=True
        ):
            total = int(row[0])
            values = (
                gripper_velocity_clips(row[2:8], row[8:14], self._limits)[1][limit] if total else {}
            )
            reason = _GRIPPER_REASONS[limit] if total else ""
            tallies.append(
                SafetyTally(self.get_name(), f"clip: {limit}", total, row[1], reason, values)
            )
        output.set_value(tuple(tallies))


class JointCommandSafety(LeafSystem):
    """Every ``period`` seconds, steps the held joint command towards ``position_desired`` by at
    most the velocity limit x period, within the position limits less ``margin``; on ``fault``
    (> 0.5) holds the last command (hold position).

    .. pydrake_system::

        name: JointCommandSafety
        input_ports:
        - position_desired
        - fault
        output_ports:
        - position_command
        - safety_events

    ``safety_events`` (abstract) is (SafetyTally "clip", SafetyTally "hold"): the updates that
    limited a step (values: the first limited joint, 1-based, its target and command in rad)
    and the updates held on a fault.

    Call `start(context, q)` with the measured positions before running (no start-up jump).

    Args:
        lower, upper: joint position limits, rad.
        velocity_limits: rad/s.
        period: s.
        margin: distance kept from the position limits, rad.
        velocity_fraction: the fraction of the velocity limits a step may use.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limits: np.ndarray,
        period: float,
        margin: float,
        velocity_fraction: float = 0.9,
    ):
        super().__init__()
        self._lower = np.asarray(lower) + margin
        self._upper = np.asarray(upper) - margin
        self._max_step = velocity_fraction * np.asarray(velocity_limits) * period
        size = len(self._lower)
        self._desired = self.DeclareVectorInputPort("position_desired", size)
        self._fault = self.DeclareVectorInputPort("fault", 1)
        self._command_index = self.DeclareDiscreteState(size)
        # [clips, time, reason code, joint, target, command, holds, time]
        self._tally_index = self.DeclareDiscreteState(np.array([0, np.nan, 0, 0, 0, 0, 0, np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._step)
        self.DeclareStateOutputPort("position_command", self._command_index)
        self.DeclareAbstractOutputPort(
            "safety_events",
            lambda: AbstractValue.Make(()),
            self._calc_events,
            prerequisites_of_calc={self.discrete_state_ticket(self._tally_index)},
        )

    def start(self, context, positions: np.ndarray) -> None:
        """Hold `positions` (the measured ones) until the first update."""
        context.SetDiscreteState(self._command_index, np.asarray(positions, dtype=float))

    def _step(self, context, discrete_state):
        tally = context.get_discrete_state(self._tally_index).get_value().copy()
        if self._fault.Eval(context)[0] > 0.5:
            tally[6:8] = tally[6] + 1, context.get_time()
            discrete_state.get_mutable_vector(self._tally_index).SetFromVector(tally)
            return
        last = context.get_discrete_state(self._command_index).get_value()
        desired = self._desired.Eval(context)
        command = limit_joint_step(desired, last, self._max_step, self._lower, self._upper)
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
        clip = _clip_reason(desired, last, self._max_step, self._lower, self._upper)
        if clip is not None:
            code, joint = clip
            tally[0:6] = (
                tally[0] + 1,
                context.get_time(),
                code,
                joint,
                desired[joint],
                command[joint],
            )
            discrete_state.get_mutable_vector(self._tally_index).SetFromVector(tally)

    def _calc_events(self, context, output):
        clips, clip_time, code, joint, target, command, holds, hold_time = (
            context.get_discrete_state(self._tally_index).get_value()
        )
        name = self.get_name()
        output.set_value(
            (
                SafetyTally(
                    name,
                    "clip",
                    int(clips),
                    float(clip_time),
                    _CLIP_REASONS[int(code)] if clips else "",
                    {"joint": int(joint) + 1, "target_rad": target, "command_rad": command}
                    if clips
                    else {},
                ),
                SafetyTally(
                    name,
                    "hold",
                    int(holds),
                    float(hold_time),
                    "the fault input is set" if holds else "",
                ),
            )
        )


class LinkWatchdog(LeafSystem):
    """Latches a fault when a link has not brought a usable message for longer than its timeout
    (once it has brought one): input ``<name>.received_at`` is the time (s, this diagram's clock)
    of the link's latest used message, ``<name>.since_used`` (abstract str) what arrived since
    (LcmMessageInput's port of that name).

    Output ``fault`` is 1.0 once latched, else 0.0; `fault_message(context)` names the first
    link that failed, for how long and what arrived instead. Output ``safety_events``
    (abstract) is (SafetyTally "watchdog trip",): total 1 once latched, the reason the message
    and the values the link and its silence (s).

    Args:
        links: (name, timeout in s) for each watched link.
        period: the checking period, s.
        labels: what a link's name stands for, said after it in the fault message (e.g.
            {"IIWA_STATUS_LEFT": "iiwa_left, gripper 1"}).
    """

    def __init__(
        self,
        links: list[tuple[str, float]],
        period: float,
        labels: dict[str, str] | None = None,
    ):
        super().__init__()
        self._links = links
        self._labels = labels or {}
        self._received = [
            self.DeclareVectorInputPort(f"{name}.received_at", 1) for name, _ in links
        ]
        self._since_used = [
            self.DeclareAbstractInputPort(f"{name}.since_used", AbstractValue.Make(""))
            for name, _ in links
        ]
        self._fault_index = self.DeclareDiscreteState(np.array([0.0]))
        self._message_index = self.DeclareAbstractState(AbstractValue.Make(""))
        self._trip_index = self.DeclareDiscreteState(np.array([np.nan, -1.0, np.nan]))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._check)
        self.DeclareStateOutputPort("fault", self._fault_index)
        self.DeclareAbstractOutputPort(
            "safety_events",
            lambda: AbstractValue.Make(()),
            self._calc_events,
            prerequisites_of_calc={self.all_state_ticket()},
        )

    def _calc_events(self, context, output):
        tripped = context.get_discrete_state(self._fault_index).get_value()[0] > 0.5
        time_s, link, silence = context.get_discrete_state(self._trip_index).get_value()
        values = {"link": self._links[int(link)][0], "silence_s": silence} if tripped else {}
        output.set_value(
            (
                SafetyTally(
                    self.get_name(),
                    "watchdog trip",
                    int(tripped),
                    float(time_s),
                    self.fault_message(context) or "",
                    values,
                ),
            )
        )

    def fault_message(self, context) -> str | None:
        """Which link failed, for how long and what arrived instead, or None."""
        return context.get_abstract_state(self._message_index).get_value() or None

    def _check(self, context, state):
        if context.get_discrete_state(self._fault_index).get_value()[0] > 0.5:
            return
        now = context.get_time()
        for index, (received, since_used, (name, timeout)) in enumerate(
            zip(self._received, self._since_used, self._links, strict=True)
        ):
            received_at = received.Eval(context)[0]
            if received_at >= 0 and now - received_at > timeout:
                state.get_mutable_discrete_state(self._fault_index).SetFromVector([1.0])
                state.get_mutable_discrete_state(self._trip_index).SetFromVector(
                    [now, index, now - received_at]
                )
                state.get_mutable_abstract_state(self._message_index).set_value(
                    f"no valid message on {name}"
                    + (f" ({self._labels[name]})" if name in self._labels else "")
                    + f" for {(now - received_at) * 1e3:.0f} ms "
                    f"(timeout {timeout * 1e3:.0f} ms); {since_used.Eval(context)}"
                )
                return
