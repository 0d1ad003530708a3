import math

import numpy as np
import pytest
from golden import arc, segment_lengths

from dlo_drake.planning.isg import (
    generate_intermediary_shapes,
    number_of_shapes,
    pivot_index,
)

L, N = 0.7, 10
LS = L / (N - 1)


@pytest.fixture
def concavity_change():
    """An arc bulging up (initial) and the same arc bulging down, shifted (desired)."""
    return arc(N, L, 4.0), arc(N, L, -4.0, start=(0.05, 0.02))


def test_every_segment_keeps_its_length(concavity_change):
    """Every ISG shape keeps every segment at l_s."""
    shapes = generate_intermediary_shapes(*concavity_change, step=0.01)
    for shape in shapes:
        np.testing.assert_allclose(segment_lengths(shape), LS, rtol=1e-12)


def test_last_shape_is_desired_and_k_formula(concavity_change):
    """The last shape equals the desired one exactly and K = floor(max ||delta|| / lambda) + 1."""
    initial, desired = concavity_change
    for step in (0.003, 0.01, 0.05, 1.0):
        shapes = generate_intermediary_shapes(initial, desired, step)
        expected = math.floor(np.max(np.linalg.norm(desired - initial, axis=1)) / step) + 1
        assert len(shapes) == expected == number_of_shapes(initial, desired, step)
        np.testing.assert_array_equal(shapes[-1], desired)


def test_pivot_moves_on_a_line_in_steps_of_lambda(concavity_change):
    """The pivot point sigma moves straight towards its goal by lambda per shape."""
    initial, desired = concavity_change
    step = 0.01
    shapes = generate_intermediary_shapes(initial, desired, step)
    sigma = pivot_index(initial, desired)
    direction = (desired[sigma] - initial[sigma]) / np.linalg.norm(desired[sigma] - initial[sigma])
    for kappa, shape in enumerate(shapes[:-1], start=1):
        np.testing.assert_allclose(shape[sigma], initial[sigma] + kappa * step * direction)


def test_headings_interpolate_linearly(concavity_change):
    """Segment headings of shape kappa are the initial ones plus kappa / (K - 1) of the turn."""
    initial, desired = concavity_change
    shapes = generate_intermediary_shapes(initial, desired, 0.01)
    K = len(shapes)

    def headings(points):
        d = np.diff(points, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    turn = np.angle(np.exp(1j * (headings(desired) - headings(initial))))
    for kappa in range(1, K - 1):
        change = np.angle(np.exp(1j * (headings(shapes[kappa - 1]) - headings(initial))))
        np.testing.assert_allclose(change, kappa / (K - 1) * turn, atol=1e-12)


def test_identical_shapes_plan_one_shape():
    """With nothing to do K = 1 and the plan is the desired shape."""
    shape = arc(N, L, 2.0)
    shapes = generate_intermediary_shapes(shape, shape, 0.01)
    assert shapes.shape == (1, N, 2)


def test_pivot_at_an_end():
    """A pivot at the first or last point still gives exact segments (one-sided walks)."""
    initial = arc(N, L, 0.0)
    desired = initial.copy()
    for sigma_end in (0, N - 1):
        # Rotate about the far end so that the chosen end moves most.
        about = initial[N - 1 - sigma_end]
        angle = 0.6
        c, s = math.cos(angle), math.sin(angle)
        desired = (initial - about) @ np.array([[c, s], [-s, c]]) + about
        assert pivot_index(initial, desired) == sigma_end
        shapes = generate_intermediary_shapes(initial, desired, 0.01)
        for shape in shapes:
            np.testing.assert_allclose(segment_lengths(shape), LS, rtol=1e-12)


def test_prototype_pivot_rule_uses_vertical_displacement():
    """pivot='y' picks the largest |dy|, not the largest displacement."""
    initial = arc(N, L, 0.0)
    desired = initial + np.array([0.2, 0.0])
    desired[:, 1] += np.linspace(0.0, 0.01, N) ** 2  # tiny, largest at the last point
    assert pivot_index(initial, desired, "y") == N - 1
    shapes = generate_intermediary_shapes(initial, desired, 0.01, pivot="y")
    np.testing.assert_array_equal(shapes[-1], desired)


def test_linear_compresses_and_isg_does_not(concavity_change):
    """The paper's Fig. 10 claim: linear interpolation shortens the DLO when the concavity
    changes, ISG keeps its length."""
    initial, desired = concavity_change
    linear = generate_intermediary_shapes(initial, desired, 0.01, method="linear")
    isg = generate_intermediary_shapes(initial, desired, 0.01, method="isg")
    assert len(linear) == len(isg)
    linear_lengths = np.array([segment_lengths(s).sum() for s in linear])
    isg_lengths = np.array([segment_lengths(s).sum() for s in isg])
    assert linear_lengths.min() < 0.95 * L
    np.testing.assert_allclose(isg_lengths, L, rtol=1e-12)


def test_linear_points_move_on_straight_lines(concavity_change):
    """Linear shape kappa is c0 + kappa / K (s - c0)."""
    initial, desired = concavity_change
    shapes = generate_intermediary_shapes(initial, desired, 0.02, method="linear")
    K = len(shapes)
    for kappa, shape in enumerate(shapes, start=1):
        np.testing.assert_allclose(shape, initial + kappa / K * (desired - initial))


def test_none_is_the_desired_shape(concavity_change):
    """Method none plans only the desired shape."""
    initial, desired = concavity_change
    shapes = generate_intermediary_shapes(initial, desired, 0.01, method="none")
    np.testing.assert_array_equal(shapes, desired[np.newaxis])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"step": 0.0}, "isg.step"),
        ({"step": float("nan")}, "isg.step"),
        ({"step": 0.01, "method": "spline"}, "isg.method"),
        ({"step": 0.01, "pivot": "x"}, "isg.pivot"),
    ],
)
def test_bad_arguments_name_the_field(concavity_change, kwargs, field):
    """Bad settings raise ValueError naming the scenario field."""
    with pytest.raises(ValueError, match=field):
        generate_intermediary_shapes(*concavity_change, **kwargs)


def test_mismatched_shapes_are_rejected():
    """Shapes of different sizes raise ValueError."""
    with pytest.raises(ValueError, match="initial and desired"):
        generate_intermediary_shapes(arc(N, L, 0.0), arc(N + 1, L, 0.0), 0.01)
