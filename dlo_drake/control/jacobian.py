"""Diminishing-rigidity Jacobian of the DLO points w.r.t. the grippers (docs/method.md, Controller).

Each point c_n is guided by ONE gripper, the nearest along the DLO (paper eq. 16): gripper 1
guides points with eta^1_n = n - 1 < eta^2_n = N - n segments to it, gripper 2 the others (the
middle point of an odd N goes to gripper 1). With `D = eta l_s`, the distance if the DLO were
fully stretched, and `d = ||c_n - p_m||`, the actual distance to the clamp point p_m:

    J^m_n = exp(-k |D - d|) [[1, 0, -D sin(phi_m)],
                             [0, 1,  D cos(phi_m)]]      (paper eq. 15, this project's phi)

The rotation column is the velocity of a point held rigidly at distance D along the gripper
heading phi_m; `k` (1/m) is the rigidity decay, 1 in the paper.
"""

import numpy as np


def guiding_gripper(num_points: int) -> np.ndarray:
    """(N,) index 0 or 1 of the gripper that guides each point (ties go to gripper 0)."""
    n = np.arange(num_points)
    return (n > (num_points - 1 - n)).astype(int)


def diminishing_rigidity_jacobian(
    points: np.ndarray,
    gripper_poses: np.ndarray,
    segment_length: float,
    decay: float = 1.0,
) -> np.ndarray:
    """The (2N, 6) Jacobian d c / d r.

    Args:
        points: current DLO points, (N, 2) in m.
        gripper_poses: [x1, y1, phi1, x2, y2, phi2] in m and rad.
        segment_length: l_s in m.
        decay: rigidity decay k in 1/m.

    Returns:
        Rows x1, y1, x2, y2, ...; columns x1, y1, phi1, x2, y2, phi2.
    """
    points = np.asarray(points, dtype=float)
    poses = np.asarray(gripper_poses, dtype=float).reshape(2, 3)
    num_points = len(points)
    guide = guiding_gripper(num_points)
    n = np.arange(num_points)
    along = np.where(guide == 0, n, num_points - 1 - n) * segment_length  # D_n
    pose = poses[guide]  # (N, 3) the guiding gripper's pose per point
    actual = np.linalg.norm(points - pose[:, :2], axis=1)  # d_n
    weight = np.exp(-decay * np.abs(along - actual))
    jacobian = np.zeros((num_points, 2, 2, 3))
    rows = np.arange(num_points)
    jacobian[rows, 0, guide, 0] = weight
    jacobian[rows, 1, guide, 1] = weight
    jacobian[rows, 0, guide, 2] = -weight * along * np.sin(pose[:, 2])
    jacobian[rows, 1, guide, 2] = weight * along * np.cos(pose[:, 2])
    return jacobian.reshape(2 * num_points, 6)
