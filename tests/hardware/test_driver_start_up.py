"""The controller against the emulated drake-iiwa-driver (fake station), over LCM across two
processes: it survives the driver's start-up in either start order, an early command trips the
guard, a torque stop on one arm holds the other and stops the run, one driver serves both."""

import json
import time

import numpy as np
import pytest
from drake import lcmt_iiwa_command
from hardware.driver_start_up import (
    Listener,
    lcm_url,
    processes,
    run_process,
    start_order,
    station_process,
    wait_for,
)

GUARD_MESSAGE = "First command received within guard time.  Aborting."


@pytest.mark.parametrize(
    "first, flags",
    [
        ("controller", ()),
        ("station", ()),
        # Host stamps from the first status: only the controller's own hold-off keeps the guard.
        ("controller", ("--sync-measurements", "0")),
    ],
)
def test_either_start_order_converges_without_tripping_the_guard(tmp_path, first, flags):
    """Controller first (the station 1 s later) or station first: U1 converges and the station
    is still running when the run ends, its guard never tripped."""
    result = start_order(first, 1.0, tmp_path, flags)
    assert result.run_exit == 0, (tmp_path / "run.log").read_text()[-2000:]
    assert result.outcome == "converged"
    assert result.station_exit is None, result.station_output
    assert GUARD_MESSAGE not in result.station_output


def test_a_command_within_the_guard_makes_the_station_exit(tmp_path):
    """A command 0 s after the first status: the station exits 3 with the driver's message."""
    url = lcm_url()
    with processes() as started:
        started.append(station_process(url, tmp_path / "station.log"))
        listener = Listener(url, ["IIWA_STATUS_LEFT"])
        assert listener.poll_until(lambda: listener.messages["IIWA_STATUS_LEFT"], 60.0)
        status = listener.messages["IIWA_STATUS_LEFT"][0][1]
        assert status.utime == -1  # The clock sync has not settled yet.
        command = lcmt_iiwa_command()
        command.utime = 1
        command.num_joints = 7
        command.joint_position = list(status.joint_position_measured)
        command.num_torques = 0
        listener._bus.Publish("IIWA_COMMAND_LEFT", command.encode())
        exit_code = wait_for(started[0], 20.0)
    output = (tmp_path / "station.log").read_text()
    assert exit_code == 3, output
    assert f"driver of IIWA_STATUS_LEFT: {GUARD_MESSAGE}" in output


def test_a_torque_stop_on_one_arm_holds_the_other_and_stops_the_run(tmp_path):
    """A 200 N push down on the left tool from 4 s: that driver stops ("Robot0 is in an unsafe
    state"), the run exits 3 naming IIWA_STATUS_LEFT, the right arm's commands hold."""
    url = lcm_url()
    listener = Listener(url, ["IIWA_COMMAND_RIGHT"])
    with processes() as started:
        started.append(
            station_process(url, tmp_path / "station.log", "--push", "left,4.0,0,0,-200")
        )
        started.append(run_process(url, tmp_path / "run"))
        deadline = time.monotonic() + 90
        while started[1].poll() is None and time.monotonic() < deadline:
            listener.poll_until(lambda: False, 0.05)
        exit_code = wait_for(started[1], 5.0)
        listener.poll_until(lambda: False, 0.2)
    station = (tmp_path / "station.log").read_text()
    assert "driver of IIWA_STATUS_LEFT: Robot0 is in an unsafe state." in station
    assert "IIWA_STATUS_RIGHT: Robot0" not in station
    assert exit_code == 3, (tmp_path / "run.log").read_text()[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["outcome"] == "fault"
    assert "no valid message on IIWA_STATUS_LEFT (iiwa_left, gripper 1)" in summary["reason"]
    trip_utime = (summary["simulated_time_s"] - 0.05) * 1e6  # The run's 50 ms hold.
    held = np.array(
        [
            m.joint_position
            for _, m in listener.messages["IIWA_COMMAND_RIGHT"]
            if m.utime >= trip_utime
        ]
    )
    assert len(held) > 0
    np.testing.assert_array_equal(held.max(axis=0), held.min(axis=0))


def test_one_driver_for_both_arms_converges(tmp_path):
    """`--num-robots 2` and `driver_num_robots: 2`: 14-joint statuses on IIWA_STATUS, U1
    converges."""
    url = lcm_url()
    listener = Listener(url, ["IIWA_STATUS"])
    with processes() as started:
        started.append(station_process(url, tmp_path / "station.log", "--num-robots", "2"))
        started.append(run_process(url, tmp_path / "run", "driver_num_robots: 2"))
        assert listener.poll_until(lambda: listener.messages["IIWA_STATUS"], 60.0)
        exit_code = wait_for(started[1])
    assert listener.messages["IIWA_STATUS"][0][1].num_joints == 14
    assert exit_code == 0, (tmp_path / "run.log").read_text()[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["outcome"] == "converged"
    assert set(summary["lcm_links"]) == {"IIWA_STATUS", "DLO_POINTS"}
