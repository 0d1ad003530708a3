"""LCM input and output systems that a bad message cannot crash or fool.

`LcmMessageInput` polls one channel and uses a message only when it decodes, passes its type's
content check (sizes, finite values, ranges) and follows the last used one in the stream
(`dlo_drake.hardware.message_stream`: newer, on a plausible clock, continuous). Every other
message is ignored and counted by kind; the first of each kind is logged at once, then a count
once a second while messages keep being ignored. `DloPointsPublisher` sends the DLO points as
`drake.lcmt_scope` (utime, size = 2N, value = [x1, y1, x2, y2, ...] in m), the shape source of
the fake station.
"""

import collections
import dataclasses
import logging
import time
import typing

import numpy as np
from drake import lcmt_iiwa_status, lcmt_scope
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import LeafSystem

from dlo_drake.hardware.message_stream import Arrival, Continuity, Problem, StreamState, judge
from dlo_drake.hardware.safety import SafetyTally
from dlo_drake.plants.arm_rig import StationError

_log = logging.getLogger("dlo_drake.hardware")

# A measured joint may move this many times its velocity limit x the utime step between two
# statuses (overshoot, timestamp jitter), plus the tolerance (rad) for encoder noise.
JUMP_FACTOR = 1.5
JUMP_TOLERANCE = 1e-3
# Ignored messages are counted in the log once per this period of the diagram's clock, s.
REPORT_PERIOD = 1.0
# A stream is trusted (start-up) after this many consecutive consistent messages.
SETTLE = 3


def iiwa_status_problem(
    message: lcmt_iiwa_status, lower: np.ndarray, upper: np.ndarray
) -> Problem | None:
    """Why an iiwa status cannot be used: a negative utime (drake-iiwa-driver's "not yet
    synchronized" stamp), a joint count or array size other than len(lower), non-finite values,
    or measured positions outside [lower, upper] (rad); else None.

    kuka_driver.cc stamps each status with `TimeSyncFilter::to_host`, which returns -1 until
    the filter holds `sync_(200)` measurements (about the first second of statuses): such a
    status is not used, and is not a duplicate of the one before either.
    """
    if message.utime < 0:
        return Problem(
            "not synchronized",
            f"utime {message.utime}: the driver's clock sync is still settling",
        )
    num_joints = len(lower)
    if message.num_joints != num_joints:
        return Problem("wrong size", f"num_joints {message.num_joints}, expected {num_joints}")
    for field in ("joint_position_measured", "joint_velocity_estimated"):
        values = getattr(message, field)
        if len(values) != num_joints:
            return Problem("wrong size", f"{field} has {len(values)} values")
        if not np.all(np.isfinite(values)):
            return Problem("non-finite", f"{field} has non-finite values")
    q = np.asarray(message.joint_position_measured)
    outside = np.flatnonzero((q < lower) | (q > upper))
    if len(outside):
        joint = outside[0]
        return Problem(
            "outside the joint limits",
            f"joint {joint + 1} at {q[joint]:.3g} rad, limits [{lower[joint]:.3g}, "
            f"{upper[joint]:.3g}]",
        )
    return None


def joint_motion_problem(
    earlier: Arrival, later: Arrival, velocity_limits: np.ndarray
) -> Problem | None:
    """Why `later`'s measured joints cannot follow `earlier`'s: a joint moved more than
    JUMP_FACTOR x its velocity limit (rad/s) x the utime step, plus JUMP_TOLERANCE; else None."""
    dt = (later.utime - earlier.utime) * 1e-6
    moved = np.abs(
        np.subtract(later.message.joint_position_measured, earlier.message.joint_position_measured)
    )
    allowed = JUMP_FACTOR * np.asarray(velocity_limits) * dt + JUMP_TOLERANCE
    too_far = np.flatnonzero(moved > allowed)
    if len(too_far):
        joint = too_far[0]
        return Problem(
            "jump",
            f"joint {joint + 1} moved {moved[joint]:.3g} rad in {dt * 1e3:.0f} ms, "
            f"limit {velocity_limits[joint]:.3g} rad/s",
        )
    return None


def dlo_points_problem(message: lcmt_scope, num_points: int) -> Problem | None:
    """Why a DLO points message cannot be used (its size is not 2N, non-finite values), or
    None."""
    if message.size != 2 * num_points or len(message.value) != 2 * num_points:
        return Problem(
            "wrong size", f"size {message.size}, expected {2 * num_points} (N = {num_points})"
        )
    if not np.all(np.isfinite(message.value)):
        return Problem("non-finite", "non-finite values")
    return None


def encode_dlo_points(points: np.ndarray, utime: int) -> bytes:
    """An lcmt_scope message of the flattened points (m)."""
    message = lcmt_scope()
    message.utime = int(utime)
    values = np.asarray(points, dtype=float).reshape(-1)
    message.size = len(values)
    message.value = values.tolist()
    return message.encode()


@dataclasses.dataclass(frozen=True)
class LinkState:
    """One channel's messages so far (the abstract state of `LcmMessageInput`).

    Attributes:
        stream: which message is used (message_stream.StreamState).
        used: how many messages were used.
        ignored: how many were ignored, by Problem.kind.
        ignored_since_used: how many were ignored since the latest used one.
        latest_problem: why the latest ignored message was, None before any.
        reported: the total ignored at the latest log report.
        reported_at: when that was, s on the diagram's clock.
    """

    stream: StreamState = dataclasses.field(default_factory=StreamState)
    used: int = 0
    ignored: dict[str, int] = dataclasses.field(default_factory=dict)
    ignored_since_used: int = 0
    latest_problem: Problem | None = None
    reported: int = 0
    reported_at: float = 0.0

    def total_ignored(self) -> int:
        return sum(self.ignored.values())

    def since_used(self) -> str:
        """What arrived since the latest used message, for a fault message."""
        if self.ignored_since_used == 0:
            return "nothing arrived since"
        return (
            f"{self.ignored_since_used} messages arrived since, all ignored, the latest: "
            f"{self.latest_problem}"
        )


def ignored_tallies(channel: str, link: LinkState) -> tuple[SafetyTally, ...]:
    """A SafetyTally "ignored: <kind>" per kind of message `link` ignored so far."""
    latest = link.latest_problem
    return tuple(
        SafetyTally(
            channel,
            f"ignored: {kind}",
            count,
            float("nan"),
            str(latest) if latest is not None and latest.kind == kind else "",
        )
        for kind, count in link.ignored.items()
    )


class LcmMessageInput(LeafSystem):
    """Every ``period`` seconds, handles the channel's pending messages and keeps the latest
    one to use (see the module docstring).

    .. pydrake_system::

        name: LcmMessageInput
        output_ports:
        - message
        - received_at
        - counts
        - since_used
        - safety_events
        - used_arrival
        - sent_at

    ``message`` (abstract) is the latest used message; ``received_at`` the time (s, on this
    diagram's clock) it was handled, -1 before any; ``sent_at`` its utime on this diagram's
    clock (s): ``received_at`` less its age by this computer's system clock when it was used,
    ``time.time() - utime * 1e-6``, so meaningful only for a sender that stamps with a system
    clock synchronised with this one (µs since the Unix epoch, as drake-iiwa-driver and
    `camera-shapes` do), NaN before any; ``counts`` [used, ignored];
    ``since_used`` (abstract str) what arrived since the latest used message (LinkState);
    ``safety_events`` (abstract) a safety.SafetyTally "ignored: <kind>" per kind of ignored
    message (time unknown: NaN; the reason the latest problem's when it is of that kind).
    ``used_arrival`` [received_by, utime] of the latest used message: when this process's LCM
    handler got it (s, `time.monotonic()`) and its sender's stamp (us), NaN before any.

    Args:
        lcm_url: the LCM URL.
        channel: the channel name.
        message_type: the LCM Python type (with .decode and a utime field, us).
        problem: why a decoded message's content is unusable, or None.
        period: the polling period, s.
        clock_slack: how far a message's utime may run ahead of the receiver's clock, s.
        continuity: why a message's content cannot follow the previous used one's, or None.
    """

    def __init__(
        self,
        lcm_url: str,
        channel: str,
        message_type,
        problem: typing.Callable[[typing.Any], Problem | None],
        period: float,
        clock_slack: float,
        continuity: Continuity | None = None,
    ):
        super().__init__()
        self.channel = channel
        self._type = message_type
        self._problem = problem
        self._clock_slack = clock_slack
        self._continuity = continuity
        self._lcm = DrakeLcm(lcm_url)
        # (received after, received by, bytes): see message_stream.Arrival.
        self._inbox: list[tuple[float, float, bytes]] = []
        self._polled_at = time.monotonic()  # When the latest poll of the channel started.
        self._previous_poll = self._polled_at
        # When the first message on the channel was handled (time.monotonic(), s), None before.
        self.first_heard_at: float | None = None
        self._lcm.Subscribe(channel, self._receive)
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(LinkState()))
        self._received_index = self.DeclareDiscreteState(np.array([-1.0]))
        self._sent_index = self.DeclareDiscreteState(np.array([np.nan]))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._poll)
        ticket = {self.abstract_state_ticket(self._state_index)}
        self.DeclareAbstractOutputPort(
            "message",
            lambda: AbstractValue.Make(message_type()),
            self._calc_message,
            prerequisites_of_calc=ticket,
        )
        self.DeclareStateOutputPort("received_at", self._received_index)
        self.DeclareStateOutputPort("sent_at", self._sent_index)
        self.DeclareVectorOutputPort(
            "counts",
            2,
            lambda context, output: output.SetFromVector(
                [self._link(context).used, self._link(context).total_ignored()]
            ),
            prerequisites_of_calc=ticket,
        )
        self.DeclareAbstractOutputPort(
            "since_used",
            lambda: AbstractValue.Make(""),
            lambda context, output: output.set_value(self._link(context).since_used()),
            prerequisites_of_calc=ticket,
        )
        self.DeclareAbstractOutputPort(
            "safety_events",
            lambda: AbstractValue.Make(()),
            lambda context, output: output.set_value(ignored_tallies(channel, self._link(context))),
            prerequisites_of_calc=ticket,
        )
        self.DeclareVectorOutputPort(
            "used_arrival", 2, self._calc_used_arrival, prerequisites_of_calc=ticket
        )

    def wait_for_stream(self, timeout: float, hold_off: float = 0.0) -> LinkState:
        """Block (wall clock) until the stream is ready (`stream_ready`) and return the link's
        state (for `start`); `wait_for_streams` does this for several links at once.

        Raises:
            StationError: naming the channel (and why its messages were ignored, if any were),
                when the stream is not ready within `timeout` s.
        """
        return wait_for_streams([self], timeout, [hold_off])[0]

    def poll_stream(self, link: LinkState, timeout_ms: int = 0) -> LinkState:
        """`link` after the channel's pending messages (waiting up to `timeout_ms` for one)."""
        self._handle(timeout_ms)
        return self._take_inbox(link)

    def stream_ready(self, link: LinkState, hold_off: float = 0.0) -> bool:
        """Whether SETTLE consecutive messages were used, each consistent with the one before,
        and at least `hold_off` s (wall clock) have passed since the first message on the
        channel was heard (any message, used or not)."""
        return link.stream.settled >= SETTLE and time.monotonic() >= self.first_heard_at + hold_off

    def silent_error(self, link: LinkState, timeout: float) -> StationError:
        """The error for a stream not ready within `timeout` s: the channel and what was
        ignored."""
        heard = (
            f"; {link.total_ignored()} messages ignored, the latest: {link.latest_problem}"
            if link.latest_problem is not None
            else ""
        )
        return StationError(
            f"no valid message stream on LCM channel {self.channel} within {timeout:.1f} s "
            f"(is the robot driver or the fake station running, on {self._lcm.get_lcm_url()}?)"
            f"{heard}"
        )

    def start(self, context, link: LinkState) -> None:
        """Put the state found by `wait_for_stream` into a new context, received now (what start-up
        ignored is in the log already)."""
        link = dataclasses.replace(
            link, reported=link.total_ignored(), reported_at=context.get_time()
        )
        context.get_mutable_abstract_state(self._state_index).set_value(link)
        context.SetDiscreteState(self._received_index, [context.get_time()])
        context.SetDiscreteState(self._sent_index, [_sent_at(context.get_time(), link)])

    def _receive(self, data: bytes) -> None:
        now = time.monotonic()
        if self.first_heard_at is None:
            self.first_heard_at = now
        self._inbox.append((self._previous_poll, now, data))

    def _handle(self, timeout_ms: int) -> None:
        """Handle the pending messages, stamped with the window in which they arrived."""
        self._previous_poll, self._polled_at = self._polled_at, time.monotonic()
        self._lcm.HandleSubscriptions(timeout_ms)

    def _link(self, context) -> LinkState:
        return context.get_abstract_state(self._state_index).get_value()

    def _calc_message(self, context, output):
        used = self._link(context).stream.used
        output.set_value(used.message if used is not None else self._type())

    def _calc_used_arrival(self, context, output):
        used = self._link(context).stream.used
        output.SetFromVector([np.nan, np.nan] if used is None else [used.received_by, used.utime])

    def _take_inbox(self, link: LinkState) -> LinkState:
        """The link's state after judging every pending message."""
        stream, used, since_used, latest = (
            link.stream,
            link.used,
            link.ignored_since_used,
            link.latest_problem,
        )
        ignored = collections.Counter(link.ignored)
        for received_after, received_by, data in self._inbox:
            arrival = None
            try:
                message = self._type.decode(data)
            except Exception as error:
                problem = Problem("does not decode", f"{type(error).__name__}: {error}")
            else:
                problem = self._problem(message)
                if problem is None:
                    arrival = Arrival(message, message.utime, received_after, received_by)
                    stream, problem = judge(
                        stream, arrival, self._clock_slack, self._continuity, SETTLE
                    )
            if problem is not None:
                if problem.kind not in ignored:
                    _log.warning("ignored a message on %s: %s", self.channel, problem)
                ignored[problem.kind] += 1
                since_used, latest = since_used + 1, problem
            if arrival is not None and stream.used is arrival:
                used, since_used = used + 1, 0
        self._inbox.clear()
        return dataclasses.replace(
            link,
            stream=stream,
            used=used,
            ignored=dict(ignored),
            ignored_since_used=since_used,
            latest_problem=latest,
        )

    def _poll(self, context, state):
        self._handle(0)
        before = self._link(context)
        link = self._take_inbox(before)
        now = context.get_time()
        if now - link.reported_at >= REPORT_PERIOD:
            total = link.total_ignored()
            if total > link.reported:
                kinds = ", ".join(f"{kind} {count}" for kind, count in link.ignored.items())
                _log.warning(
                    "%s: %d messages ignored in the last %.1f s; in all %d ignored (%s), %d used",
                    self.channel,
                    total - link.reported,
                    now - link.reported_at,
                    total,
                    kinds,
                    link.used,
                )
            link = dataclasses.replace(link, reported=total, reported_at=now)
        state.get_mutable_abstract_state(self._state_index).set_value(link)
        if link.used > before.used:
            state.get_mutable_discrete_state(self._received_index).SetFromVector([now])
            state.get_mutable_discrete_state(self._sent_index).SetFromVector([_sent_at(now, link)])


def _sent_at(now: float, link: LinkState) -> float:
    """The used message's utime on the diagram's clock, s, at diagram time `now` (see
    `LcmMessageInput`); NaN before any."""
    used = link.stream.used
    return np.nan if used is None else now - (time.time() - used.utime * 1e-6)


def wait_for_streams(
    inputs: list[LcmMessageInput], timeout: float, hold_offs: list[float]
) -> list[LinkState]:
    """Poll every input together (no channel's messages wait while another is awaited) until
    each stream is ready (`LcmMessageInput.stream_ready` with its hold-off, s); their states.

    Raises:
        StationError: for the first input, in order, not ready within `timeout` s (wall clock).
    """
    links = [LinkState() for _ in inputs]
    deadline = time.monotonic() + timeout
    while True:
        links = [source.poll_stream(link, 2) for source, link in zip(inputs, links, strict=True)]
        ready = [
            source.stream_ready(link, hold_off)
            for source, link, hold_off in zip(inputs, links, hold_offs, strict=True)
        ]
        if all(ready):
            return links
        if time.monotonic() >= deadline:
            index = ready.index(False)
            raise inputs[index].silent_error(links[index], timeout)


class DloPointsPublisher(LeafSystem):
    """Publishes ``dlo_points`` (2N, m) as lcmt_scope on a channel every ``period`` seconds,
    stamped with the system clock (µs since the epoch): the points are of now, as a camera
    stamps its frame's capture (`shape_stamps.py`).

    Args:
        lcm_url: the LCM URL.
        channel: the channel name (e.g. DLO_POINTS).
        num_points: N.
        period: s.
    """

    def __init__(self, lcm_url: str, channel: str, num_points: int, period: float):
        super().__init__()
        self._lcm = DrakeLcm(lcm_url)
        self._channel = channel
        self._points = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        data = encode_dlo_points(self._points.Eval(context), round(time.time() * 1e6))
        self._lcm.Publish(self._channel, data)
