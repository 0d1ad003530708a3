from dlo_drake.hardware.message_stream import Arrival, Problem, StreamState, inconsistency, judge

SLACK = 0.05  # s
SETTLE = 2


def arrival(utime_ms: float, handled_ms: float, value: float = 0.0, window_ms=1.0) -> Arrival:
    """A message handled at `handled_ms` by a poll `window_ms` after the previous one."""
    return Arrival(value, round(utime_ms * 1e3), (handled_ms - window_ms) * 1e-3, handled_ms * 1e-3)


def no_jump(earlier: Arrival, later: Arrival) -> Problem | None:
    """A value may change by at most 1 per second of utime."""
    if abs(later.message - earlier.message) > (later.utime - earlier.utime) * 1e-6:
        return Problem("jump", "too fast")
    return None


def feed(arrivals: list[Arrival]) -> tuple[StreamState, list[str | None]]:
    state, kinds = StreamState(), []
    for item in arrivals:
        state, problem = judge(state, item, SLACK, no_jump, SETTLE)
        kinds.append(problem.kind if problem else None)
    return state, kinds


def test_a_steady_stream_is_used_and_settles():
    """Messages 5 ms apart, handled on time, are all used; `settled` counts them."""
    state, kinds = feed([arrival(5 * k, 5 * k + 1) for k in range(4)])
    assert kinds == [None] * 4
    assert state.settled == 4 and state.used.utime == 15_000


def test_duplicates_and_older_messages_are_ignored_never_applied():
    """A duplicate and a reordered older message are ignored; the used message stays the
    newest one (no jump back)."""
    state, kinds = feed(
        [arrival(0, 0), arrival(10, 10), arrival(10, 10.5), arrival(5, 11), arrival(15, 15)]
    )
    assert kinds == [None, None, "duplicate", "out of order", None]
    assert state.settled == 3
    assert state.used.utime == 15_000


def test_a_utime_ahead_of_the_clock_is_ignored_and_the_stream_goes_on():
    """A lone message whose utime advanced 200 ms in 5 ms of receiver time (a flipped byte) is
    ignored, and the next good message is used."""
    state, kinds = feed(
        [arrival(-5, -5), arrival(0, 0), arrival(205, 5), arrival(10, 10), arrival(15, 15)]
    )
    assert kinds == [None, None, "ahead of the clock", None, None]
    assert state.used.utime == 15_000 and state.candidate is None


def test_a_move_confirmed_by_the_next_message_is_used():
    """When the used message was delivered 300 ms late (a delay on the way), the first prompt
    message looks ahead of the clock; the next one agrees with it, so it is used."""
    state, kinds = feed([arrival(0, 300), arrival(5, 300), arrival(310, 310), arrival(315, 315)])
    assert kinds == [None, None, "ahead of the clock", None]
    assert state.used.utime == 315_000 and state.settled == 3


def test_a_content_jump_is_ignored_unless_confirmed():
    """A value jump (a corrupted number) is ignored; a real move (two agreeing messages) is
    used."""
    settled = [arrival(-5, -5), arrival(0, 0)]
    _, kinds = feed([*settled, arrival(5, 5, value=3.0), arrival(10, 10)])
    assert kinds == [None, None, "jump", None]
    state, kinds = feed([*settled, arrival(5, 5, value=3.0), arrival(10, 10, value=3.0)])
    assert kinds == [None, None, "jump", None] and state.used.message == 3.0


def test_a_bad_first_message_cannot_block_the_stream_while_it_settles():
    """A first message with a utime far ahead (a flipped byte) is dropped by the next good one
    while the stream settles: the good ones are used and it settles."""
    state, kinds = feed([arrival(9e9, 0), arrival(5, 5), arrival(10, 10), arrival(12, 12)])
    assert kinds == [None, "out of order", None, None]
    assert state.used.utime == 12_000 and state.settled == 3


def test_inconsistency_reports_the_advance_and_elapsed_time():
    """The clock problem names how far utime advanced in how much receiver time."""
    problem = inconsistency(arrival(0, 0), arrival(100, 20), SLACK, None)
    assert str(problem) == "ahead of the clock (utime advanced 100 ms in 21 ms)"
    assert inconsistency(arrival(0, 0), arrival(60, 20), SLACK, None) is None


def test_a_backlog_handled_after_a_stall_is_on_the_clock():
    """A message handled in the first poll after a 1 s stall may have arrived any time in that
    second: 300 ms of utime since the one handled just after it is not ahead of the clock."""
    first = arrival(0, 1000, window_ms=1000)
    assert inconsistency(first, arrival(300, 1000, window_ms=1000), SLACK, None) is None
