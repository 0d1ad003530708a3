import numpy as np
import pytest
from golden import arc

from dlo_drake.control.jacobian import diminishing_rigidity_jacobian, guiding_gripper

L = 0.7


def poses_of(points):
    """Gripper poses clamping a shape's ends (phi points into the DLO)."""
    d1, d2 = points[1] - points[0], points[-2] - points[-1]
    return np.array([*points[0], np.arctan2(d1[1], d1[0]), *points[-1], np.arctan2(d2[1], d2[0])])


def rigid_motion(points, pose, delta):
    """Points moved rigidly with a gripper at `pose` displaced by `delta` = (dx, dy, dphi)."""
    c, s = np.cos(delta[2]), np.sin(delta[2])
    rotation = np.array([[c, -s], [s, c]])
    return (points - pose[:2]) @ rotation.T + pose[:2] + delta[:2]


@pytest.mark.parametrize("num_points", [5, 8, 10, 11])
def test_guiding_gripper_is_the_nearest_along_the_dlo(num_points):
    """Points in the first half follow gripper 1, the rest gripper 2; the odd middle goes to 1."""
    guide = guiding_gripper(num_points)
    for n in range(num_points):
        assert guide[n] == (0 if n <= (num_points - 1) / 2 else 1)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_straight_dlo_matches_finite_differences_of_rigid_motion(heading):
    """On a fully stretched DLO (weight 1) J equals the derivative of a rigid motion."""
    N = 10
    points = arc(N, L, 0.0, start=(0.1, -0.2), heading=heading)
    poses = poses_of(points)
    J = diminishing_rigidity_jacobian(points, poses, L / (N - 1)).reshape(N, 2, 2, 3)
    h = 1e-6
    guide = guiding_gripper(N)
    for m in (0, 1):
        for axis in range(3):
            delta = np.zeros(3)
            delta[axis] = h
            moved_plus = rigid_motion(points, poses[3 * m : 3 * m + 3], delta)
            moved_minus = rigid_motion(points, poses[3 * m : 3 * m + 3], -delta)
            derivative = (moved_plus - moved_minus) / (2 * h)
            guided = guide == m
            np.testing.assert_allclose(J[guided, :, m, axis], derivative[guided], atol=1e-8)
            np.testing.assert_array_equal(J[~guided, :, m, axis], 0.0)


def test_clamped_points_move_rigidly_on_a_bent_dlo():
    """The four clamped points c1, c2, c_{N-1}, c_N move exactly rigidly even when bent."""
    N = 10
    points = arc(N, L, 5.0, start=(0.0, 0.0), heading=0.3)
    poses = poses_of(points)
    J = diminishing_rigidity_jacobian(points, poses, L / (N - 1)).reshape(N, 2, 2, 3)
    h = 1e-6
    for m, clamped in ((0, [0, 1]), (1, [N - 1, N - 2])):
        for axis in range(3):
            delta = np.zeros(3)
            delta[axis] = h
            derivative = (
                rigid_motion(points, poses[3 * m : 3 * m + 3], delta)
                - rigid_motion(points, poses[3 * m : 3 * m + 3], -delta)
            ) / (2 * h)
            np.testing.assert_allclose(J[clamped, :, m, axis], derivative[clamped], atol=1e-8)


def test_rigidity_diminishes_with_slack():
    """Golden value: weight exp(-k |D - d|) for a point closer to its gripper than D."""
    ls = 0.1
    points = np.array([[0, 0], [0.1, 0], [0.15, 0.0], [0.3, 0], [0.4, 0]], dtype=float)
    poses = np.array([0, 0, 0, 0.4, 0, np.pi])
    for decay in (1.0, 10.0):
        J = diminishing_rigidity_jacobian(points, poses, ls, decay=decay)
        # Point 3 (index 2) is guided by gripper 1 with D = 0.2 and d = 0.15.
        weight = np.exp(-decay * 0.05)
        np.testing.assert_allclose(J[4:6, :3], weight * np.array([[1, 0, 0], [0, 1, 0.2]]))


def test_shape_and_layout():
    """The Jacobian is (2N, 6) with rows x1, y1, ... and columns x1, y1, phi1, x2, y2, phi2."""
    N = 7
    points = arc(N, L, 1.0)
    J = diminishing_rigidity_jacobian(points, poses_of(points), L / (N - 1))
    assert J.shape == (2 * N, 6)
    np.testing.assert_array_equal(J[0, :3], [1, 0, 0])
    np.testing.assert_array_equal(J[-1, 3:], [0, 1, 0])
