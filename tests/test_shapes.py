"""Tests of dlo_drake.shapes: shape families, chord sampling, transforms and validation."""

import math

import numpy as np
import pytest

from dlo_drake import shapes
from dlo_drake.shapes import ShapeError

LENGTHS = (0.35, 0.5, 0.7, 1.0)
COUNTS = (5, 8, 10, 12, 14, 20, 40)


def heading(points: np.ndarray, segment: int) -> float:
    """Heading in rad of the segment from points[segment] to points[segment + 1]."""
    dx, dy = points[segment + 1] - points[segment]
    return math.atan2(dy, dx)


@pytest.mark.parametrize("family", shapes.FAMILIES)
def test_every_family_has_exact_chords(family):
    """Every family, for every L and N of the project, gives N points spaced exactly l_s apart."""
    for length in LENGTHS:
        curve = shapes.family_curve(family, length)
        for num_points in COUNTS:
            segment_length = length / (num_points - 1)
            sampled = shapes.sample_at_chord(curve, segment_length, num_points)
            assert sampled.shape == (num_points, 2)
            np.testing.assert_allclose(
                shapes.segment_lengths(sampled), segment_length, rtol=0, atol=1e-12
            )
            np.testing.assert_array_equal(sampled[0], curve[0])
            shape = shapes.family_shape(family, length, num_points)
            assert shape.shape == (num_points, 2)
            np.testing.assert_allclose(
                shapes.segment_lengths(shape), segment_length, rtol=0, atol=1e-9
            )
            np.testing.assert_array_equal(shape[0], [0.0, 0.0])
            np.testing.assert_allclose(shape, sampled - curve[0], atol=1e-15)
            assert not shapes.is_self_intersecting(shape)


def test_u_golden_values():
    """The U curve (L = 0.7) starts at the origin and bottoms out at -0.256 r at x = pi r/14."""
    length = 0.7
    r = length / 0.7054 + 0.05
    curve = shapes.family_curve("U", length)
    np.testing.assert_array_equal(curve[0], [0.0, 0.0])
    assert np.interp(math.pi * r / 14, curve[:, 0], curve[:, 1]) == pytest.approx(
        -0.256 * r, abs=1e-7
    )
    assert curve[:, 1].min() == pytest.approx(-0.256 * r, abs=1e-7)
    assert np.interp(math.pi * r / 7, curve[:, 0], curve[:, 1]) == pytest.approx(0.0, abs=1e-7)
    shape = shapes.family_shape("U", length, 10)
    np.testing.assert_array_equal(shape[0], [0.0, 0.0])
    assert shape[:, 1].min() < -0.2 * r


def test_m_curve_amplitude():
    """The M curve swings between +-0.6 r with r = L/16.2052."""
    length = 0.7
    r = length / 16.2052
    curve = shapes.family_curve("M", length)
    assert curve[:, 1].max() == pytest.approx(0.6 * r, rel=1e-6)
    assert curve[:, 1].min() == pytest.approx(-0.6 * r, rel=1e-6)


def test_wave_amplitudes():
    """QSW peaks at 0.2 r at x = pi r/3 and HSW at 0.1 r at x = pi r/6, with r = L/1.0704."""
    length = 0.5
    r = length / 1.0704
    qsw = shapes.family_curve("QSW", length)
    hsw = shapes.family_curve("HSW", length)
    assert np.interp(math.pi * r / 3, qsw[:, 0], qsw[:, 1]) == pytest.approx(0.2 * r, abs=1e-7)
    assert qsw[:, 1].max() == pytest.approx(0.2 * r, abs=1e-7)
    assert np.interp(math.pi * r / 6, hsw[:, 0], hsw[:, 1]) == pytest.approx(0.1 * r, abs=1e-7)
    assert hsw[:, 1].max() == pytest.approx(0.1 * r, abs=1e-7)


def test_end_margin_continues_the_formula():
    """The M curve continues its formula 5% past x = 5 pi r, and its shape ends just past it."""
    length = 0.7
    r = length / 16.2052
    curve = shapes.family_curve("M", length)
    assert curve[-1, 0] == pytest.approx(1.05 * 5 * math.pi * r)
    np.testing.assert_allclose(curve[:, 1], 0.6 * r * np.sin(0.6 * curve[:, 0] / r), atol=1e-15)
    shape = shapes.family_shape("M", length, 40)
    assert 5 * math.pi * r < shape[-1, 0] < 1.001 * 5 * math.pi * r


def test_i_is_straight():
    """The I shape lies on y = 0 with its points at x = k l_s."""
    shape = shapes.family_shape("I", 1.2, 7)
    np.testing.assert_allclose(shape[:, 0], np.arange(7) * 0.2, atol=1e-12)
    np.testing.assert_array_equal(shape[:, 1], 0.0)


def test_s_is_rotated_60_degrees():
    """The S curve's initial tangent is the unrotated slope -0.9 turned by +60 deg."""
    curve = shapes.family_curve("S", 0.7)
    assert heading(curve, 0) == pytest.approx(math.atan(-0.9) + math.radians(60), abs=1e-3)


def test_l_starts_vertical_and_ends_horizontal():
    """The L shape first heads down (-80 deg) and its last segment heads +10 deg."""
    shape = shapes.family_shape("L", 0.7, 10)
    assert heading(shape, 0) == pytest.approx(math.radians(-80), abs=1e-9)
    assert heading(shape, 8) == pytest.approx(math.radians(10), abs=1e-9)
    r = 0.7 / 9.0708
    start = shapes.family_curve("L", 0.7)[0]
    np.testing.assert_allclose(start, shapes.rotate([[-r, 4 * r]], math.radians(10))[0])


def test_rotate_preserves_lengths_and_inverts():
    """Rotating keeps segment lengths, and rotating back by -angle restores the points."""
    shape = shapes.family_shape("S", 0.5, 10)
    about = (0.3, -0.2)
    turned = shapes.rotate(shape, 1.1, about=about)
    np.testing.assert_allclose(
        shapes.segment_lengths(turned), shapes.segment_lengths(shape), atol=1e-15
    )
    np.testing.assert_allclose(shapes.rotate(turned, -1.1, about=about), shape, atol=1e-15)
    np.testing.assert_allclose(shapes.rotate([[1.0, 0.0]], math.pi / 2), [[0.0, 1.0]], atol=1e-15)


def test_mirror_and_translate():
    """Mirror maps y -> 2 about_y - y (or x), twice is the identity; translate shifts points."""
    shape = shapes.family_shape("U", 0.7, 10)
    about = (0.1, 0.25)
    np.testing.assert_allclose(shapes.mirror(shape, "x", about)[:, 1], 0.5 - shape[:, 1])
    np.testing.assert_allclose(shapes.mirror(shape, "y", about)[:, 0], 0.2 - shape[:, 0])
    for axis in ("x", "y"):
        twice = shapes.mirror(shapes.mirror(shape, axis, about), axis, about)
        np.testing.assert_allclose(twice, shape, atol=1e-15)
    np.testing.assert_allclose(shapes.translate(shape, (0.1, -0.3)), shape + np.array([0.1, -0.3]))
    with pytest.raises(ShapeError, match="axis"):
        shapes.mirror(shape, "z")


def test_reverse():
    """Reversing orders the same points from the other end and does not alias the input."""
    shape = shapes.family_shape("QSW", 0.7, 10)
    reversed_shape = shapes.reverse(shape)
    np.testing.assert_array_equal(reversed_shape, shape[::-1])
    reversed_shape[0] = 99.0
    assert shape[-1, 0] != 99.0


def test_family_shape_placement_order():
    """family_shape mirrors across the chord, then rotates about the first point, then moves it
    to translation."""
    base = shapes.family_shape("U", 0.7, 10)
    placed = shapes.family_shape("U", 0.7, 10, translation=(0.1, 0.2), rotation=0.3, mirror=True)
    expected = shapes.translate(shapes.rotate(shapes.mirror_across_chord(base), 0.3), (0.1, 0.2))
    np.testing.assert_allclose(placed, expected, atol=1e-15)
    np.testing.assert_allclose(placed[0], [0.1, 0.2])
    chord = math.atan2(base[-1, 1], base[-1, 0])
    assert heading(placed, 0) == pytest.approx(2 * chord - heading(base, 0) + 0.3, abs=1e-12)


def test_mirror_across_chord_flips_concavity_and_keeps_the_ends():
    """Mirroring across the chord keeps both ends and segment lengths, flips the turning
    angles, and twice is the identity."""
    base = shapes.family_shape("S", 0.7, 10, translation=(0.3, -0.1), rotation=0.4)
    mirrored = shapes.mirror_across_chord(base)
    np.testing.assert_allclose(mirrored[[0, -1]], base[[0, -1]], atol=1e-15)
    np.testing.assert_allclose(
        shapes.segment_lengths(mirrored), shapes.segment_lengths(base), rtol=1e-12
    )

    def turns(points):
        d = np.diff(points, axis=0)
        return np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))

    np.testing.assert_allclose(turns(mirrored), -turns(base), atol=1e-12)
    np.testing.assert_allclose(shapes.mirror_across_chord(mirrored), base, atol=1e-15)
    with pytest.raises(shapes.ShapeError, match="no chord"):
        shapes.mirror_across_chord(np.zeros((5, 2)))
    rotated = shapes.family_shape("L", 0.7, 10, rotation=-0.5)
    assert heading(rotated, 8) == pytest.approx(math.radians(10) - 0.5, abs=1e-9)


def test_sample_at_chord_too_short_raises():
    """A 0.5 m curve cannot hold a 0.7 m DLO, and the error gives the curve's length."""
    line = np.column_stack([np.linspace(0.0, 0.5, 100), np.zeros(100)])
    with pytest.raises(ShapeError, match=r"only 7 of 10 points.*0\.5000 m"):
        shapes.sample_at_chord(line, 0.7 / 9, 10)


def test_sample_at_chord_on_coarse_polyline():
    """Chords stay exact when several chords fall on one long polyline segment."""
    polyline = np.array([[0.0, 0.0], [0.7, 0.0], [0.7, 0.7]])
    points = shapes.sample_at_chord(polyline, 0.1, 14)
    np.testing.assert_allclose(shapes.segment_lengths(points), 0.1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(points[:8, 0], np.arange(8) * 0.1, atol=1e-15)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: shapes.sample_at_chord([[0, 0], [1, 0]], 0.0, 3), "segment_length"),
        (lambda: shapes.sample_at_chord([[0, 0], [1, 0]], 0.1, 1), "num_points"),
        (lambda: shapes.sample_at_chord([[0, 0]], 0.1, 3), "curve"),
        (lambda: shapes.sample_at_chord([1, 2, 3], 0.1, 3), "curve"),
        (lambda: shapes.family_shape("Q", 0.7, 10), "I, U, S, L, M, QSW, HSW"),
        (lambda: shapes.family_shape("U", -0.7, 10), "length"),
        (lambda: shapes.family_shape("U", 0.7, 2.5), "num_points"),
        (lambda: shapes.family_shape("U", 0.7, 10, translation=(1.0,)), "translation"),
        (lambda: shapes.family_shape("U", 0.7, 10, rotation=math.nan), "rotation"),
        (lambda: shapes.family_curve("U", 0.7, samples=1), "samples"),
    ],
)
def test_bad_arguments_raise_shape_error(call, message):
    """User-facing mistakes raise ShapeError naming the offending argument."""
    with pytest.raises(ShapeError, match=message):
        call()


def test_family_shape_too_few_points_names_family():
    """A family that cannot hold N points raises ShapeError naming the family."""
    with pytest.raises(ShapeError, match=r"'U'.*only 1 of 2"):
        shapes.family_shape("U", 0.7, 2)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([[0.0, 0.0], [0.1, 0.0]], "expected 3 points, got 2"),
        ([[0.0, 0.0], [0.1, 0.0], [0.2, math.nan]], "point 3 has non-finite"),
        ([[0.0, 0.0], [0.1, 0.0], "x"], r"list of \[x, y\] pairs"),
        ([0.0, 0.1, 0.2], r"list of \[x, y\] pairs"),
        ([[0.0, 0.0, 0.0]] * 3, r"list of \[x, y\] pairs"),
        ([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0]], "points 2 and 3 are the same point"),
        (
            [[0.0, 0.0], [0.1, 0.0], [0.1, 0.12]],
            r"segment 2 \(points 2-3\) is 120\.000 mm long, but l_s is 100\.000 mm",
        ),
    ],
)
def test_validate_points_rejects(points, message):
    """validate_points names the field and says exactly what is wrong."""
    with pytest.raises(ShapeError, match=message) as error:
        shapes.validate_points(points, 3, 0.1, name="scenario.desired.points")
    assert "scenario.desired.points" in str(error.value)


def test_validate_points_projects_to_exact_segment_length():
    """A list 1% off l_s is rescaled to exact l_s, keeping point 1 and segment directions."""
    shape = shapes.family_shape("S", 0.7, 10, translation=(0.2, 0.1))
    steps = np.diff(shape, axis=0) * np.linspace(0.99, 1.01, 9)[:, None]
    noisy = np.vstack([shape[:1], shape[0] + np.cumsum(steps, axis=0)]).tolist()
    projected = shapes.validate_points(noisy, 10, 0.7 / 9)
    assert projected.dtype == float
    np.testing.assert_allclose(shapes.segment_lengths(projected), 0.7 / 9, rtol=0, atol=1e-15)
    np.testing.assert_allclose(projected, shape, atol=1e-15)


def test_is_self_intersecting():
    """A figure-eight crosses itself; U, L and a rotated straight line do not."""
    t = np.linspace(0.2, 2 * math.pi - 0.2, 40)
    figure_eight = np.column_stack([np.cos(t), np.sin(2 * t) / 2])
    assert shapes.is_self_intersecting(figure_eight)
    assert not shapes.is_self_intersecting(shapes.family_shape("U", 0.7, 10))
    assert not shapes.is_self_intersecting(shapes.family_shape("L", 0.7, 40))
    line = shapes.family_shape("I", 0.7, 20, rotation=0.7)
    assert not shapes.is_self_intersecting(line)
    assert shapes.is_self_intersecting([[0, 0], [1, 0], [1, 1], [0.5, -1]])


def test_circle_crossing_golden_values():
    """circle_crossing returns where a segment leaves a circle: golden cases and the
    distance property on random segments."""
    centre = np.zeros(2)
    assert shapes.circle_crossing(np.zeros(2), np.array([2.0, 0.0]), centre, 1.0) == 0.5
    assert shapes.circle_crossing(np.array([1.0, 0.0]), np.array([3.0, 0.0]), centre, 1.0) == 0.0
    rng = np.random.default_rng(4)
    for _ in range(50):
        start = rng.uniform(-0.5, 0.5, 2)
        end = rng.uniform(-1, 1, 2)
        end = end / np.linalg.norm(end) * rng.uniform(1.0, 3.0)
        t = shapes.circle_crossing(start, end, centre, 1.0)
        assert np.linalg.norm(start + t * (end - start)) == pytest.approx(1.0, abs=1e-12)
