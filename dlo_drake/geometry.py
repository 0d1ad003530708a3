"""Poses in 3D of the planar things: DLO segments (as capsules) and grippers, in m and rad; and
the smooth curve a cable takes through the DLO's points.

A gripper at planar pose (x, y, phi) and height h has X_WC = (RotZ(phi), [x, y, h]): its x axis
along the heading phi, its z axis up (the clamp frame convention of models/README.md).

Shared by the SceneGraph geometry of the DLO and the Meshcat views.
"""

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from scipy.interpolate import CubicSpline


def segment_transform(p, q, height: float = 0.0) -> RigidTransform:
    """The pose of a cylinder or capsule (axis along its own z) spanning the segment p -> q.

    The origin is the segment's midpoint and the z axis is along q - p; the other two axes are
    arbitrary (the shapes are round). A zero-length segment keeps the world's orientation.

    Args:
        p, q: the ends, 2D (placed at z = ``height``) or 3D, in m.
        height: z of 2D points, m.
    """
    p3, q3 = _point3(p, height), _point3(q, height)
    axis = q3 - p3
    if np.linalg.norm(axis) < 1e-10:
        rotation = RotationMatrix()
    else:
        rotation = RotationMatrix.MakeFromOneVector(axis, 2)
    return RigidTransform(rotation, 0.5 * (p3 + q3))


def segment_transforms(points, height: float = 0.0) -> list[RigidTransform]:
    """`segment_transform` of each segment of a planar polyline (N, 2) m at z = ``height``.

    The same poses as `segment_transform` up to the arbitrary axes: here, vectorized, the x axis
    is -z of the world and the z axis is along the segment.
    """
    points = np.asarray(points, dtype=float)
    steps = np.diff(points, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    safe = np.where(lengths > 1e-10, lengths, 1.0)
    c = np.where(lengths > 1e-10, steps[:, 0] / safe, 1.0)
    s = np.where(lengths > 1e-10, steps[:, 1] / safe, 0.0)
    zeros = np.zeros_like(c)
    # Columns: x = (0, 0, -1), y = (-s, c, 0), z = (c, s, 0); a zero-length segment lies along x.
    rotations = np.stack(
        [
            np.stack([zeros, -s, c], axis=1),
            np.stack([zeros, c, s], axis=1),
            np.stack([-np.ones_like(c), zeros, zeros], axis=1),
        ],
        axis=1,
    )
    middles = np.column_stack([0.5 * (points[:-1] + points[1:]), np.full(len(steps), height)])
    return [
        RigidTransform(RotationMatrix(rotation), middle)
        for rotation, middle in zip(rotations, middles, strict=True)
    ]


def smooth_centreline(points, subdivisions: int) -> np.ndarray:
    """The cable's centreline through the DLO's points (N, 2) m: the C2 cubic spline through
    them (knots at their cumulative chord, m), leaving each end along its end segment (the
    clamped segment's heading), sampled `subdivisions` times per segment.

    Returns ((N - 1) * subdivisions + 1, 2) m; every `subdivisions`-th sample is a point.
    Where two points coincide there is no spline: the samples are along the polyline.
    """
    points = np.asarray(points, dtype=float)
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    fractions = np.arange(subdivisions) / subdivisions
    if np.any(np.diff(chord) < 1e-10):  # coincident points: no spline, the polyline
        steps = np.diff(points, axis=0)[:, None, :] * fractions[None, :, None]
        return np.vstack([(points[:-1, None, :] + steps).reshape(-1, 2), points[-1:]])
    first = (points[1] - points[0]) / (chord[1] - chord[0])
    last = (points[-1] - points[-2]) / (chord[-1] - chord[-2])
    spline = CubicSpline(chord, points, bc_type=((1, first), (1, last)))
    samples = chord[:-1, None] + fractions[None, :] * np.diff(chord)[:, None]
    dense = spline(np.append(samples.reshape(-1), chord[-1]))
    dense[::subdivisions] = points  # exactly, not to rounding
    return dense


def gripper_transform(x: float, y: float, phi: float, height: float = 0.0) -> RigidTransform:
    """The pose of a gripper at (x, y, height) m, rotated by phi rad about z."""
    return RigidTransform(RotationMatrix.MakeZRotation(phi), [x, y, height])


def _point3(p, height: float) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    return p if p.shape == (3,) else np.array([p[0], p[1], height])
