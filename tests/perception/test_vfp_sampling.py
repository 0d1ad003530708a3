"""A path's arc length and unit normals (`vfp_sampling`): golden values, and numpy's own
formulas to the bit (the VFP's results must not move with them)."""

import numpy as np

from dlo_drake.perception.vfp_sampling import arc_length, unit_normals


def test_arc_length_golden_and_numpys():
    np.testing.assert_array_equal(
        arc_length(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]])), [0, 5, 6]
    )
    rng = np.random.default_rng(0)
    for count in (2, 7, 500):
        path = rng.normal(size=(count, 2)) * rng.uniform(1e-3, 500.0)
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        np.testing.assert_array_equal(arc_length(path), np.concatenate([[0.0], np.cumsum(steps)]))


def test_unit_normals_golden_and_numpys():
    # A quarter of the unit circle from (1, 0) to (0, 1): tangent (-sin, cos), so the normal,
    # the tangent turned by +90 degrees (-t_v, t_u), is (-cos, -sin).
    angles = np.linspace(0.0, np.pi / 2, 50)
    circle = np.column_stack([np.cos(angles), np.sin(angles)])
    normal_u, normal_v = unit_normals(circle)
    np.testing.assert_allclose(np.hypot(normal_u, normal_v), 1.0, rtol=1e-15)
    np.testing.assert_allclose(normal_u[1:-1], -np.cos(angles[1:-1]), atol=1e-3)
    np.testing.assert_allclose(normal_v[1:-1], -np.sin(angles[1:-1]), atol=1e-3)
    rng = np.random.default_rng(1)
    for count in (2, 3, 400):
        path = np.cumsum(rng.normal(size=(count, 2)), axis=0)
        tangent = np.gradient(path, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
        normal_u, normal_v = unit_normals(path)
        np.testing.assert_array_equal(normal_u, -tangent[:, 1])
        np.testing.assert_array_equal(normal_v, tangent[:, 0])
