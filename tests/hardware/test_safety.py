import numpy as np
from drake import lcmt_iiwa_status, lcmt_scope

from dlo_drake.hardware.lcm_io import dlo_points_problem, iiwa_status_problem
from dlo_drake.hardware.safety import GripperLimits, limit_gripper_velocity, limit_joint_step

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


def test_joint_steps_are_bounded_and_inside_limits():
    """A joint command moves at most max_step from the last one and stays in the limits."""
    last = np.zeros(3)
    step = limit_joint_step([1.0, -0.001, 0.5], last, np.full(3, 0.01), -np.ones(3), np.ones(3))
    np.testing.assert_allclose(step, [0.01, -0.001, 0.01])
    at_limit = limit_joint_step(
        [2.0, 0, 0], np.array([0.995, 0, 0]), np.full(3, 0.01), -np.ones(3), np.ones(3)
    )
    assert at_limit[0] == 1.0


def test_message_validation():
    """Wrong joint counts, short arrays, NaN and wrong point counts are named; good pass."""
    status = lcmt_iiwa_status()
    status.num_joints = 7
    status.joint_position_measured = [0.0] * 7
    status.joint_velocity_estimated = [0.0] * 7
    assert iiwa_status_problem(status) is None
    status.num_joints = 3
    assert "num_joints 3" in iiwa_status_problem(status)
    status.num_joints = 7
    status.joint_position_measured = [0.0] * 6 + [float("nan")]
    assert "joint_position_measured" in iiwa_status_problem(status)
    scope = lcmt_scope()
    scope.size, scope.value = 20, [0.0] * 20
    assert dlo_points_problem(scope, 10) is None
    assert "expected 24" in dlo_points_problem(scope, 12)
