import numpy as np
import pytest
from drake import lcmt_iiwa_status, lcmt_scope
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from dlo_drake.hardware.lcm_io import dlo_points_problem, iiwa_status_problem
from dlo_drake.hardware.safety import (
    GripperLimits,
    JointCommandSafety,
    LinkWatchdog,
    gripper_velocity_clips,
    limit_gripper_velocity,
    limit_joint_step,
)

LIMITS = GripperLimits(
    max_linear_speed=0.03,
    max_angular_speed=0.08,
    workspace=(-0.3, 1.0, -0.8, 0.8),
    max_gripper_distance=0.686,
)


def test_speeds_are_clipped():
    """Each velocity component is clipped to its limit."""
    poses = np.array([0.0, 0.0, 0.0, 0.4, 0.0, np.pi])
    v = limit_gripper_velocity([1.0, -1.0, 1.0, 0.0, 0.0, -1.0], poses, LIMITS)
    np.testing.assert_allclose(v, [0.03, -0.03, 0.08, 0.0, 0.0, -0.08])


def test_workspace_box_stops_outward_motion_only():
    """At the box's edge the outward component is removed and the inward one kept."""
    poses = np.array([-0.3, 0.0, 0.0, 0.4, 0.8, 0.0])
    v = limit_gripper_velocity([-0.01, 0.01, 0.0, 0.01, 0.02, 0.0], poses, LIMITS)
    np.testing.assert_allclose(v, [0.0, 0.01, 0.0, 0.01, 0.0, 0.0])
    v = limit_gripper_velocity([0.01, 0.0, 0.0, 0.0, -0.02, 0.0], poses, LIMITS)
    np.testing.assert_allclose(v, [0.01, 0.0, 0.0, 0.0, -0.02, 0.0])


def test_grippers_never_separate_past_the_limit():
    """At the distance limit the separating velocity is removed, the rest kept."""
    poses = np.array([0.0, 0.0, 0.0, 0.686, 0.0, np.pi])
    v = limit_gripper_velocity([-0.01, 0.005, 0.0, 0.02, 0.0, 0.0], poses, LIMITS)
    chord = np.array([1.0, 0.0])
    assert (v[3:5] - v[0:2]) @ chord <= 1e-15
    np.testing.assert_allclose(v[[1, 4]], [0.005, 0.0])
    closer = limit_gripper_velocity([0.01, 0.0, 0.0, -0.01, 0.0, 0.0], poses, LIMITS)
    np.testing.assert_allclose(closer, [0.01, 0.0, 0.0, -0.01, 0.0, 0.0])


def test_each_gripper_limit_says_what_it_changed():
    """Every limit that changes a command is named with the value reaching it and the value
    leaving it: speed, then the workspace (on the speed-clipped value), then the distance;
    the velocity is limit_gripper_velocity's."""
    poses = np.array([-0.3, 0.0, 0.0, 0.5, 0.0, np.pi])  # Gripper 1 on the x_min edge.
    velocity = [-0.05, 0.0, -0.1, 0.01, 0.0, 0.0]
    v, clips = gripper_velocity_clips(velocity, poses, LIMITS)
    np.testing.assert_array_equal(v, limit_gripper_velocity(velocity, poses, LIMITS))
    assert clips == {
        "speed": {
            "component": "vx1",
            "requested_m_s": -0.05,
            "applied_m_s": -0.03,
            "limit_m_s": 0.03,
        },
        "workspace": {
            "component": "vx1",
            "position_m": -0.3,
            "bound_m": -0.3,
            "requested_m_s": -0.03,
            "applied_m_s": 0.0,
        },
        "gripper distance": {
            "distance_m": pytest.approx(0.8),
            "limit_m": 0.686,
            "requested_separating_m_s": pytest.approx(0.01),
            "applied_separating_m_s": 0.0,
        },
    }
    _, angular = gripper_velocity_clips([0.0, 0.0, 0.2, 0.0, 0.0, 0.0], poses, LIMITS)
    assert angular == {
        "speed": {
            "component": "wphi1",
            "requested_rad_s": 0.2,
            "applied_rad_s": 0.08,
            "limit_rad_s": 0.08,
        }
    }


def test_rounding_at_a_limit_is_no_clip_and_non_finite_names_its_component():
    """A command at its limit up to rounding, or within the box and the distance, reports no
    clip; a non-finite command or pose names the first non-finite component."""
    poses = np.array([0.0, 0.0, 0.0, 0.4, 0.0, np.pi])
    at_limit = np.nextafter(0.03, 1.0)  # One rounding step over the limit.
    assert gripper_velocity_clips([at_limit, 0.0, 0.08, -0.03, 0.0, 0.0], poses, LIMITS)[1] == {}
    assert gripper_velocity_clips([0.0, np.inf, 0.0, 0.0, 0.0, 0.0], poses, LIMITS)[1] == {
        "not finite": {"component": "vy1"}
    }
    poses[5] = np.nan
    assert gripper_velocity_clips(np.zeros(6), poses, LIMITS)[1] == {"not finite": {"pose": "phi2"}}


def test_joint_steps_are_bounded_and_inside_limits():
    """A joint command moves at most max_step from the last one and stays in the limits."""
    last = np.zeros(3)
    step = limit_joint_step([1.0, -0.001, 0.5], last, np.full(3, 0.01), -np.ones(3), np.ones(3))
    np.testing.assert_allclose(step, [0.01, -0.001, 0.01])
    at_limit = limit_joint_step(
        [2.0, 0, 0], np.array([0.995, 0, 0]), np.full(3, 0.01), -np.ones(3), np.ones(3)
    )
    assert at_limit[0] == 1.0


def test_non_finite_commands_hold():
    """A NaN or infinite joint target holds that joint; a non-finite gripper command is no
    motion."""
    last = np.array([0.1, 0.2, 0.3])
    step = limit_joint_step([np.nan, np.inf, 1.0], last, np.full(3, 0.01), -np.ones(3), np.ones(3))
    np.testing.assert_allclose(step, [0.1, 0.2, 0.31])
    poses = np.array([0.0, 0.0, 0.0, 0.4, 0.0, np.pi])
    v = limit_gripper_velocity([np.nan, 0.01, 0.0, 0.0, 0.0, 0.0], poses, LIMITS)
    np.testing.assert_array_equal(v, np.zeros(6))


def test_a_fault_holds_the_last_command():
    """Commands step towards the target by at most 0.9 x the velocity limit x period within
    the limits less the margin; once the fault is set they do not move at all."""
    builder = DiagramBuilder()
    safety = builder.AddSystem(
        JointCommandSafety(-np.ones(2), np.ones(2), np.full(2, 2.0), 0.005, margin=0.1)
    )
    desired = builder.AddSystem(ConstantVectorSource([0.5, 5.0]))  # Joint 2 past its limit.
    builder.Connect(desired.get_output_port(), safety.GetInputPort("position_desired"))
    fault = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(fault.get_output_port(), safety.GetInputPort("fault"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    safety_context = safety.GetMyMutableContextFromRoot(context)
    safety.start(safety_context, np.zeros(2))
    simulator.AdvanceTo(0.0)  # The update at t = 0: one step of 0.9 x 2 x 0.005 rad.
    np.testing.assert_allclose(
        safety.GetOutputPort("position_command").Eval(safety_context), [0.009, 0.009]
    )
    simulator.AdvanceTo(1.0)
    np.testing.assert_allclose(
        safety.GetOutputPort("position_command").Eval(safety_context), [0.5, 0.9]
    )
    fault.get_mutable_source_value(fault.GetMyMutableContextFromRoot(context)).SetFromVector([1.0])
    safety.start(safety_context, [0.2, 0.3])
    simulator.AdvanceTo(2.0)
    np.testing.assert_array_equal(
        safety.GetOutputPort("position_command").Eval(safety_context), [0.2, 0.3]
    )


def test_the_watchdog_names_the_link_its_silence_and_what_came_instead():
    """A link without a used message for more than its timeout latches the fault; the message
    names it, how long it was silent and what arrived instead."""
    builder = DiagramBuilder()
    watchdog = builder.AddSystem(LinkWatchdog([("A", 0.1), ("B", 0.1)], 0.005))
    for name, received_at, since_used in (
        ("A", 1.0, "nothing arrived since"),
        ("B", 0.0, "20 messages arrived since, all ignored, the latest: wrong size (...)"),
    ):
        source = builder.AddSystem(ConstantVectorSource([received_at]))
        builder.Connect(source.get_output_port(), watchdog.GetInputPort(f"{name}.received_at"))
        text = builder.AddSystem(ConstantValueSource(AbstractValue.Make(since_used)))
        builder.Connect(text.get_output_port(), watchdog.GetInputPort(f"{name}.since_used"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    watchdog_context = watchdog.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(0.1)
    assert watchdog.GetOutputPort("fault").Eval(watchdog_context)[0] == 0.0
    assert watchdog.fault_message(watchdog_context) is None
    simulator.AdvanceTo(0.2)
    assert watchdog.GetOutputPort("fault").Eval(watchdog_context)[0] == 1.0
    assert watchdog.fault_message(watchdog_context) == (
        "no valid message on B for 105 ms (timeout 100 ms); 20 messages arrived since, all "
        "ignored, the latest: wrong size (...)"
    )


def test_message_validation():
    """Wrong joint counts, short arrays, NaN and wrong point counts are named; good pass."""
    status = lcmt_iiwa_status()
    status.num_joints = 7
    status.joint_position_measured = [0.0] * 7
    status.joint_velocity_estimated = [0.0] * 7
    lower, upper = -np.ones(7), np.ones(7)
    assert iiwa_status_problem(status, lower, upper) is None
    status.num_joints = 3
    assert str(iiwa_status_problem(status, lower, upper)) == (
        "wrong size (num_joints 3, expected 7)"
    )
    status.num_joints = 7
    status.joint_position_measured = [0.0] * 6 + [float("nan")]
    assert "joint_position_measured" in str(iiwa_status_problem(status, lower, upper))
    status.joint_position_measured = [0.0] * 6 + [1.5]
    assert str(iiwa_status_problem(status, lower, upper)) == (
        "outside the joint limits (joint 7 at 1.5 rad, limits [-1, 1])"
    )
    scope = lcmt_scope()
    scope.size, scope.value = 20, [0.0] * 20
    assert dlo_points_problem(scope, 10) is None
    assert "expected 24" in str(dlo_points_problem(scope, 12))
