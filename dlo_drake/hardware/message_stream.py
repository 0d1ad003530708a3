"""Which messages of a timestamped stream to use: newer, once, on a plausible clock.

A robot's status (or the shape) arrives as a stream of messages stamped by the sender (`utime`,
us). A message is used only when it is consistent with the last one used:
- newer: a duplicate or an older message (reordered on the way) is ignored, so the measured
  state never jumps back;
- on the clock: its utime advanced at most the time between the two arrivals plus
  `clock_slack` (the sender cannot run ahead of real time; a flipped byte in utime can). A
  message is known to have arrived between two polls of the channel, so a receiver that
  stalled and then handles a backlog at once does not see its messages as ahead;
- continuous: a type-specific check, e.g. no joint moved faster than its limit allows.
LCM carries no checksum, so these checks are what catches corrupted bytes that still decode.

A newer message that fails a check is kept as the candidate: when the next message is
consistent with the candidate (and not with the last one used), two messages agree that the
stream moved (a delay on the way ended, the robot really is there) and it is used. A lone
corrupted message is never confirmed: the next good one is consistent with the last one used.

Until the stream has settled (`settle` consecutive consistent messages, at start-up), an
inconsistent message starts the run again from itself: the earlier ones may be the bad ones
(a first message with a corrupted utime far ahead would otherwise block every later one).
"""

import dataclasses
import typing


@dataclasses.dataclass(frozen=True)
class Problem:
    """Why a message is not used: a short countable `kind` and a `detail` for people."""

    kind: str
    detail: str

    def __str__(self) -> str:
        return f"{self.kind} ({self.detail})"


@dataclasses.dataclass(frozen=True)
class Arrival:
    """A decoded message, its sender's timestamp and when it arrived.

    Attributes:
        message: the decoded message.
        utime: the sender's timestamp, us.
        received_after: a time before which it had not arrived (the previous poll of the
            channel), s on a monotonic clock.
        received_by: when it was handled, s on the same clock.
    """

    message: typing.Any
    utime: int
    received_after: float
    received_by: float


# Why `later` cannot follow `earlier` in the stream's content, or None.
Continuity = typing.Callable[[Arrival, Arrival], Problem | None]


@dataclasses.dataclass(frozen=True)
class StreamState:
    """The stream as judged so far.

    Attributes:
        used: the latest message used, None before any.
        candidate: the latest newer message inconsistent with `used`, waiting for confirmation.
        settled: how many consecutive messages were used, each consistent with the one before
            or confirmed (a run restarts at 1 only while settling).
    """

    used: Arrival | None = None
    candidate: Arrival | None = None
    settled: int = 0


def inconsistency(
    earlier: Arrival, later: Arrival, clock_slack: float, continuity: Continuity | None
) -> Problem | None:
    """Why `later` cannot follow `earlier` (order, clock, content), or None."""
    if later.utime == earlier.utime:
        return Problem("duplicate", f"utime {later.utime} us already seen")
    if later.utime < earlier.utime:
        return Problem("out of order", f"utime {later.utime} us older than {earlier.utime} us")
    advance = (later.utime - earlier.utime) * 1e-6
    elapsed = later.received_by - earlier.received_after
    if advance > elapsed + clock_slack:
        return Problem(
            "ahead of the clock",
            f"utime advanced {advance * 1e3:.0f} ms in {elapsed * 1e3:.0f} ms",
        )
    return continuity(earlier, later) if continuity is not None else None


def judge(
    state: StreamState,
    arrival: Arrival,
    clock_slack: float,
    continuity: Continuity | None,
    settle: int,
) -> tuple[StreamState, Problem | None]:
    """The stream's next state and the problem found, if any (see the module docstring).

    With a problem, `arrival` is not used, except while the stream settles: then it is, and the
    problem says why the run before it was dropped. `arrival` is used when the new state's
    `used` is it.
    """
    if state.used is None:
        return StreamState(used=arrival, settled=1), None
    problem = inconsistency(state.used, arrival, clock_slack, continuity)
    if problem is None:
        return StreamState(used=arrival, settled=state.settled + 1), None
    if state.settled < settle:
        return StreamState(used=arrival, settled=1), problem
    if arrival.utime <= state.used.utime:
        return state, problem
    if (
        state.candidate is not None
        and inconsistency(state.candidate, arrival, clock_slack, continuity) is None
    ):
        return StreamState(used=arrival, settled=state.settled + 1), None
    return dataclasses.replace(state, candidate=arrival), problem
