"""The pure parts of the fake station's drake-iiwa-driver emulation and of the controller's
start-up: clock-sync stamps, the joint-limit clamp, the torque limits and check, the cable's
wrench on the tools, `-1` stamps as "not synchronized", construction without waiting."""

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from dlo_drake.dlo import DloParams
from dlo_drake.hardware.kuka_driver_emulator import (
    DriverBehaviour,
    TimeSync,
    clamp_to_driver_limits,
    parse_joint_ext_trq_limit,
    unsafe_joint,
)
from dlo_drake.hardware.lcm_iiwa import IiwaLcmInterface
from dlo_drake.hardware.lcm_io import iiwa_status_problem
from dlo_drake.hardware.tool_loads import cable_end_wrenches
from dlo_drake.plants.arm_rig import StationError
from dlo_drake.plants.mass_spring import MassSpringModel
from dlo_drake.scenario import IiwaLcm


def test_time_sync_stamps_minus_one_for_199_statuses_then_host_time():
    """TimeSyncFilter(200): -1 until the 200th measurement, then the robot time plus the
    filtered host - robot offset (constant offset: exactly host time)."""
    sync = TimeSync(200)
    stamps = []
    for k in range(202):
        sync.add_measurement(5_000 * k, 10**15 + 5_000 * k)
        stamps.append(sync.to_host(5_000 * k))
    assert stamps[:199] == [-1] * 199
    assert stamps[199:] == [10**15 + 5_000 * k for k in range(199, 202)]
    off = TimeSync(0)
    off.add_measurement(0, 7)
    assert off.to_host(3) == 10


def test_clamp_keeps_joints_one_degree_inside_the_driver_limits():
    """ApplyJointLimits: +-(170, 120, 170, 120, 170, 120, 175) less 1 degree; inside unchanged."""
    bound = np.deg2rad([169, 119, 169, 119, 169, 119, 174])
    np.testing.assert_allclose(clamp_to_driver_limits(np.full(7, 4.0)), bound)
    np.testing.assert_allclose(clamp_to_driver_limits(np.full(7, -4.0)), -bound)
    q = np.linspace(-1, 1, 7)
    np.testing.assert_array_equal(clamp_to_driver_limits(q), q)


def test_torque_limits_and_the_safety_check():
    """--ext_trq_limit 60 scaled 1, 1, 1, 0.5, 0.2, 0.2, 0.1; --joint_ext_trq_limit overrides;
    the first joint over its limit is named, equal is safe."""
    limits = DriverBehaviour().torque_limits()
    np.testing.assert_allclose(limits, [60, 60, 60, 30, 12, 12, 6])
    assert unsafe_joint(limits, limits) is None
    assert unsafe_joint(np.array([0, 0, 0, -30.1, 0, 0, 7.0]), limits) == 3
    given = parse_joint_ext_trq_limit("100,100,53.7,30,30,28.5,10")
    np.testing.assert_allclose(DriverBehaviour(joint_ext_trq_limit=given).torque_limits(), given)
    with pytest.raises(ValueError, match="must contain 7 comma delimited values"):
        parse_joint_ext_trq_limit("1,2,3")


def test_cable_wrench_is_minus_the_energy_gradient_of_each_gripper():
    """Moving gripper 1 rigidly (inner points fixed) changes the energy by -F dx and turning it
    about c_1 by -M_z dtheta (central finite differences)."""
    model = MassSpringModel(DloParams(0.7, 0.007, 126e6, 10))
    rng = np.random.default_rng(0)
    points = np.column_stack([np.linspace(0, 0.69, 10), 0.02 * rng.standard_normal(10)])
    wrench = cable_end_wrenches(model, points)[0]
    h = 1e-7
    for axis in (0, 1):
        step = np.zeros_like(points)
        step[:2, axis] = h
        slope = (model.energy(points + step) - model.energy(points - step)) / (2 * h)
        assert -slope == pytest.approx(wrench[axis], rel=1e-5, abs=1e-6)

    def turned(angle):
        moved = points.copy()
        c, s = np.cos(angle), np.sin(angle)
        moved[1] = points[0] + np.array([[c, -s], [s, c]]) @ (points[1] - points[0])
        return moved

    slope = (model.energy(turned(h)) - model.energy(turned(-h))) / (2 * h)
    assert -slope == pytest.approx(wrench[2], rel=1e-5, abs=1e-7)


def test_a_minus_one_stamp_is_not_synchronized_not_a_duplicate():
    """A status stamped -1 is refused as "not synchronized" whatever its content."""
    status = lcmt_iiwa_status()
    status.utime = -1
    problem = iiwa_status_problem(status, np.zeros(7), np.ones(7))
    assert problem.kind == "not synchronized"


def test_construction_does_not_wait_and_connect_names_the_silent_channel():
    """Nothing on the bus: the interface builds; connect() fails naming IIWA_STATUS_LEFT."""
    config = IiwaLcm(startup_timeout=0.2)
    interface = IiwaLcmInterface(
        config, DloParams(0.7, 0.007, 126e6, 10), 0.03, 0.08, lcm=DrakeLcm("memq://nobody")
    )
    assert np.all(np.isnan(interface.settled_initial_points))
    with pytest.raises(RuntimeError, match="connect"):
        interface.set_initial_state(interface.diagram.CreateDefaultContext())
    with pytest.raises(StationError, match="IIWA_STATUS_LEFT"):
        interface.connect()


@pytest.mark.parametrize(
    "fields, named",
    [
        ("driver_num_robots: 3", "plant.driver_num_robots"),
        ("start_command_guard: -0.1", "plant.start_command_guard"),
        ("start_command_margin: .nan", "plant.start_command_margin"),
        ("shape_stamps: epoch", "plant.shape_stamps"),
    ],
)
def test_the_start_up_fields_are_validated(fields, named):
    """A driver layout other than 1 or 2, a negative or non-finite wait and an unknown kind of
    shape stamp are named."""
    from dlo_drake.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match=named):
        load_scenario("diagrams/iiwa_lcm.yaml", "U1", f"{{plant: !IiwaLcm {{{fields}}}}}")
