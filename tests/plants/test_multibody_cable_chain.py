"""Tests of the MultibodyPlant cable's chain geometry and mechanics (pure functions)."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import UnitInertia

from dlo_drake.dlo import DLO1, DLO2
from dlo_drake.plants.multibody_cable_chain import (
    bending_stiffness,
    chain_points,
    cylinder_inertia,
    cylinder_mass,
    feature_point_indices,
    laid_joint_angles,
    link_length,
    num_links,
    wrap_angle,
)
from dlo_drake.shapes import family_shape


def test_cylinder_inertia_matches_drake_solid_cylinder():
    """The half link's moments are Drake's solid cylinder's (axis x) times its mass."""
    mass, diameter, length = 0.3, 0.007, 0.02
    drake = UnitInertia.SolidCylinder(diameter / 2, length, [1.0, 0.0, 0.0]).CopyToFullMatrix3()
    np.testing.assert_allclose(
        cylinder_inertia(mass, diameter, length), mass * np.diag(drake), rtol=1e-14
    )


def test_cylinder_mass_is_density_times_volume():
    """m = rho pi d^2 / 4 h (a 1 cm x 1 m water cylinder weighs 78.5 g)."""
    assert cylinder_mass(0.01, 1.0, 1000.0) == pytest.approx(1000.0 * math.pi * 0.01**2 / 4)
    assert cylinder_mass(0.01, 1.0, 1000.0) == pytest.approx(0.0785398, rel=1e-6)


@pytest.mark.parametrize("k", [1, 2, 5])
def test_bending_stiffness_is_ei_over_link_length(k):
    """k_b = E I / l with l = l_s / k, and the chain has k (N - 1) - 2 free links."""
    params = DLO1
    ei = params.youngs_modulus * math.pi * params.diameter**4 / 64
    assert link_length(params, k) == pytest.approx(params.length / (params.num_points - 1) / k)
    assert bending_stiffness(params, k) == pytest.approx(ei * k / params.segment_length)
    assert num_links(params, k) == k * (params.num_points - 1) - 2


def test_wrap_angle_range():
    """Angles wrap into [-pi, pi) and keep their value modulo 2 pi."""
    angles = np.array([-7.0, -math.pi, 0.0, 3.0, math.pi, 10.0])
    wrapped = wrap_angle(angles)
    assert np.all((wrapped >= -math.pi) & (wrapped < math.pi))
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-15)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-15)


@pytest.mark.parametrize("family", ["U", "S", "L", "M"])
@pytest.mark.parametrize("k", [1, 3])
def test_laid_chain_passes_through_the_feature_points(family, k):
    """The chain laid with `laid_joint_angles` has its vertices k (n - 1) at the shape's points."""
    params = DLO2
    points = family_shape(family, params.length, params.num_points)
    d = points[1] - points[0]
    turns = laid_joint_angles(points, k)
    lengths = np.full(k * (params.num_points - 1), params.segment_length / k)
    assert turns.shape == (num_links(params, k) + 1,)
    vertices = chain_points(points[0], math.atan2(d[1], d[0]), turns, lengths)
    np.testing.assert_allclose(
        vertices[feature_point_indices(params.num_points, k)], points, atol=1e-12
    )


def test_chain_points_of_a_square():
    """Three left turns of pi/2 with unit links trace the unit square."""
    vertices = chain_points(np.zeros(2), 0.0, np.full(3, math.pi / 2), np.ones(4))
    np.testing.assert_allclose(vertices, [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], atol=1e-15)
