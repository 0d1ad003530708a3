"""When each arm command goes out, and which status it was computed from.

`CommandTimingRecorder` runs a periodic publish event at the command publishers' period and
offset, so Drake dispatches it together with their publishes, on the same state: at each
command it records the wall time, the status each link had used by then (when this process's
LCM handler got it, and its sender's utime) and whether each gripper was commanded to move.
`benchmarks/lcm_loop.py` reads `samples()` to measure the age of the status behind every
command and the delay from a commanded gripper motion to the measured joints' motion.
"""

import collections
import time

import numpy as np
from pydrake.systems.framework import LeafSystem

# About 5.5 minutes of commands at 200 Hz; older rows are dropped.
CAPACITY = 1 << 16


class CommandTimingRecorder(LeafSystem):
    """Records one row per command period (see the module docstring); nothing is logged.

    .. pydrake_system::

        name: CommandTimingRecorder
        input_ports:
        - <channel>.used_arrival (one per status link)
        - gripper_velocity_command

    ``<channel>.used_arrival`` is `LcmMessageInput`'s [received_by (s, time.monotonic()),
    utime (us)]; ``gripper_velocity_command`` the 6 velocities [vx1, vy1, w1, vx2, vy2, w2]
    (m/s, rad/s) sent to the arms' command path.

    Args:
        channels: the status links' channel names, in order.
        period: the command period, s.
        capacity: how many rows are kept (the latest ones).
    """

    def __init__(self, channels: list[str], period: float, capacity: int = CAPACITY):
        super().__init__()
        self.channels = list(channels)
        self._arrivals = [self.DeclareVectorInputPort(f"{c}.used_arrival", 2) for c in channels]
        self._velocity = self.DeclareVectorInputPort("gripper_velocity_command", 6)
        self._rows: collections.deque = collections.deque(maxlen=capacity)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._record)

    def columns(self) -> list[str]:
        """The names of `samples()`'s columns."""
        names = ["wall_s", "time_s"]
        for channel in self.channels:
            names += [f"{channel}.received_by_s", f"{channel}.utime_us"]
        return [*names, "gripper1_moving", "gripper2_moving"]

    def samples(self) -> np.ndarray:
        """(rows, columns) of the recorded commands: the wall time (s, time.monotonic()), the
        diagram's time (s), each link's used status [received_by (s), utime (us)] (NaN before
        any), and 1.0 where gripper 1 / 2 was commanded a nonzero velocity, else 0.0."""
        return np.array(self._rows, dtype=float).reshape(-1, len(self.columns()))

    def _record(self, context):
        now = time.monotonic()
        velocity = self._velocity.Eval(context)
        row = [now, context.get_time()]
        for port in self._arrivals:
            row.extend(port.Eval(context))
        row.append(float(np.any(velocity[:3] != 0.0)))
        row.append(float(np.any(velocity[3:] != 0.0)))
        self._rows.append(row)
