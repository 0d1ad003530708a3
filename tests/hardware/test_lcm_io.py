import numpy as np
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from dlo_drake.hardware.lcm_io import LcmMessageInput, iiwa_status_problem


def status_bytes(num_joints: int, position: float) -> bytes:
    message = lcmt_iiwa_status()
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


def test_garbage_and_wrong_size_status_are_ignored():
    """Garbage bytes and a 3-joint status are counted as rejected, never raised, and the
    latest valid status is kept."""
    url = "memq://lcm_io_test"
    system = LcmMessageInput(url, "IIWA_STATUS_LEFT", lcmt_iiwa_status, iiwa_status_problem, 0.005)
    # memq is per DrakeLcm instance: publish through the subscriber's own bus.
    bus: DrakeLcm = system._lcm
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    for data in (
        status_bytes(7, 0.1),
        b"\x00garbage\xff",
        status_bytes(3, 0.5),
        status_bytes(7, 0.2),
    ):
        bus.Publish("IIWA_STATUS_LEFT", data)
    simulator.AdvanceTo(0.001)
    np.testing.assert_array_equal(system.GetOutputPort("counts").Eval(context), [2, 2])
    latest = system.GetOutputPort("message").Eval(context)
    assert list(latest.joint_position_measured) == [0.2] * 7
    assert system.GetOutputPort("received_at").Eval(context)[0] == 0.0
