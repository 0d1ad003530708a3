import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from dlo_drake.cli import main
from dlo_drake.hardware.link_faults import FaultRelay, LinkFaultError, parse_fault

STATUS = "IIWA_STATUS_LEFT"


def status(utime: int) -> bytes:
    message = lcmt_iiwa_status()
    message.utime = utime
    message.num_joints = 7
    for field in lcmt_iiwa_status.__slots__[2:]:
        setattr(message, field, [0.1 * k for k in range(7)])
    return message.encode()


class Loop:
    """A relay between two in-process buses, on a clock the test sets (s)."""

    def __init__(self, *faults: str, seed: int = 0, start_on: str | None = None):
        self.now = 0.0
        self.station, self.controller = DrakeLcm("memq://"), DrakeLcm("memq://")
        self.relay = FaultRelay(
            self.station,
            self.controller,
            [parse_fault(text) for text in faults],
            seed=seed,
            start_on=start_on,
            clock=lambda: self.now,
        )
        self.received: list[tuple[str, bytes]] = []  # What the controller's bus carried.
        self.commands: list[bytes] = []  # What the station's bus carried back.
        self.controller.SubscribeAllChannels(lambda c, data: self.received.append((c, data)))
        self.station.Subscribe("IIWA_COMMAND_LEFT", self.commands.append)

    def send(self, channel: str, data: bytes, at: float) -> None:
        self.now = at
        self.station.Publish(channel, data)
        self.pump()

    def pump(self) -> None:
        self.relay.step(0)
        self.controller.HandleSubscriptions(0)

    def utimes(self) -> list[int]:
        return [lcmt_iiwa_status.decode(d).utime for c, d in self.received if c == STATUS]


def test_without_faults_every_channel_is_forwarded_and_commands_come_back_once():
    """Status and shape go to the controller unchanged, the command goes back to the station
    once (the relay does not forward its own copy again), other channels stay where they are."""
    loop = Loop()
    loop.send(STATUS, status(0), at=0.0)
    loop.send("DLO_POINTS", b"points", at=0.001)
    loop.controller.Publish("IIWA_COMMAND_LEFT", b"command")
    for _ in range(3):
        loop.pump()
        loop.station.HandleSubscriptions(0)
    assert [c for c, _ in loop.received] == [STATUS, "DLO_POINTS", "IIWA_COMMAND_LEFT"]
    assert loop.received[0][1] == status(0) and loop.commands == [b"command"]
    loop.station.Publish("OTHER", b"not forwarded")
    loop.pump()
    assert len(loop.received) == 3
    stats = loop.relay.stats()
    assert stats["back"] == {"IIWA_COMMAND_LEFT": 1}
    assert stats["forward"][STATUS]["forwarded"] == 1


def test_seeded_drops_hit_the_fraction_and_repeat_with_the_seed():
    """20 % drops of 2000 statuses are within 4 standard deviations of 400, counted, and the
    same seed drops the same messages."""
    dropped = []
    for _ in range(2):
        loop = Loop("{kind: drop, fraction: 0.2}", seed=7)
        for k in range(2000):
            loop.send(STATUS, status(5000 * k), at=0.005 * k)
        counts = loop.relay.stats()["forward"][STATUS]
        assert (
            counts["drop"] == counts["received"] - counts["forwarded"] == 2000 - len(loop.utimes())
        )
        dropped.append(sorted(set(range(0, 2000 * 5000, 5000)) - set(loop.utimes())))
    assert abs(len(dropped[0]) - 400) < 4 * np.sqrt(2000 * 0.2 * 0.8)
    assert dropped[0] == dropped[1]


def test_a_delay_holds_each_message_for_its_time():
    """With a 50 ms delay a status is not forwarded 49 ms after it came, and is at 50 ms."""
    loop = Loop("{kind: delay, delay: 0.05}")
    loop.send(STATUS, status(0), at=1.0)
    loop.now = 1.049
    loop.pump()
    assert loop.utimes() == []
    loop.now = 1.050
    loop.pump()
    loop.pump()
    assert loop.utimes() == [0]


def test_duplicates_and_reorders():
    """A duplicate's copy goes its lag after the original; a reordered status goes its lag
    after the next one (there is none before)."""
    loop = Loop("{kind: duplicate, delay: 0.002}")
    loop.send(STATUS, status(0), at=0.0)
    assert loop.utimes() == [0]
    loop.now = 0.002
    loop.pump()
    loop.pump()
    assert loop.utimes() == [0, 0]
    loop = Loop("{kind: reorder, stop: 0.001, delay: 0.002}")
    loop.send(STATUS, status(0), at=0.0)
    loop.now = 0.004
    loop.pump()
    assert loop.utimes() == []
    loop.send(STATUS, status(5000), at=0.005)
    assert loop.utimes() == [5000]
    loop.send(STATUS, status(10000), at=0.007)
    loop.pump()
    assert loop.utimes() == [5000, 0, 10000]


def test_corrupt_truncate_and_num_joints_change_the_bytes():
    """`corrupt` flips exactly the bytes asked for, `truncate` cuts, `num_joints` rewrites a
    status to 6 joints with 6-value arrays."""
    original = status(0)
    for fault, check in (
        (
            "{kind: corrupt, num_bytes: 1}",
            lambda d: (
                len(d) == len(original)
                and sum(a != b for a, b in zip(d, original, strict=True)) == 1
            ),
        ),
        ("{kind: truncate}", lambda d: len(d) < len(original)),
        (
            "{kind: num_joints, num_joints: 6}",
            lambda d: (
                lcmt_iiwa_status.decode(d).num_joints == 6
                and len(lcmt_iiwa_status.decode(d).joint_position_measured) == 6
            ),
        ),
    ):
        loop = Loop(fault)
        for k in range(20):
            loop.send(STATUS, original, at=0.005 * k)
        loop.pump()
        assert len(loop.received) == 20 and all(check(d) for _, d in loop.received), fault


def test_fault_windows_count_from_the_start_on_channel_and_name_channels():
    """A drop from 0.0975 s on IIWA_STATUS_LEFT only, with times from the first command:
    nothing is dropped before the command nor in the window's first 0.0975 s, every left status
    after, no right one."""
    loop = Loop(
        "{kind: drop, channels: [IIWA_STATUS_LEFT], start: 0.0975}",
        start_on="IIWA_COMMAND_LEFT",
    )
    for k in range(40):
        if k == 10:
            loop.controller.Publish("IIWA_COMMAND_LEFT", b"command")
        loop.send(STATUS, status(5000 * k), at=0.005 * k)
        loop.send("IIWA_STATUS_RIGHT", status(5000 * k), at=0.005 * k)
    # The command is handled at k = 10 (t = 0.05 s): left statuses stop from k = 30.
    assert loop.utimes() == [5000 * k for k in range(30)]
    assert sum(c == "IIWA_STATUS_RIGHT" for c, _ in loop.received) == 40


@pytest.mark.parametrize(
    "text, message",
    [
        ("{kind: jam}", "kind must be one of drop, delay"),
        ("{kind: drop, fraction: 1.5}", "fraction must be in [0, 1], got 1.5"),
        ("{kind: drop, fraction: half}", "fraction must be a number, got 'half'"),
        ("{kind: drop, chanels: [A]}", "unknown field 'chanels' (known: kind, channels"),
        ("{kind: drop, start: 2, stop: 1}", "0 <= start < stop, got start 2.0, stop 1.0"),
        ("[drop]", "expected a mapping"),
        ("{kind: drop", "not valid YAML"),
    ],
)
def test_bad_fault_specifications_are_named(text, message):
    """Each mistake in a --fault mapping gives one message naming the field."""
    with pytest.raises(LinkFaultError) as error:
        parse_fault(text)
    assert str(error.value).startswith(f"--fault {text}: ") and message in str(error.value)


def test_the_command_line_relay_rejects_mistakes_with_exit_2(capsys):
    """`dlo-drake lcm-relay` exits 2 with one line for one bus given twice, a bad fault or a
    channel both ways."""
    url = "udpm://239.255.76.67:7990?ttl=0"
    assert main(["lcm-relay", "--station-url", url, "--controller-url", url]) == 2
    assert "the relay needs two buses" in capsys.readouterr().err
    args = ["lcm-relay", "--station-url", url, "--controller-url", "memq://"]
    assert main([*args, "--fault", "{kind: jam}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kind must be one of" in err
    assert main([*args, "--forward-channel", "IIWA_COMMAND_LEFT"]) == 2
    assert "channels both forward and back: IIWA_COMMAND_LEFT" in capsys.readouterr().err
