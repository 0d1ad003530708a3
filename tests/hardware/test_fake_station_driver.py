"""The fake station's emulated drake-iiwa-driver, in process over memq: each behaviour of
kuka_driver.cc and its switch (dlo_drake.hardware.kuka_driver_emulator)."""

import dataclasses
import time

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_iiwa_status_telemetry

from dlo_drake.hardware.fake_station import FakeStation
from dlo_drake.hardware.kuka_driver_emulator import GUARD_MESSAGE, DriverAbort, DriverBehaviour
from dlo_drake.hardware.tool_loads import ToolPush
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes

LCM_FILE = "diagrams/iiwa_lcm.yaml"


def make_station(name: str, behaviour=None, push=None, num_robots: int = 1) -> FakeStation:
    scenario = load_scenario(LCM_FILE, "U1")
    scenario.plant.driver_num_robots = num_robots
    initial, _ = task_shapes(scenario)
    return FakeStation(
        scenario.plant,
        scenario.dlo_params(),
        initial,
        None,
        None,
        behaviour,
        push,
        realtime_rate=0.0,
        lcm_url=f"memq://{name}",
    )


def record(station: FakeStation, channel: str, kind) -> list:
    messages = []
    station.lcm.Subscribe(channel, lambda data: messages.append(kind.decode(data)))
    return messages


def command(q, utime: int = 1) -> bytes:
    message = lcmt_iiwa_command()
    message.utime = utime
    message.num_joints = len(q)
    message.joint_position = list(q)
    return message.encode()


def driver_output(station: FakeStation, index: int, arm: str) -> np.ndarray:
    driver = station.drivers[index]
    return driver.GetOutputPort(f"{arm}.position").Eval(
        driver.GetMyContextFromRoot(station.simulator.get_context())
    )


def test_stamps_telemetry_and_the_entry_hold():
    """199 statuses at utime -1, then host-epoch us, increasing; a telemetry message beside
    each (its offset within 1 s of host - robot: the filter lags a drifting clock); with no
    command the driver holds its entry position."""
    station = make_station("stamps")
    statuses = record(station, "IIWA_STATUS_LEFT", lcmt_iiwa_status)
    telemetry = record(station, "IIWA_STATUS_TELEMETRY_LEFT", lcmt_iiwa_status_telemetry)
    entry = driver_output(station, 0, "iiwa_left").copy()
    station.run(1.1)
    station.lcm.HandleSubscriptions(0)
    stamps = np.array([status.utime for status in statuses])
    assert len(stamps) >= 210
    assert np.all(stamps[:199] == -1) and np.all(stamps[199:] > 0)
    assert np.all(np.diff(stamps[199:]) > 0)
    assert abs(stamps[-1] * 1e-6 - time.time()) < 2.0
    assert len(telemetry) == len(statuses)
    assert telemetry[-1].host_utime - telemetry[-1].iiwa_utime == pytest.approx(
        telemetry[-1].estimated_dt_host_minus_iiwa, abs=1e6
    )
    np.testing.assert_array_equal(driver_output(station, 0, "iiwa_left"), entry)


def test_a_command_within_the_guard_aborts_and_no_guard_clamps_it():
    """A command before the first status aborts with the driver's message; without the guard
    it is used, clamped 1 degree inside the driver's limits (unclamped with the clamp off)."""
    station = make_station("guard")
    station.lcm.Publish("IIWA_COMMAND_LEFT", command(np.full(7, 3.0)))
    with pytest.raises(DriverAbort, match=GUARD_MESSAGE):
        station.run(0.05)
    off = DriverBehaviour(start_command_guard=0.0, torque_stop=False)
    for behaviour, expected in (
        (off, np.deg2rad([169, 119, 169, 119, 169, 119, 174]).clip(max=3.0)),
        (dataclasses.replace(off, clamp_joint_limits=False), np.full(7, 3.0)),
    ):
        station = make_station("clamp", behaviour)
        station.lcm.Publish("IIWA_COMMAND_LEFT", command(np.full(7, 3.0)))
        station.run(0.012)
        np.testing.assert_allclose(driver_output(station, 0, "iiwa_left"), expected)


def test_a_push_stops_that_driver_only_unless_the_stop_is_off():
    """200 N down on the left tool: the left driver stops (no more status), the right one goes
    on; with the torque stop off both go on."""
    push = ToolPush(0, 0.05, (0.0, 0.0, -200.0))
    station = make_station("push", push=push)
    left = record(station, "IIWA_STATUS_LEFT", lcmt_iiwa_status)
    right = record(station, "IIWA_STATUS_RIGHT", lcmt_iiwa_status)
    station.run(0.6)
    assert station.drivers[0].process.stopped == "Robot0 is in an unsafe state."
    assert not station.drivers[1].process.stopped
    assert len(left) < 80 and len(right) > 110
    station = make_station("push_off", DriverBehaviour(torque_stop=False), push)
    station.run(0.6)
    assert [driver.process.stopped for driver in station.drivers] == ["", ""]


def test_one_driver_for_both_arms():
    """driver_num_robots 2: one driver, 14 joints per status on IIWA_STATUS, a 14-joint
    command moves both arms' outputs (the left arm's joints first)."""
    station = make_station("both", DriverBehaviour(start_command_guard=0.0), num_robots=2)
    assert len(station.drivers) == 1
    statuses = record(station, "IIWA_STATUS", lcmt_iiwa_status)
    station.run(0.02)
    station.lcm.HandleSubscriptions(0)
    assert statuses and statuses[-1].num_joints == 14
    q = np.array(statuses[-1].joint_position_measured) + 0.001
    station.lcm.Publish("IIWA_COMMAND", command(q))
    station.run(0.035)
    np.testing.assert_allclose(driver_output(station, 0, "iiwa_left"), q[:7])
    np.testing.assert_allclose(driver_output(station, 0, "iiwa_right"), q[7:])
