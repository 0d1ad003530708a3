"""Tests of the quasi-static mass-spring DLO model (docs/method.md, Conventions and Plant)."""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from dlo_drake.dlo import DLO1, DLO2
from dlo_drake.plants.mass_spring import (
    EquilibriumError,
    EquilibriumResult,
    MassSpringModel,
    clamp_points,
    gripper_poses_from_points,
)


def _random_shape(params, rng):
    """A random non-straight shape: random headings, segment lengths within 10 % of l_s."""
    n, ls = params.num_points, params.segment_length
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(rng.normal(0.0, 0.6, n - 1))
    lengths = ls * rng.uniform(0.9, 1.1, n - 1)
    steps = lengths[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    return np.vstack([rng.uniform(-1.0, 1.0, 2), rng.uniform(-1.0, 1.0, 2) + np.cumsum(steps, 0)])


def _chain(params, turns, lengths=None, start=(0.3, -0.2), heading=0.4):
    """A chain from ``start`` with the given turning angle at each inner point."""
    n = params.num_points
    lengths = np.full(n - 1, params.segment_length) if lengths is None else lengths
    headings = heading + np.concatenate([[0.0], np.cumsum(turns)])
    steps = lengths[:, None] * np.stack([np.cos(headings), np.sin(headings)], axis=1)
    return np.vstack([start, np.asarray(start) + np.cumsum(steps, 0)])


def _u_problem(params):
    """Clamps of a U (both grippers heading down, 0.45 L apart) and a straight-line guess."""
    n, length = params.num_points, params.length
    poses = np.array([0.0, 0.0, -np.pi / 2, 0.45 * length, 0.0, -np.pi / 2])
    guess = np.stack([np.linspace(0.0, 0.45 * length, n), np.zeros(n)], axis=1)
    return poses, guess


def _free_hessian(model, points):
    n = model.params.num_points
    return model.hessian(points)[4 : 2 * n - 4, 4 : 2 * n - 4]


@pytest.fixture(scope="module")
def u_equilibrium():
    model = MassSpringModel(DLO1)
    poses, guess = _u_problem(DLO1)
    return model, poses, model.solve_equilibrium(poses, guess)


# ------------------------------------------------------------------------------------------
# Energy and derivatives.


def _central_differences(function, x: np.ndarray, h: float) -> np.ndarray:
    """Rows d function / d x_i by central differences, for a function of (N, 2) points."""
    return np.array(
        [
            (function((x + h * e).reshape(-1, 2)) - function((x - h * e).reshape(-1, 2))) / (2 * h)
            for e in np.eye(x.size)
        ]
    )


@pytest.mark.parametrize("params", [DLO1, DLO2.with_num_points(7), DLO1.with_num_points(5)])
def test_gradient_matches_central_differences(params):
    """The analytic gradient equals central differences of the energy (relative error < 1e-6)."""
    model = MassSpringModel(params)
    rng = np.random.default_rng(1)
    h = 1e-7
    for _ in range(3):
        points = _random_shape(params, rng)
        x = points.reshape(-1)
        numeric = _central_differences(model.energy, x, h)
        analytic = model.gradient(points)
        assert analytic.shape == (2 * params.num_points,)
        assert np.linalg.norm(analytic - numeric) < 1e-6 * np.linalg.norm(analytic)


@pytest.mark.parametrize("params", [DLO1, DLO2.with_num_points(7), DLO1.with_num_points(5)])
def test_hessian_matches_central_differences_of_gradient(params):
    """The analytic Hessian equals central differences of the gradient and is symmetric, banded."""
    model = MassSpringModel(params)
    rng = np.random.default_rng(2)
    h = 1e-7
    for _ in range(3):
        points = _random_shape(params, rng)
        x = points.reshape(-1)
        numeric = _central_differences(model.gradient, x, h)
        analytic = model.hessian(points)
        assert np.linalg.norm(analytic - numeric) < 1e-6 * np.linalg.norm(analytic)
        np.testing.assert_array_equal(analytic, analytic.T)
        rows, cols = np.indices(analytic.shape)
        assert np.all(analytic[np.abs(rows - cols) > 5] == 0.0)


def test_energy_of_straight_chain_at_rest_length_is_zero():
    """A straight chain with every segment at rest length has zero energy and zero gradient."""
    model = MassSpringModel(DLO1)
    points = _chain(DLO1, np.zeros(DLO1.num_points - 2))
    assert model.energy(points) == pytest.approx(0.0, abs=1e-20)
    assert np.max(np.abs(model.gradient(points))) < 1e-9


def test_energy_of_one_stretched_segment():
    """A straight chain with one segment stretched by delta stores ks/2 delta^2."""
    model = MassSpringModel(DLO1)
    delta = 1.5e-3
    lengths = np.full(DLO1.num_points - 1, DLO1.segment_length)
    lengths[4] += delta
    points = _chain(DLO1, np.zeros(DLO1.num_points - 2), lengths)
    assert model.energy(points) == pytest.approx(DLO1.ks / 2 * delta**2, rel=1e-8)


@pytest.mark.parametrize("angle", [0.3, -1.2, 3.0])
def test_energy_of_one_bend(angle):
    """A single turn of angle g at one inner point stores kb/2 g^2 (atan2 keeps |g| up to pi)."""
    model = MassSpringModel(DLO2)
    turns = np.zeros(DLO2.num_points - 2)
    turns[3] = angle
    assert model.energy(_chain(DLO2, turns)) == pytest.approx(DLO2.kb / 2 * angle**2, rel=1e-10)


# ------------------------------------------------------------------------------------------
# Clamping.


def test_clamp_points_heading_convention():
    """phi points from the gripper into the DLO: c_2 = c_1 + l_s u(phi1), likewise c_{N-1}."""
    ls = 0.1
    points = clamp_points(np.array([1.0, 2.0, 0.0, 1.7, 2.0, np.pi]), ls)
    np.testing.assert_allclose(points, [[1.0, 2.0], [1.1, 2.0], [1.6, 2.0], [1.7, 2.0]], atol=1e-15)
    points = clamp_points(np.array([0.0, 0.0, np.pi / 2, 0.5, 0.0, -np.pi / 2]), ls)
    np.testing.assert_allclose(points, [[0, 0], [0, 0.1], [0.5, -0.1], [0.5, 0]], atol=1e-15)


def test_clamp_points_and_gripper_poses_round_trip():
    """gripper_poses_from_points inverts clamp_points (headings wrapped into (-pi, pi])."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        poses = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-4, 4, 1)] * 2)
        poses[3:5] += 0.5
        recovered = gripper_poses_from_points(clamp_points(poses, DLO1.segment_length))
        np.testing.assert_allclose(recovered[[0, 1, 3, 4]], poses[[0, 1, 3, 4]], atol=1e-15)
        wrapped = np.remainder(recovered[[2, 5]] - poses[[2, 5]] + np.pi, 2 * np.pi) - np.pi
        np.testing.assert_allclose(wrapped, 0.0, atol=1e-12)
        assert np.all(np.abs(recovered[[2, 5]]) <= np.pi)
    shape = _chain(DLO1, np.full(DLO1.num_points - 2, 0.2))
    np.testing.assert_array_equal(
        clamp_points(gripper_poses_from_points(shape), DLO1.segment_length)[[0, 3]], shape[[0, -1]]
    )


# ------------------------------------------------------------------------------------------
# Equilibrium.


def test_equilibrium_holds_clamped_points_exactly(u_equilibrium):
    """The equilibrium's four clamped points are exactly the gripper clamp points."""
    _, poses, result = u_equilibrium
    assert isinstance(result, EquilibriumResult)
    assert result.converged
    np.testing.assert_array_equal(
        result.points[[0, 1, -2, -1]], clamp_points(poses, DLO1.segment_length)
    )


def test_equilibrium_has_zero_gradient_on_free_coordinates(u_equilibrium):
    """The gradient on the free coordinates is below the tolerance at the equilibrium."""
    model, _, result = u_equilibrium
    gradient = model.gradient(result.points)[4:-4]
    assert np.max(np.abs(gradient)) == pytest.approx(result.gradient_norm)
    assert result.gradient_norm <= model.gradient_tolerance <= 1e-8
    assert result.energy == pytest.approx(model.energy(result.points), rel=1e-12)


def test_equilibrium_is_a_minimum(u_equilibrium):
    """The Hessian on the free coordinates is positive definite at the equilibrium."""
    model, _, result = u_equilibrium
    assert np.linalg.eigvalsh(_free_hessian(model, result.points))[0] > 0.0


def test_equilibrium_is_accurate_in_position():
    """At the default tolerance the equilibrium is within 1e-9 m of a far tighter solve."""
    for params in (DLO1, DLO2.with_num_points(80)):
        poses, guess = _u_problem(params)
        model = MassSpringModel(params)
        points = model.equilibrium(poses, guess)
        tight = MassSpringModel(params, gradient_tolerance=1e-10, max_iterations=10)
        assert np.max(np.abs(tight.solve_equilibrium(poses, points).points - points)) < 1e-9


def test_equilibrium_is_invariant_under_rigid_motion(u_equilibrium):
    """Rotating and translating both gripper poses rotates and translates the equilibrium."""
    _model, poses, result = u_equilibrium
    angle, offset = 0.7, np.array([0.25, -0.4])
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    moved = poses.copy()
    for m in (0, 3):
        moved[m : m + 2] = rotation @ poses[m : m + 2] + offset
        moved[m + 2] += angle
    _, guess = _u_problem(DLO1)
    expected = result.points @ rotation.T + offset
    # From the moved straight guess (cold), and from the old equilibrium (a large rigid jump).
    for start in (guess @ rotation.T + offset, result.points):
        np.testing.assert_allclose(
            MassSpringModel(DLO1).equilibrium(moved, start), expected, atol=1e-9
        )


def test_warm_start_follows_a_path_continuously():
    """Small gripper steps give small shape steps, and retracing the path restores the shape."""
    model = MassSpringModel(DLO1)
    poses, guess = _u_problem(DLO1)
    points = start = model.equilibrium(poses, guess)
    ls = DLO1.segment_length
    steps = [
        np.array([3e-3 * math.cos(k / 9), 3e-3 * math.sin(k / 9), 8e-3, 0.0, -3e-3, -8e-3])
        for k in range(40)
    ]
    for sign, sequence in ((1.0, steps), (-1.0, steps[::-1])):
        for step in sequence:
            new_poses = poses + sign * step
            result = model.solve_equilibrium(new_poses, points)
            assert result.converged and result.iterations <= 5
            clamp_motion = np.max(
                np.linalg.norm(clamp_points(new_poses, ls) - clamp_points(poses, ls), axis=1)
            )
            assert np.max(np.linalg.norm(result.points - points, axis=1)) < 4.0 * clamp_motion
            poses, points = new_poses, result.points
    np.testing.assert_allclose(points, start, atol=1e-8)


def test_call_history_does_not_change_results():
    """A model reused along a path (reusing its last factorization) matches fresh models."""
    params = DLO2.with_num_points(12)
    poses, guess = _u_problem(params)
    reused = MassSpringModel(params)
    points = reused.equilibrium(poses, guess)
    for k in range(10):
        poses = poses + np.array([2e-3, 1e-3, 5e-3 * (-1) ** k, -2e-3, 0.0, 5e-3])
        fresh = MassSpringModel(params).equilibrium(poses, points)
        points = reused.equilibrium(poses, points)
        np.testing.assert_allclose(points, fresh, atol=1e-9)


@pytest.mark.parametrize("num_points", [5, 6])
def test_equilibrium_with_few_free_points(num_points):
    """With one or two free points (N = 5, 6) the equilibrium is still a converged minimum."""
    params = DLO1.with_num_points(num_points)
    poses, guess = _u_problem(params)
    model = MassSpringModel(params)
    result = model.solve_equilibrium(poses, guess)
    assert result.converged
    assert np.linalg.eigvalsh(_free_hessian(model, result.points))[0] > 0.0


def _elastica_mid_height(m, num_points, *, bump=0.05):
    """(discrete, closed-form) mid-span heights of the first symmetric clamped-clamped mode."""
    params = DLO1.with_num_points(num_points)
    length = params.length
    chord = length * (2 * ellipe(m) / ellipk(m) - 1)  # a / L = 2 E(m) / K(m) - 1
    s = np.linspace(0.0, 1.0, num_points)
    guess = np.stack([chord * s, bump * length * np.sin(np.pi * s) ** 2], axis=1)
    model = MassSpringModel(params)
    result = model.solve_equilibrium(np.array([0.0, 0.0, 0.0, chord, 0.0, np.pi]), guess)
    assert result.converged
    points = result.points
    np.testing.assert_allclose(points[:, 1], points[::-1, 1], atol=1e-9)  # a symmetric arch
    assert np.linalg.eigvalsh(_free_hessian(model, points))[0] > 0.0
    return points[(num_points - 1) // 2, 1], math.sqrt(m) * length / ellipk(m), params


@pytest.mark.parametrize(
    "m, sizes",
    # For m = 0.8 the ends are only a = 0.044 L apart; with N <= 21 each clamped segment
    # (l_s >= L/20) is longer than that gap, and the discrete rod settles in another shape.
    [(0.5, (11, 21, 41, 81)), (0.8, (41, 81, 161))],
)
def test_buckled_rod_approaches_elastica(m, sizes):
    """The buckled clamped rod's mid-span height converges to sqrt(m) L / K(m) as N grows."""
    errors = []
    for n in sizes:
        height, exact, _ = _elastica_mid_height(m, n)
        errors.append(abs(height - exact) / exact)
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 0.02
    # First order in l_s: doubling N halves the error.
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.4))


@pytest.mark.parametrize("m", [0.5, 0.8])
def test_elastica_error_is_the_clamp_offset(m):
    """The O(l_s) error is the clamp offset: the model matches an elastica clamped mid-segment."""
    # A clamped segment's heading is the tangent at its midpoint, so the discrete rod behaves as
    # an elastica of length L - l_s and chord a - l_s.
    for n in (41, 81):
        height, _, params = _elastica_mid_height(m, n)
        length, ls = params.length, params.segment_length
        chord = length * (2 * ellipe(m) / ellipk(m) - 1)
        ratio = (chord - ls) / (length - ls)
        m_eff = brentq(lambda q, r=ratio: 2 * ellipe(q) / ellipk(q) - 1 - r, 1e-9, 0.8261)
        exact = math.sqrt(m_eff) * (length - ls) / ellipk(m_eff)
        assert abs(height - exact) / exact < 2e-3


def test_straight_compressed_chain_buckles():
    """A perfectly straight compressed chain (an unstable equilibrium) buckles into a minimum."""
    m = 0.5
    params = DLO1.with_num_points(21)
    model = MassSpringModel(params)
    chord = params.length * (2 * ellipe(m) / ellipk(m) - 1)
    guess = np.stack([np.linspace(0.0, chord, 21), np.zeros(21)], axis=1)
    result = model.solve_equilibrium(np.array([0.0, 0.0, 0.0, chord, 0.0, np.pi]), guess)
    assert result.converged
    assert np.linalg.eigvalsh(_free_hessian(model, result.points))[0] > 0.0
    height, _, _ = _elastica_mid_height(m, 21)
    assert abs(result.points[10, 1]) == pytest.approx(height, rel=1e-6)


@pytest.mark.parametrize("params", [DLO1, DLO2])
def test_converges_from_a_poor_guess(params):
    """From a straight-line guess for a U shape's clamps Newton converges to a minimum (N = 10)."""
    poses, guess = _u_problem(params)
    model = MassSpringModel(params)
    result = model.solve_equilibrium(poses, guess)
    assert result.converged and result.iterations < 20
    assert result.gradient_norm <= model.gradient_tolerance
    assert np.linalg.eigvalsh(_free_hessian(model, result.points))[0] > 0.0
    points = result.points
    assert np.all(points[2:-2, 1] < -params.segment_length)  # the U hangs below the grippers
    np.testing.assert_allclose(points[:, 1], points[::-1, 1], atol=1e-9)


def test_not_converging_is_reported():
    """Without convergence solve_equilibrium says so and equilibrium raises EquilibriumError."""
    poses, guess = _u_problem(DLO1)
    model = MassSpringModel(DLO1, max_iterations=1)
    result = model.solve_equilibrium(poses, guess)
    assert not result.converged and result.iterations == 1
    assert result.gradient_norm > model.gradient_tolerance
    with pytest.raises(EquilibriumError, match="gradient norm"):
        model.equilibrium(poses, guess)


# ------------------------------------------------------------------------------------------
# Input validation.

_POSES, _GUESS = _u_problem(DLO1)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda m: m.equilibrium(_POSES[:5], _GUESS), "gripper_poses"),
        (
            lambda m: m.equilibrium(np.where(np.arange(6) == 2, np.nan, _POSES), _GUESS),
            "gripper_poses",
        ),
        (lambda m: m.equilibrium(["a"] * 6, _GUESS), "gripper_poses"),
        (lambda m: m.solve_equilibrium(_POSES, _GUESS[:-1]), "initial_guess"),
        (lambda m: m.solve_equilibrium(_POSES, _GUESS.T), "initial_guess"),
        (
            lambda m: m.solve_equilibrium(_POSES, np.where(_GUESS > 0.1, np.inf, _GUESS)),
            "initial_guess",
        ),
        (lambda m: m.energy(_GUESS[:, 0]), "points"),
        (lambda m: m.gradient(np.full((10, 2), np.nan)), "points"),
        (lambda m: m.hessian(_GUESS[:3]), "points"),
        (lambda m: clamp_points(_POSES[None], 0.1), "gripper_poses"),
        (lambda m: clamp_points(_POSES, -0.1), "segment_length"),
        (lambda m: gripper_poses_from_points(_GUESS[:3]), "points"),
        (lambda m: MassSpringModel("DLO1"), "params"),
        (lambda m: MassSpringModel(DLO1, gradient_tolerance=0.0), "gradient_tolerance"),
        (lambda m: MassSpringModel(DLO1, max_iterations=0), "max_iterations"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(call, name):
    """Malformed inputs raise a ValueError whose message names the offending argument."""
    with pytest.raises(ValueError, match=name):
        call(MassSpringModel(DLO1))
