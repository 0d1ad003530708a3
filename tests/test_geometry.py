import math

import numpy as np
import pytest

from dlo_drake.geometry import (
    gripper_transform,
    segment_transform,
    segment_transforms,
    smooth_centreline,
)
from dlo_drake.shapes import family_shape


def test_segment_transform_spans_its_segment():
    """segment_transform puts the origin at the midpoint and maps the local z axis onto q - p."""
    cases = [
        ((0.1, -0.2), (0.35, 0.05), 0.0),
        ((0.0, 0.0), (-0.07, 0.0), 0.02),
        ((0.1, 0.2, 0.3), (-0.2, 0.1, 0.5), 0.0),
    ]
    for p, q, height in cases:
        p3 = np.append(p, height) if len(p) == 2 else np.asarray(p)
        q3 = np.append(q, height) if len(q) == 2 else np.asarray(q)
        half = 0.5 * np.linalg.norm(q3 - p3)
        transform = segment_transform(p, q, height)
        np.testing.assert_allclose(transform.translation(), 0.5 * (p3 + q3), atol=1e-12)
        np.testing.assert_allclose(transform @ np.array([0.0, 0.0, half]), q3, atol=1e-12)
        np.testing.assert_allclose(transform @ np.array([0.0, 0.0, -half]), p3, atol=1e-12)
    degenerate = segment_transform((0.3, 0.4), (0.3, 0.4))
    np.testing.assert_allclose(degenerate.rotation().matrix(), np.eye(3))
    np.testing.assert_allclose(degenerate.translation(), [0.3, 0.4, 0.0])


def test_segment_transforms_agree_with_segment_transform():
    """The vectorized poses of a polyline are proper rotations with the same midpoints and axes."""
    points = np.array([[0.0, 0.0], [0.05, 0.02], [0.05, 0.02], [0.02, 0.09], [-0.03, 0.05]])
    for i, transform in enumerate(segment_transforms(points, height=0.01)):
        rotation = transform.rotation().matrix()
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
        expected = segment_transform(points[i], points[i + 1], height=0.01)
        np.testing.assert_allclose(transform.translation(), expected.translation(), atol=1e-12)
        if i != 1:  # Segment 1 has zero length: any axis will do.
            np.testing.assert_allclose(
                rotation[:, 2], expected.rotation().matrix()[:, 2], atol=1e-12
            )


def test_gripper_transform_rotates_by_phi_about_z():
    """A gripper's x axis points along phi in the table plane, its z axis stays up."""
    transform = gripper_transform(0.2, -0.1, 2.5, height=0.01)
    rotation = transform.rotation().matrix()
    np.testing.assert_allclose(rotation[:, 0], [math.cos(2.5), math.sin(2.5), 0.0], atol=1e-12)
    np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(transform.translation(), [0.2, -0.1, 0.01])


def test_smooth_centreline_passes_through_the_points_and_leaves_along_the_end_segments():
    """Every `subdivisions`-th sample is a point; the curve leaves the first point and reaches
    the last along their segments; it is C2 (its second differences change smoothly across
    the points); a straight line stays straight; one subdivision is the points."""
    points = family_shape("U", 0.7, 10, translation=(0.1, 0.0))
    dense = smooth_centreline(points, 8)
    assert dense.shape == (9 * 8 + 1, 2)
    np.testing.assert_array_equal(dense[::8], points)
    for start, following, end in (
        (dense[0], dense[1], points[1]),
        (dense[-1], dense[-2], points[-2]),
    ):
        heading = (following - start) / np.linalg.norm(following - start)
        chord = (end - start) / np.linalg.norm(end - start)
        assert np.degrees(np.arccos(min(heading @ chord, 1.0))) < 1.0
    second = np.diff(dense, 2, axis=0)
    jumps = np.linalg.norm(np.diff(second, axis=0), axis=1)
    assert jumps.max() < 0.2 * np.linalg.norm(second, axis=1).max()
    straight = family_shape("I", 0.7, 10)
    np.testing.assert_allclose(smooth_centreline(straight, 4)[:, 1], 0.0, atol=1e-12)
    np.testing.assert_array_equal(smooth_centreline(points, 1), points)


def test_smooth_centreline_chords_stay_within_the_segment_circles():
    """Between two points the curve stays within l_s of the first (the VFP's chord walk finds
    the next point, not an earlier crossing), and its arc exceeds the chord by under 3 %."""
    points = family_shape("M", 0.7, 10)
    dense = smooth_centreline(points, 16)
    l_s = 0.7 / 9
    for k in range(9):
        piece = dense[16 * k : 16 * k + 17]
        assert np.linalg.norm(piece - points[k], axis=1).max() <= l_s * (1 + 1e-9)
        arc = np.linalg.norm(np.diff(piece, axis=0), axis=1).sum()
        assert l_s <= arc < 1.03 * l_s


def test_smooth_centreline_of_coincident_points_is_the_polyline():
    """Points that coincide (e.g. a shape not yet set: all zeros) give the polyline's samples,
    as many as a spline's."""
    points = np.array([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.1, 0.1]])
    dense = smooth_centreline(points, 4)
    assert dense.shape == (13, 2)
    np.testing.assert_array_equal(dense[::4], points)
    np.testing.assert_allclose(dense[9], [0.1, 0.025])
    assert smooth_centreline(np.zeros((10, 2)), 8).shape == (73, 2)
