"""The sliding circle (`vfp_spacing.walk`, `vfp_spacing.fit_spacing`) against the plain
formulas it replaced, to the bit: every path vertex tested with numpy, `circle_crossing` on
arrays, every radius of Brent's search walked afresh."""

import numpy as np
import pytest
from scipy.optimize import brentq

from dlo_drake.perception import vfp_spacing
from dlo_drake.shapes import circle_crossing


def plain_walk(path, radius, num_points):
    """The first vertex ahead at distance >= radius, searched in growing numpy windows."""
    points, last, segment, count = [path[0]], path[0], 0, len(path)
    for _ in range(1, num_points):
        if segment + 1 >= count:
            break
        window = int(2 * radius) + 16
        while True:
            stop = min(segment + 1 + window, count)
            offsets = path[segment + 1 : stop] - last
            outside = np.einsum("ij,ij->i", offsets, offsets) >= radius * radius
            first = int(outside.argmax())
            if outside[first] or stop == count:
                break
            window *= 4
        if not outside[first]:
            break
        end = segment + 1 + first
        start = last if first == 0 else path[end - 1]
        last = start + circle_crossing(start, path[end], last, radius) * (path[end] - start)
        points.append(last)
        segment = end - 1
    return np.array(points)


def plain_fit_spacing(path, num_points, path_length):
    def residual(radius):
        points = plain_walk(path, radius, num_points - 1)
        if len(points) < num_points - 1:
            return -radius
        return float(np.hypot(*(path[-1] - points[-1]))) - radius

    high = path_length / (num_points - 1)
    if high <= 0:
        return 1e-9
    if residual(high) >= 0:
        return high
    low = high
    for _ in range(50):
        low *= 0.5
        if residual(low) > 0:
            break
    else:
        return high
    radius = brentq(residual, low, high, xtol=1e-6)
    for shrink in (0.0, 1e-9, 1e-6, 1e-4):
        candidate = radius * (1.0 - shrink)
        if len(plain_walk(path, candidate, num_points)) == num_points:
            return candidate
    return radius


def paths():
    """Random wiggly and coiled ~1 px paths, hairpins, repeated vertices, coarse zigzags."""
    rng = np.random.default_rng(7)
    for count in (1, 2, 3, 40, 600):
        turn = np.cumsum(rng.normal(scale=rng.choice([0.02, 0.3]), size=count))
        steps = np.column_stack([np.cos(turn), np.sin(turn)]) * rng.uniform(0.5, 1.5, (count, 1))
        yield np.cumsum(steps, axis=0) + rng.uniform(0, 640, 2)
    angles = np.linspace(0.0, np.pi, 200)
    down = np.column_stack([np.zeros(150), np.arange(150.0)])
    bend = np.column_stack([20 - 20 * np.cos(angles), 150 + 20 * np.sin(angles)])
    up = np.column_stack([np.full(150, 40.0), np.arange(149.0, -1, -1)])
    yield np.concatenate([down, bend, up])
    yield np.repeat(np.column_stack([np.arange(50.0), np.zeros(50)]), 3, axis=0)
    yield rng.uniform(0, 100, (30, 2))


@pytest.mark.parametrize("path", list(paths()), ids=lambda path: f"{len(path)} vertices")
def test_walk_and_fit_are_the_plain_formulas(path):
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    for radius in (1e-3, 0.5, 1.0, 7.25, 33.3, 150.0, 1e4):
        for count in (2, 10, 40):
            np.testing.assert_array_equal(
                vfp_spacing.walk(path, radius, count), plain_walk(path, radius, count)
            )
    for count in (2, 10, 25):
        fitted = vfp_spacing.fit_spacing(path, count, length)
        assert fitted == plain_fit_spacing(path, count, length)


def test_walker_keeps_each_radius_and_continues_it():
    path = next(p for p in paths() if len(p) == 600)
    walker = vfp_spacing._Walker(path)
    short = walker.points(12.5, 5)
    np.testing.assert_array_equal(walker.points(12.5, 30), plain_walk(path, 12.5, 30))
    assert walker.points(12.5, 5) == short


def test_circle_crossing_on_floats_is_circle_crossings():
    rng = np.random.default_rng(3)
    cases = [rng.normal(size=(3, 2)) * scale for scale in (1e-3, 1.0, 300.0) for _ in range(3000)]
    # Start on the circle (0 / 0 in numpy: nan), end on the start, end at the centre.
    cases += [
        np.array([[3.0, 4.0], [3.0, 4.0], [0.0, 0.0]]),
        np.array([[3.0, 4.0], [0, 0], [0, 0]]),
    ]
    for start, end, centre in cases:
        radius = float(np.hypot(*(start - centre))) * rng.choice([1.0, 1.5])
        with np.errstate(all="ignore"):
            plain = circle_crossing(start, end, centre, radius)
            floats = vfp_spacing._circle_crossing(*start, *end, *centre, radius)
        np.testing.assert_array_equal(floats, plain)
