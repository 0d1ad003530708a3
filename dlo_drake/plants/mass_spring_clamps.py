"""Where the grippers clamp the mass-spring DLO, and the checks of poses and shapes.

The gripper poses ``[x1, y1, phi1, x2, y2, phi2]`` (m, m, rad, m, m, rad) fix the four points
``c_1, c_2, c_{N-1}, c_N`` of an N-point shape (docs/method.md, Conventions): `clamp_points`
maps poses to those points, `gripper_poses_from_points` a shape to the poses that clamp its ends.
`as_poses` and `as_points` turn user input into checked float arrays (a one-line `ValueError`
naming the argument otherwise).
"""

import math

import numpy as np


def _as_float_array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an array of numbers: {error}") from None


def as_poses(gripper_poses, name: str = "gripper_poses") -> np.ndarray:
    """``gripper_poses`` as a finite ``(6,)`` float array, m and rad (ValueError otherwise)."""
    poses = _as_float_array(gripper_poses, name)
    if poses.shape != (6,):
        raise ValueError(f"{name} must have shape (6,), got {poses.shape}")
    if not np.all(np.isfinite(poses)):
        raise ValueError(f"{name} must be finite, got {poses}")
    return poses


def as_points(points, name: str, num_points: int | None = None) -> np.ndarray:
    """``points`` as a finite ``(N, 2)`` float array, m, N = ``num_points`` if given
    (ValueError naming ``name`` otherwise)."""
    pts = _as_float_array(points, name)
    if pts.ndim != 2 or pts.shape[1] != 2 or (num_points is not None and len(pts) != num_points):
        expected = f"({num_points}, 2)" if num_points is not None else "(N, 2)"
        raise ValueError(f"{name} must have shape {expected}, got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} must be finite")
    return pts


def clamp_points(gripper_poses: np.ndarray, segment_length: float) -> np.ndarray:
    """The four points the grippers clamp (docs/method.md, Conventions).

    Args:
        gripper_poses: ``[x1, y1, phi1, x2, y2, phi2]`` (m, m, rad, m, m, rad); ``(x_m, y_m)`` is
            the clamp point and ``phi_m`` the heading of the DLO tangent there, pointing from the
            gripper into the DLO.
        segment_length: l_s in m.

    Returns:
        ``(4, 2)`` array, m: ``c_1 = (x1, y1)``, ``c_2 = c_1 + l_s (cos phi1, sin phi1)``,
        ``c_{N-1} = c_N + l_s (cos phi2, sin phi2)``, ``c_N = (x2, y2)``, in that order.

    Raises:
        ValueError: ``gripper_poses`` is not a finite ``(6,)`` array, or ``segment_length`` is not
            a finite number > 0.
    """
    poses = as_poses(gripper_poses)
    if not (
        isinstance(segment_length, (int, float))
        and math.isfinite(segment_length)
        and segment_length > 0
    ):
        raise ValueError(f"segment_length must be a finite number > 0, got {segment_length!r}")
    x1, y1, phi1, x2, y2, phi2 = poses
    return np.array(
        [
            [x1, y1],
            [x1 + segment_length * math.cos(phi1), y1 + segment_length * math.sin(phi1)],
            [x2 + segment_length * math.cos(phi2), y2 + segment_length * math.sin(phi2)],
            [x2, y2],
        ]
    )


def gripper_poses_from_points(points: np.ndarray) -> np.ndarray:
    """The gripper poses that clamp a shape's ends (the inverse of `clamp_points`).

    Args:
        points: ``(N, 2)`` shape in m, N >= 4.

    Returns:
        ``(6,)`` poses ``[x1, y1, phi1, x2, y2, phi2]``: ``(x1, y1) = c_1``,
        ``phi1 = atan2(c_2 - c_1)``, ``(x2, y2) = c_N``, ``phi2 = atan2(c_{N-1} - c_N)`` (rad, in
        (-pi, pi]).

    Raises:
        ValueError: ``points`` is not a finite ``(N, 2)`` array with N >= 4.
    """
    pts = as_points(points, "points")
    if len(pts) < 4:
        raise ValueError(f"points must have at least 4 rows, got {len(pts)}")
    d1 = pts[1] - pts[0]
    d2 = pts[-2] - pts[-1]
    return np.array(
        [
            pts[0, 0],
            pts[0, 1],
            math.atan2(d1[1], d1[0]),
            pts[-1, 0],
            pts[-1, 1],
            math.atan2(d2[1], d2[0]),
        ]
    )
