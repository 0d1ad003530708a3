import time

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.hardware.command_timing import CommandTimingRecorder
from dlo_drake.hardware.lcm_io import LcmMessageInput, iiwa_status_problem

CHANNEL = "IIWA_STATUS_LEFT"
PERIOD = 0.005


def status_bytes(utime: int) -> bytes:
    message = lcmt_iiwa_status()
    message.utime = utime
    message.num_joints = 7
    for field in (
        "joint_position_commanded",
        "joint_position_ipo",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
        "joint_velocity_estimated",
    ):
        setattr(message, field, [0.0] * 7)
    message.joint_position_measured = [0.1] * 7
    return message.encode()


def recorder_loop(url: str, capacity: int = 1000):
    builder = DiagramBuilder()
    lower, upper = np.full(7, -2.0), np.full(7, 2.0)
    link = builder.AddSystem(
        LcmMessageInput(
            url,
            CHANNEL,
            lcmt_iiwa_status,
            lambda message: iiwa_status_problem(message, lower, upper),
            PERIOD,
            clock_slack=0.05,
        )
    )
    recorder = builder.AddSystem(CommandTimingRecorder([CHANNEL], PERIOD, capacity))
    velocity = builder.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0, 0.0, -0.01, 0.0]))
    builder.Connect(
        link.GetOutputPort("used_arrival"), recorder.GetInputPort(f"{CHANNEL}.used_arrival")
    )
    builder.Connect(velocity.get_output_port(), recorder.GetInputPort("gripper_velocity_command"))
    return Simulator(builder.Build()), link, recorder


def test_each_row_holds_the_status_used_when_it_was_recorded():
    """Before any status the row's link columns are NaN; after three statuses, the rows name
    the newest one used (its utime) and when this process handled it, before the row's wall
    time; the moving flags follow the commanded velocities (gripper 2 only)."""
    simulator, link, recorder = recorder_loop("memq://command_timing_test")
    simulator.AdvanceTo(2 * PERIOD)
    before = recorder.samples()
    assert before.shape == (3, len(recorder.columns()))  # t = 0, 5, 10 ms
    assert np.isnan(before[:, 2:4]).all()
    published_at = time.monotonic()
    for k in range(3):
        link._lcm.Publish(CHANNEL, status_bytes(5_000 * (k + 1)))
    simulator.AdvanceTo(5 * PERIOD)
    rows = recorder.samples()
    columns = recorder.columns()
    assert columns == [
        "wall_s",
        "time_s",
        f"{CHANNEL}.received_by_s",
        f"{CHANNEL}.utime_us",
        "gripper1_moving",
        "gripper2_moving",
    ]
    np.testing.assert_allclose(rows[:, 1], PERIOD * np.arange(6))
    assert np.all(np.diff(rows[:, 0]) >= 0)
    used = rows[np.isfinite(rows[:, 3])]
    assert len(used) >= 1 and used[-1, 3] == 15_000
    assert np.all((used[:, 2] >= published_at) & (used[:, 2] <= used[:, 0]))
    np.testing.assert_array_equal(rows[:, 4:], [[0.0, 1.0]] * 6)


def test_the_recorder_keeps_the_latest_rows():
    simulator, _, recorder = recorder_loop("memq://command_timing_capacity", capacity=4)
    simulator.AdvanceTo(10 * PERIOD)
    np.testing.assert_allclose(recorder.samples()[:, 1], PERIOD * np.arange(7, 11))
