"""LCM link faults between the (fake) arms and the controller, each injected by the relay
(`dlo-drake lcm-relay`, dlo_drake/hardware/link_faults.py) on the status channels, and what the
controller must do: ride through a transient fault (no watchdog trip for the run's duration,
the bad messages ignored) or trip on a sustained one (exit 3, hold, the reason names the
channel and what was wrong). Every case also checks that no command left the joint or speed
limits and that the log and summary are whole (test_lcm_faults.py)."""

import dataclasses

STATUS = "[IIWA_STATUS_LEFT, IIWA_STATUS_RIGHT]"


@dataclasses.dataclass(frozen=True)
class LcmFaultCase:
    """One case.

    Attributes:
        name: a short identifier.
        fault: the injected fault, for people.
        faults: the relay's --fault mappings.
        trips: True when the watchdog must stop the run, False when the run must ride through.
        reason: what the fault reason must contain (trips only).
        ignored: kinds of problem the controller must report ignoring (message_stream.Problem).
        start_on_command: fault times count from the first command (a fault mid-run) rather
            than from the relay's start (a fault from start-up on).
    """

    name: str
    fault: str
    faults: tuple[str, ...]
    trips: bool = False
    reason: tuple[str, ...] = ()
    ignored: tuple[str, ...] = ()
    start_on_command: bool = False

    @property
    def expected(self) -> str:
        if self.trips:
            return f"watchdog trips: exit 3, hold, reason names {' and '.join(self.reason)}"
        ignored = f", {' and '.join(self.ignored)} ignored" if self.ignored else ""
        return f"rides through: no fault{ignored}"


CASES = [
    LcmFaultCase(
        "status_drop_5",
        "5 % of the status messages dropped",
        (f"{{kind: drop, fraction: 0.05, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_drop_20",
        "20 % of the status messages dropped",
        (f"{{kind: drop, fraction: 0.2, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_delay_50ms",
        "every status 50 ms late",
        (f"{{kind: delay, delay: 0.05, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_duplicates",
        "20 % of the statuses sent twice, the copy 2 ms later",
        (f"{{kind: duplicate, fraction: 0.2, delay: 0.002, channels: {STATUS}}}",),
        ignored=("duplicate",),
    ),
    LcmFaultCase(
        "status_out_of_order",
        "20 % of the statuses swapped with the next one (sent 2 ms after it)",
        (f"{{kind: reorder, fraction: 0.2, delay: 0.002, channels: {STATUS}}}",),
        ignored=("out of order",),
    ),
    LcmFaultCase(
        "status_corrupted_bytes",
        "10 % of the statuses with 4 random bytes flipped, 5 % truncated",
        (
            f"{{kind: corrupt, fraction: 0.1, num_bytes: 4, channels: {STATUS}}}",
            f"{{kind: truncate, fraction: 0.05, channels: {STATUS}}}",
        ),
        ignored=("does not decode",),
    ),
    LcmFaultCase(
        "num_joints_transient",
        "10 % of the statuses rewritten to 6 joints",
        (f"{{kind: num_joints, num_joints: 6, fraction: 0.1, channels: {STATUS}}}",),
        ignored=("wrong size",),
    ),
    LcmFaultCase(
        "num_joints_sustained",
        "every left status rewritten to 6 joints from 1 s into the run",
        ("{kind: num_joints, num_joints: 6, start: 1.0, channels: [IIWA_STATUS_LEFT]}",),
        trips=True,
        reason=("IIWA_STATUS_LEFT", "num_joints 6, expected 7"),
        start_on_command=True,
    ),
    LcmFaultCase(
        "right_arm_silent",
        "no right status from 1 s into the run",
        ("{kind: drop, start: 1.0, channels: [IIWA_STATUS_RIGHT]}",),
        trips=True,
        reason=("IIWA_STATUS_RIGHT", "nothing arrived since"),
        start_on_command=True,
    ),
]
