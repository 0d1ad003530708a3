"""Pure geometry and mechanics of the MultibodyPlant cable's chain of rigid links.

The DLO of length L is represented by N feature points spaced ``l_s = L / (N - 1)`` apart. Each
of the N - 1 segments is made of ``k`` rigid links of length ``l = l_s / k``. The first and the
last link are clamped in the tools (the cable leaves tool 1 at ``c_1`` with heading ``phi_1``),
so the chain has ``M = k (N - 1) - 2`` free links. Each free link is two half-link bodies of
length ``h = l / 2``
(solid cylinders of diameter d): a yaw joint (about the body's z, in-plane bending) joins links at
their ends and a pitch joint (about the body's y, out-of-plane bending) joins the two halves of a
link at its middle, so that the cable can bend in the table plane and drape onto the table.

Every joint is a rotational spring ``k_b = E I / l`` (N m / rad) with damping ``tau k_b``
(N m s / rad): the discrete elastic rod's bending energy ``sum E I / (2 l) theta_j^2`` with one
vertex per link junction (Voronoi length l), converging to the elastica as ``l -> 0``.
"""

import math

import numpy as np

from dlo_drake.dlo import DloParams


def num_links(params: DloParams, links_per_segment: int) -> int:
    """M = k (N - 1) - 2, the number of free links between the two clamped links."""
    return links_per_segment * (params.num_points - 1) - 2


def link_length(params: DloParams, links_per_segment: int) -> float:
    """l = l_s / k, in m."""
    return params.segment_length / links_per_segment


def bending_stiffness(params: DloParams, links_per_segment: int) -> float:
    """k_b = E I / l of one joint, in N m / rad."""
    return (
        params.youngs_modulus
        * params.second_moment_of_area
        / link_length(params, links_per_segment)
    )


def cylinder_mass(diameter: float, length: float, density: float) -> float:
    """m = rho pi d^2 / 4 h of a solid cylinder, in kg."""
    return density * math.pi * diameter**2 / 4.0 * length


def cylinder_inertia(mass: float, diameter: float, length: float) -> np.ndarray:
    """The principal moments of inertia (kg m^2) of a solid cylinder about its centre of mass,
    its axis along x: ``[m r^2 / 2, m (3 r^2 + h^2) / 12, m (3 r^2 + h^2) / 12]``."""
    r = diameter / 2.0
    transverse = mass * (3.0 * r**2 + length**2) / 12.0
    return np.array([mass * r**2 / 2.0, transverse, transverse])


def wrap_angle(angle):
    """The angle (rad) wrapped into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def laid_joint_angles(points: np.ndarray, links_per_segment: int) -> np.ndarray:
    """The yaw joint angles (rad) that lay the chain along a shape's segments.

    Each segment ``c_n c_{n+1}`` is laid with its k links along the segment's heading. Yaw joint
    j (j = 0 .. M) sits at the end of link j (link 0 is clamped in tool 1, link M + 1 in tool 2)
    and turns by the heading change there.

    Args:
        points: ``(N, 2)`` shape in m, consecutive points l_s apart.
        links_per_segment: k.

    Returns:
        ``(M + 1,)`` turning angles in rad, in [-pi, pi).
    """
    d = np.diff(np.asarray(points, dtype=float), axis=0)
    heading = np.repeat(np.arctan2(d[:, 1], d[:, 0]), links_per_segment)
    return wrap_angle(np.diff(heading))


def chain_points(
    start: np.ndarray, heading: float, turns: np.ndarray, lengths: np.ndarray
) -> np.ndarray:
    """A planar chain's vertices from its first point, heading and turning angles.

    Args:
        start: (2,) first vertex, m.
        heading: the first link's heading, rad.
        turns: (K - 1,) turning angles at the inner vertices, rad.
        lengths: (K,) link lengths, m.

    Returns:
        ``(K + 1, 2)`` vertices in m.
    """
    headings = heading + np.concatenate([[0.0], np.cumsum(turns)])
    steps = np.asarray(lengths)[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])
    return np.vstack([start, start + np.cumsum(steps, axis=0)])


def feature_point_indices(num_points: int, links_per_segment: int) -> np.ndarray:
    """Indices of the feature points among the chain's vertices.

    The chain's ``k (N - 1) + 1`` vertices are its link ends from ``c_1`` to ``c_N``: ``c_n`` is
    the vertex after ``k (n - 1)`` links, at arc length ``(n - 1) l_s``.
    """
    return links_per_segment * np.arange(num_points)
