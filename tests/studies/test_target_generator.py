import math

import numpy as np
import pytest

from dlo_drake.dlo import DloParams
from dlo_drake.plants.mass_spring import MassSpringModel, gripper_poses_from_points
from dlo_drake.shapes import family_shape, is_self_intersecting
from dlo_drake.studies import target_generator as generator

DLO1 = DloParams(0.7, 0.007, 126e6, 10)
DISTRIBUTION = generator.TargetDistribution()


@pytest.fixture(scope="module")
def equilibria():
    return generator.mass_spring_equilibria(DLO1)


@pytest.fixture(scope="module")
def tasks(equilibria):
    return [generator.random_task(index, 7, equilibria, 0.7, 10) for index in range(6)]


def test_targets_are_the_plants_own_equilibria(tasks):
    """Both shapes of a task are equilibria of the plant at their clamp poses: Newton started
    at them stays there."""
    model = MassSpringModel(DLO1)
    for task in tasks:
        for shape, poses in (
            (task.initial, task.initial_poses),
            (task.desired, task.desired_poses),
        ):
            assert np.allclose(poses, gripper_poses_from_points(shape), atol=1e-12)
            result = model.solve_equilibrium(poses, shape)
            assert result.converged and np.abs(result.points - shape).max() < 1e-9


def test_same_seed_and_index_give_the_same_task(equilibria, tasks):
    """A task depends only on (seed, index): drawn again, or alone, it is identical; another
    index or seed gives another task."""
    again = generator.random_task(3, 7, equilibria, 0.7, 10)
    assert np.array_equal(again.desired, tasks[3].desired)
    assert np.array_equal(again.initial, tasks[3].initial)
    assert not np.allclose(tasks[2].desired, tasks[3].desired)
    other = generator.random_task(3, 8, equilibria, 0.7, 10)
    assert not np.allclose(other.desired, tasks[3].desired)


def test_tasks_respect_the_rejection_rules(tasks):
    """No shape intersects itself, the grippers stay within the stated distances of each other
    and every segment within max_strain of l_s."""
    segment = 0.7 / 9
    for task in tasks:
        for shape in (task.initial, task.desired):
            assert not is_self_intersecting(shape)
            distance = np.linalg.norm(shape[-1] - shape[0]) / 0.7
            assert DISTRIBUTION.min_gripper_distance <= distance
            assert distance <= DISTRIBUTION.max_gripper_distance
            strain = np.linalg.norm(np.diff(shape, axis=0), axis=1) / segment - 1
            assert np.abs(strain).max() <= DISTRIBUTION.max_strain


def test_a_motion_that_brings_the_grippers_too_close_is_rejected(equilibria):
    """Moving one clamp onto the other is rejected (None), as is stretching the cable taut."""
    start = equilibria(gripper_poses_from_points(u := family_shape("U", 0.7, 10)), u)
    poses = gripper_poses_from_points(start)
    closer = poses.copy()
    closer[0:2] = poses[3:5] - [0.05, 0.0]
    assert generator.move(equilibria, start, poses, closer, 0.7, DISTRIBUTION) is None
    apart = poses.copy()
    apart[0:2] = poses[0:2] + (poses[0:2] - poses[3:5])
    assert generator.move(equilibria, start, poses, apart, 0.7, DISTRIBUTION) is None
    small = poses + np.array([0.01, 0.0, 0.05, 0.0, 0.01, 0.0])
    moved = generator.move(equilibria, start, poses, small, 0.7, DISTRIBUTION)
    assert moved is not None and np.allclose(moved[0], small[0:2])


def test_concavity_is_the_side_the_shape_bends_to():
    """A U shape and its mirror bend to opposite sides; a straight line bends to none."""
    shape = family_shape("U", 0.7, 10)
    mirrored = family_shape("U", 0.7, 10, mirror=True)
    assert generator.concavity(shape, 0.7) * generator.concavity(mirrored, 0.7) == -1
    assert generator.concavity(family_shape("I", 0.7, 10), 0.7) == 0
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert generator.signed_chord_area(square) == pytest.approx(1.0)


def test_aligned_distance_ignores_rigid_motions():
    """A rotated and shifted copy of a shape has no change of shape; a mirrored U has."""
    shape = family_shape("U", 0.7, 10)
    angle = 0.7
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    moved = shape @ rotation.T + [0.3, -0.2]
    assert generator.aligned_mean_distance(shape, moved) < 1e-12
    mirrored = family_shape("U", 0.7, 10, mirror=True)
    assert generator.aligned_mean_distance(shape, mirrored) > 0.05


def test_task_stats_describe_the_motion(tasks):
    """The stats give each gripper's displacement and rotation between the two shapes' poses,
    and the flags follow their definitions."""
    task = tasks[0]
    stats = task.stats(0.7)
    start, end = task.initial_poses, task.desired_poses
    assert stats["gripper_displacement_m"][0] == pytest.approx(np.hypot(*(end[:2] - start[:2])))
    assert stats["gripper_rotation_deg"][1] == pytest.approx(
        abs(math.degrees(math.remainder(end[5] - start[5], 2 * math.pi)))
    )
    for task in tasks:
        stats = task.stats(0.7)
        assert stats["large_rotation"] == (
            max(stats["gripper_rotation_deg"]) >= generator.LARGE_ROTATION_DEG
        )
        assert stats["hard"] == (stats["large_rotation"] or stats["opposite_concavity"])


def test_impossible_distribution_raises():
    """A distribution no motion can satisfy ends in GenerationError, not a loop."""
    equilibria = generator.mass_spring_equilibria(DLO1)
    impossible = generator.TargetDistribution(min_gripper_distance=0.97, max_attempts=3)
    with pytest.raises(generator.GenerationError, match="3 draws"):
        generator.random_task(0, 0, equilibria, 0.7, 10, impossible)
