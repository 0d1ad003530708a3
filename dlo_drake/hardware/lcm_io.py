"""LCM input and output systems that a bad message cannot crash.

`LcmMessageInput` polls one channel, keeps the latest message that decodes and passes its
validation, and counts (and warns about) the others: garbage bytes or a status of the wrong size
are ignored, never raised. `DloPointsPublisher` sends the DLO points as `drake.lcmt_scope`
(utime, size = 2N, value = [x1, y1, x2, y2, ...] in m), the shape source of the fake station.
"""

import logging
import time
import typing

import numpy as np
from drake import lcmt_iiwa_status, lcmt_scope
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import LeafSystem

from dlo_drake.plants.arm_rig import StationError

_log = logging.getLogger("dlo_drake.hardware")


def iiwa_status_problem(message: lcmt_iiwa_status, num_joints: int = 7) -> str | None:
    """Why an iiwa status cannot be used (wrong joint count, array sizes, non-finite), or None."""
    if message.num_joints != num_joints:
        return f"num_joints {message.num_joints}, expected {num_joints}"
    for field in ("joint_position_measured", "joint_velocity_estimated"):
        values = getattr(message, field)
        if len(values) != num_joints or not np.all(np.isfinite(values)):
            return f"{field} has {len(values)} values or non-finite ones"
    return None


def dlo_points_problem(message: lcmt_scope, num_points: int) -> str | None:
    """Why a DLO points message cannot be used, or None."""
    if message.size != 2 * num_points or len(message.value) != 2 * num_points:
        return f"size {message.size}, expected {2 * num_points} (N = {num_points} points)"
    if not np.all(np.isfinite(message.value)):
        return "non-finite values"
    return None


def encode_dlo_points(points: np.ndarray, utime: int) -> bytes:
    """An lcmt_scope message of the flattened points (m)."""
    message = lcmt_scope()
    message.utime = int(utime)
    values = np.asarray(points, dtype=float).reshape(-1)
    message.size = len(values)
    message.value = values.tolist()
    return message.encode()


class LcmMessageInput(LeafSystem):
    """Every ``period`` seconds, handles the channel's pending messages and keeps the latest
    valid one.

    .. pydrake_system::

        name: LcmMessageInput
        output_ports:
        - message
        - received_at
        - counts

    ``message`` (abstract) is the latest valid message; ``received_at`` the time (s, on this
    diagram's clock) it was handled, -1 before any; ``counts`` [valid, rejected].

    Args:
        lcm_url: the LCM URL.
        channel: the channel name.
        message_type: the LCM Python type (with .decode).
        problem: returns why a decoded message is unusable, or None.
        period: the polling period, s.
    """

    def __init__(
        self,
        lcm_url: str,
        channel: str,
        message_type,
        problem: typing.Callable[[object], str | None],
        period: float,
    ):
        super().__init__()
        self.channel = channel
        self._type = message_type
        self._problem = problem
        self._lcm = DrakeLcm(lcm_url)
        self._inbox: list[bytes] = []
        self._lcm.Subscribe(channel, self._inbox.append)
        self._message_index = self.DeclareAbstractState(AbstractValue.Make(message_type()))
        self._received_index = self.DeclareDiscreteState(np.array([-1.0]))
        self._counts_index = self.DeclareDiscreteState(np.zeros(2))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._poll)
        self.DeclareAbstractOutputPort(
            "message",
            lambda: AbstractValue.Make(message_type()),
            lambda context, output: output.set_value(
                context.get_abstract_state(self._message_index).get_value()
            ),
            prerequisites_of_calc={self.abstract_state_ticket(self._message_index)},
        )
        self.DeclareStateOutputPort("received_at", self._received_index)
        self.DeclareStateOutputPort("counts", self._counts_index)

    def wait_for_first(self, timeout: float):
        """Block (wall clock) until a valid message arrives and return it.

        Raises:
            StationError: naming the channel, when none arrives within `timeout` s.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self._lcm.HandleSubscriptions(10)
            valid, _ = self._take_inbox()
            if valid:
                return valid[-1]
        raise StationError(
            f"no valid message on LCM channel {self.channel} within {timeout:.1f} s "
            f"(is the robot driver or the fake station running, on {self._lcm.get_lcm_url()}?)"
        )

    def start(self, context, message) -> None:
        """Put the message found by `wait_for_first` into a new context, received at t = 0."""
        context.get_mutable_abstract_state(self._message_index).set_value(message)
        context.SetDiscreteState(self._received_index, [context.get_time()])
        context.SetDiscreteState(self._counts_index, [1.0, 0.0])

    def _take_inbox(self):
        valid, rejected = [], 0
        for data in self._inbox:
            try:
                message = self._type.decode(data)
            except Exception:  # noqa: BLE001  (any decoding failure is a bad message)
                message, reason = None, "it does not decode"
            else:
                reason = self._problem(message)
            if reason is None:
                valid.append(message)
            else:
                rejected += 1
                _log.warning("ignored a message on %s: %s", self.channel, reason)
        self._inbox.clear()
        return valid, rejected

    def _poll(self, context, state):
        self._lcm.HandleSubscriptions(0)
        valid, rejected = self._take_inbox()
        counts = context.get_discrete_state(self._counts_index).get_value()
        state.get_mutable_discrete_state(self._counts_index).SetFromVector(
            counts + [len(valid), rejected]
        )
        if valid:
            state.get_mutable_abstract_state(self._message_index).set_value(valid[-1])
            state.get_mutable_discrete_state(self._received_index).SetFromVector(
                [context.get_time()]
            )


class DloPointsPublisher(LeafSystem):
    """Publishes ``dlo_points`` (2N, m) as lcmt_scope on a channel every ``period`` seconds.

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
        data = encode_dlo_points(self._points.Eval(context), round(context.get_time() * 1e6))
        self._lcm.Publish(self._channel, data)
