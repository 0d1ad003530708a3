import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from dlo_drake.hardware.lcm_io import LcmMessageInput, iiwa_status_problem, joint_motion_problem
from dlo_drake.plants.arm_rig import StationError

CHANNEL = "IIWA_STATUS_LEFT"
LOWER, UPPER = np.full(7, -2.0), np.full(7, 2.0)  # rad
VELOCITY = np.full(7, 1.0)  # rad/s


def status_bytes(num_joints: int, position: float, utime: int) -> bytes:
    message = lcmt_iiwa_status()
    message.utime = utime
    message.num_joints = num_joints
    for field in (
        "joint_position_commanded",
        "joint_position_ipo",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
        "joint_velocity_estimated",
    ):
        setattr(message, field, [0.0] * num_joints)
    message.joint_position_measured = [position] * num_joints
    return message.encode()


def status_input(url: str) -> LcmMessageInput:
    return LcmMessageInput(
        url,
        CHANNEL,
        lcmt_iiwa_status,
        lambda message: iiwa_status_problem(message, LOWER, UPPER),
        0.005,
        clock_slack=0.05,
        continuity=lambda earlier, later: joint_motion_problem(earlier, later, VELOCITY),
    )


def test_bad_duplicate_older_and_jumping_statuses_are_ignored_and_counted(caplog):
    """Garbage, a 3-joint status, one outside the limits, a duplicate, an older one and a jump
    of 0.5 rad in 5 ms are ignored and counted, never raised; the newest good status is used
    and `since_used` tells what came after it."""
    system = status_input("memq://lcm_io_test")
    bus: DrakeLcm = system._lcm  # memq is per DrakeLcm instance: publish on the system's own.
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    settled = [status_bytes(7, 0.100, 5_000 * k) for k in range(3)]  # A settled stream.
    for data in (
        *settled,
        b"\x00garbage\xff",
        status_bytes(3, 0.100, 15_000),
        status_bytes(7, 2.500, 15_000),
        status_bytes(7, 0.101, 15_000),
        status_bytes(7, 0.101, 15_000),
        status_bytes(7, 0.100, 10_000),
        status_bytes(7, 0.601, 20_000),
    ):
        bus.Publish(CHANNEL, data)
    simulator.AdvanceTo(0.001)
    np.testing.assert_array_equal(system.GetOutputPort("counts").Eval(context), [4, 6])
    latest = system.GetOutputPort("message").Eval(context)
    assert latest.utime == 15_000 and list(latest.joint_position_measured) == [0.101] * 7
    assert system.GetOutputPort("received_at").Eval(context)[0] == 0.0
    since = system.GetOutputPort("since_used").Eval(context)
    assert since.startswith("3 messages arrived since, all ignored, the latest: jump (joint 1")
    warned = {
        record.getMessage().split(": ")[1].split(" (")[0]
        for record in caplog.records
        if record.getMessage().startswith("ignored a message on")
    }
    assert warned == {
        "does not decode",
        "wrong size",
        "outside the joint limits",
        "duplicate",
        "out of order",
        "jump",
    }
    simulator.AdvanceTo(1.01)  # Then a count once a second.
    assert caplog.records[-1].getMessage() == (
        "IIWA_STATUS_LEFT: 6 messages ignored in the last 1.0 s; in all 6 ignored (does not "
        "decode 1, wrong size 1, outside the joint limits 1, duplicate 1, out of order 1, "
        "jump 1), 4 used"
    )


def test_the_stream_must_settle_before_start_up():
    """Start-up needs three consistent statuses in a row; a stream of wrong-size statuses
    fails, naming the channel and the problem."""
    system = status_input("memq://lcm_io_settle")
    bus: DrakeLcm = system._lcm
    for k in range(3):
        bus.Publish(CHANNEL, status_bytes(7, 0.1, 5_000 * k))
    link = system.wait_for_stream(timeout=0.5)
    assert link.stream.settled == 3 and link.used == 3
    bad = status_input("memq://lcm_io_bad")
    for k in range(5):
        bad._lcm.Publish(CHANNEL, status_bytes(6, 0.1, 5_000 * k))
    with pytest.raises(
        StationError,
        match=r"IIWA_STATUS_LEFT .*5 messages ignored, the latest: wrong size \(num_joints 6",
    ):
        bad.wait_for_stream(timeout=0.1)
