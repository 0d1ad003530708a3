"""Planar shapes of a deformable linear object (docs/method.md, Conventions and Shapes).

A DLO shape is an `(N, 2)` array of points in the table plane, spaced `l_s = L / (N - 1)` apart
(docs/method.md, Conventions). This module provides:

- the shape families of the authors' MATLAB prototype (docs/method.md, Shapes): a dense curve per
  family (`family_curve`), sampled to N points at chord `l_s` (`sample_at_chord`) and placed in
  the plane (`family_shape`);
- rigid transforms of point lists (`translate`, `rotate`, `mirror`, `reverse`);
- validation of explicit point lists, e.g. from a scenario file (`validate_points`), and a
  self-intersection test (`is_self_intersecting`).

Units: lengths and coordinates in m, angles in rad (counter-clockwise positive). Pure numpy.
User-facing mistakes raise `ShapeError` (a `ValueError`) with a message naming what is wrong.
"""

import math
import numbers
from collections.abc import Callable

import numpy as np

from dlo_drake.errors import UserError

FAMILIES: tuple[str, ...] = ("I", "U", "S", "L", "M", "QSW", "HSW")

# Every family's curve is continued past its nominal end, with the same formula, by this fraction
# of its nominal parameter range. See `family_curve` for why.
_END_MARGIN = 0.05

# A chord counts as reached when it is within this relative amount of l_s (floating-point slack,
# so that e.g. a straight curve exactly (N - 1) l_s long holds N points).
_CHORD_RTOL = 1e-12


class ShapeError(UserError):
    """A shape that cannot represent the DLO (message names what is wrong)."""


def _rotation_matrix(angle: float) -> np.ndarray:
    """The 2x2 matrix of a counter-clockwise rotation by `angle` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _check_number(value, name: str, bound: str = "") -> float:
    """`value` as a float if it is a finite number satisfying `bound` ("", "> 0" or ">= 0")."""
    valid = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if valid and bound:
        valid = value > 0 if bound == "> 0" else value >= 0
    if not valid:
        requirement = f"a finite number {bound}".rstrip()
        raise ShapeError(f"{name} must be {requirement}, got {value!r}")
    return float(value)


def _check_count(value, name: str, minimum: int) -> int:
    """`value` as an int if it is an integer >= `minimum`, else ShapeError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ShapeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ShapeError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def _as_points(points, name: str = "points") -> np.ndarray:
    """`points` as a float `(M, 2)` array with M >= 1, else ShapeError naming `name`."""
    try:
        array = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be a list of [x, y] pairs, got {points!r}") from None
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
        raise ShapeError(
            f"{name} must be a list of [x, y] pairs, got an array of shape {array.shape}"
        )
    return array


def _as_vector(value, name: str) -> np.ndarray:
    """`value` as a finite float array of shape (2,), else ShapeError naming `name`."""
    try:
        vector = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be a pair [x, y] of numbers, got {value!r}") from None
    if vector.shape != (2,) or not np.all(np.isfinite(vector)):
        raise ShapeError(f"{name} must be a pair [x, y] of finite numbers, got {value!r}")
    return vector


def _graph(x_end: float, y: Callable[[np.ndarray], np.ndarray], samples: int) -> np.ndarray:
    """The graph of `y(x)` for x in [0, x_end (1 + margin)], `samples` points uniform in x."""
    x = np.linspace(0.0, x_end * (1.0 + _END_MARGIN), samples)
    return np.column_stack([x, y(x)])


def _curve_i(length: float, samples: int) -> np.ndarray:
    return _graph(length, np.zeros_like, samples)


def _curve_u(length: float, samples: int) -> np.ndarray:
    r = length / 0.7054 + 0.05
    return _graph(math.pi * r / 7.0, lambda x: -0.256 * r * np.sin(7.0 * x / r), samples)


def _curve_s(length: float, samples: int) -> np.ndarray:
    r = length / 1.2347 + 0.05
    curve = _graph(math.pi * r / 3.0, lambda x: -0.15 * r * np.sin(6.0 * x / r), samples)
    return curve @ _rotation_matrix(math.radians(60.0)).T


def _curve_l(length: float, samples: int) -> np.ndarray:
    r = length / (9.5708 - 0.5)
    # Arc-length parameter s of the unit-scale curve: vertical leg s in [0, 4), quarter circle
    # s in [4, 4 + pi/2), horizontal leg beyond.
    corner = 4.0 + math.pi / 2.0
    s = np.linspace(0.0, (corner + 4.0) * (1.0 + _END_MARGIN), samples)
    angle = math.pi + np.clip(s - 4.0, 0.0, math.pi / 2.0)
    x = np.where(s < 4.0, -1.0, np.where(s < corner, np.cos(angle), s - corner))
    y = np.where(s < 4.0, 4.0 - s, np.where(s < corner, np.sin(angle), -1.0))
    return (r * np.column_stack([x, y])) @ _rotation_matrix(math.radians(10.0)).T


def _curve_m(length: float, samples: int) -> np.ndarray:
    r = length / 16.2052
    return r * _graph(5.0 * math.pi, lambda x: 0.6 * np.sin(0.6 * x), samples)


def _curve_qsw(length: float, samples: int) -> np.ndarray:
    r = length / 1.0704
    return _graph(math.pi * r / 3.0, lambda x: 0.2 * r * np.sin(1.5 * x / r), samples)


def _curve_hsw(length: float, samples: int) -> np.ndarray:
    r = length / 1.0704
    return _graph(math.pi * r / 3.0, lambda x: 0.1 * r * np.sin(3.0 * x / r), samples)


_CURVES: dict[str, Callable[[float, int], np.ndarray]] = {
    "I": _curve_i,
    "U": _curve_u,
    "S": _curve_s,
    "L": _curve_l,
    "M": _curve_m,
    "QSW": _curve_qsw,
    "HSW": _curve_hsw,
}


def _check_family(family) -> str:
    """`family` if it is one of FAMILIES, else ShapeError listing the valid names."""
    if family not in _CURVES:
        raise ShapeError(
            f"unknown shape family {family!r}; valid families are {', '.join(FAMILIES)}"
        )
    return family


def family_curve(family: str, length: float, samples: int = 4000) -> np.ndarray:
    """Dense curve of a shape family for a DLO of length L, before placement.

    The families (docs/method.md, Shapes, from the authors' MATLAB prototype), with
    `L = length` and `r` a scale ratio:

    - ``I``: `y = 0`, x in [0, L]. (The prototype's x in [0, 1] only serves L <= 1 m.)
    - ``U``: `r = L/0.7054 + 0.05`, x in [0, pi r/7], `y = -0.256 r sin(7x/r)`.
    - ``S``: `r = L/1.2347 + 0.05`, x in [0, pi r/3], `y = -0.15 r sin(6x/r)`, then rotated
      +60 deg about the origin.
    - ``L``: `r = L/(9.5708 - 0.5)`; the vertical line x = -1 from y = 4 down to 0, the quarter
      circle of radius 1 about the origin from angle pi to 3 pi/2 (from (-1, 0) to (0, -1)), the
      horizontal line y = -1 from x = 0 to 4; all scaled by r, then rotated +10 deg about the
      origin.
    - ``M``: `r = L/16.2052`, x in [0, 5 pi], `y = 0.6 sin(0.6 x)`, x and y both scaled by r.
    - ``QSW``: `r = L/1.0704`, x in [0, pi r/3], `y = 0.2 r sin(1.5x/r)`.
    - ``HSW``: `r = L/1.0704`, x in [0, pi r/3], `y = 0.1 r sin(3x/r)`.

    End margin (a deviation from the formulas above): every curve is continued past its nominal
    end, with the same formula, by 5% of its nominal parameter range (x up to 1.05 times the
    nominal end; for L, the horizontal leg grows from 4 to about 4.48; for I, x in [0, 1.05 L]).
    Why: the prototype's constants 16.2052 (M) and 1.0704 (QSW, HSW) are the nominal curve's
    arc length per unit r, so the nominal curve is exactly L long, and since a chord is shorter
    than the arc it spans, the N-th point at chord l_s never fits on it. The sampled shape only
    uses as much of the tail as its chords need (for N >= 5: at most 1.2% of the x range for M,
    0.1% for QSW and HSW, none for the other families at L <= 1 m), so the look is unchanged; the
    margin only decides whether the last point fits at all.

    Args:
        family: One of FAMILIES.
        length: L, the DLO's length in m (> 0).
        samples: Number of curve points (>= 2). The default 4000 keeps the polyline within
            ~1e-7 L of the true curve.

    Returns:
        A `(samples, 2)` array in m. U, S, M, QSW, HSW and I start at the origin; L starts at
        r (-1, 4) rotated by 10 deg.

    Raises:
        ShapeError: unknown family, non-positive length or fewer than 2 samples.
    """
    curve = _CURVES[_check_family(family)]
    return curve(_check_number(length, "length", "> 0"), _check_count(samples, "samples", 2))


def circle_crossing(start: np.ndarray, end: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """The fraction t in [0, 1] along start -> end where the segment leaves the circle of
    `radius` about `centre`, for `start` inside (or on) it and `end` outside (or on) it.

    Solves |start + t (end - start) - centre| = radius with the numerically stable form of the
    quadratic's root.
    """
    direction = end - start
    offset = start - centre
    a = direction @ direction
    b = direction @ offset
    c = offset @ offset - radius**2
    root = math.sqrt(max(b * b - a * c, 0.0))
    t = -c / (b + root) if b >= 0.0 else (root - b) / a
    return min(max(t, 0.0), 1.0)


def sample_at_chord(curve: np.ndarray, segment_length: float, num_points: int) -> np.ndarray:
    """Sample N points along a polyline, each at chord distance l_s from the previous one.

    Starts at `curve[0]`, walks along the polyline and takes the next point where the
    straight-line distance to the last taken point first reaches `segment_length`. That point is
    the intersection of the circle of radius l_s about the last point with the polyline segment
    where the distance crosses l_s, so every chord equals l_s to ~1e-12 (relative), however
    coarse the polyline.

    Args:
        curve: `(M, 2)` polyline in m, M >= 2, finite.
        segment_length: l_s in m (> 0).
        num_points: N (>= 2).

    Returns:
        `(N, 2)` array of points in m, the first equal to `curve[0]`.

    Raises:
        ShapeError: bad arguments, or fewer than N points fit on the curve (the message gives
            the curve's arc length).
    """
    curve = _as_points(curve, "curve")
    if curve.shape[0] < 2:
        raise ShapeError(f"curve must have at least 2 points, got {curve.shape[0]}")
    if not np.all(np.isfinite(curve)):
        raise ShapeError("curve has non-finite values")
    segment_length = _check_number(segment_length, "segment_length", "> 0")
    num_points = _check_count(num_points, "num_points", 2)

    points = np.empty((num_points, 2))
    points[0] = curve[0]
    last = curve[0]
    segment = 0  # `last` lies on the polyline segment curve[segment] -> curve[segment + 1].
    for k in range(1, num_points):
        distances = np.linalg.norm(curve[segment + 1 :] - last, axis=1)
        reached = np.flatnonzero(distances >= segment_length * (1.0 - _CHORD_RTOL))
        if reached.size == 0:
            arc = float(np.linalg.norm(np.diff(curve, axis=0), axis=1).sum())
            raise ShapeError(
                f"only {k} of {num_points} points at chord {segment_length * 1e3:.3f} mm fit on "
                f"a curve of arc length {arc:.4f} m (the curve is too short)"
            )
        end = segment + 1 + reached[0]
        # The distance to `last` is < l_s at `start` and >= l_s at curve[end].
        start = last if reached[0] == 0 else curve[end - 1]
        last = start + circle_crossing(start, curve[end], last, segment_length) * (
            curve[end] - start
        )
        points[k] = last
        segment = end - 1
    return points


def family_shape(
    family: str,
    length: float,
    num_points: int,
    *,
    translation=(0.0, 0.0),
    rotation: float = 0.0,
    mirror: bool = False,
) -> np.ndarray:
    """A family's shape for a DLO of length L, with N points at l_s = L / (N - 1).

    Placement order: sample `family_curve` at chord l_s; translate so that the first point is at
    the origin; if `mirror`, mirror it across its chord (the line through its first and last
    points: the concavity flips, both ends stay); rotate by `rotation` counter-clockwise about
    the first point; translate the first point to `translation`.

    Args:
        family: One of FAMILIES.
        length: L in m (> 0).
        num_points: N (>= 2). Every family fits for N >= 5 and 0.35 <= L <= 1 m; with fewer
            points a curved family may not (a DLO of one segment cannot be U-shaped).
        translation: Where the first point goes, (x, y) in m.
        rotation: Rotation about the first point in rad, counter-clockwise.
        mirror: Mirror across the chord before rotating (the opposite-concavity shape).

    Returns:
        `(N, 2)` array of points in m.

    Raises:
        ShapeError: unknown family (lists the valid names), bad arguments, or the family's curve
            holds fewer than N points.
    """
    family = _check_family(family)
    length = _check_number(length, "length", "> 0")
    num_points = _check_count(num_points, "num_points", 2)
    translation = _as_vector(translation, "translation")
    rotation = _check_number(rotation, "rotation")
    try:
        points = sample_at_chord(
            family_curve(family, length), length / (num_points - 1), num_points
        )
    except ShapeError as error:
        raise ShapeError(
            f"shape family {family!r} with length {length} m and {num_points} points: {error}"
        ) from None
    points = points - points[0]
    if mirror:
        points = mirror_across_chord(points)
    return points @ _rotation_matrix(rotation).T + translation


def translate(points, offset) -> np.ndarray:
    """`points` `(M, 2)` shifted by `offset` (x, y) in m."""
    return _as_points(points) + _as_vector(offset, "offset")


def rotate(points, angle: float, about=(0.0, 0.0)) -> np.ndarray:
    """`points` `(M, 2)` rotated by `angle` rad counter-clockwise about the point `about`."""
    centre = _as_vector(about, "about")
    rotation = _rotation_matrix(_check_number(angle, "angle"))
    return (_as_points(points) - centre) @ rotation.T + centre


def mirror(points, axis: str = "x", about=(0.0, 0.0)) -> np.ndarray:
    """`points` `(M, 2)` mirrored about a line through `about`.

    Args:
        points: `(M, 2)` points in m.
        axis: "x" mirrors about the line parallel to the x axis (y -> 2 about_y - y); "y" about
            the line parallel to the y axis (x -> 2 about_x - x).
        about: A point on the mirror line, in m.

    Raises:
        ShapeError: axis is neither "x" nor "y", or bad points.
    """
    if axis not in ("x", "y"):
        raise ShapeError(f'mirror axis must be "x" or "y", got {axis!r}')
    centre = _as_vector(about, "about")
    mirrored = _as_points(points).copy()
    column = 1 if axis == "x" else 0
    mirrored[:, column] = 2.0 * centre[column] - mirrored[:, column]
    return mirrored


def mirror_across_chord(points) -> np.ndarray:
    """Mirror a shape across the line through its first and last points, in m.

    The shape's concavity flips and both ends stay where they are.

    Raises:
        ShapeError: the first and last points coincide (no chord).
    """
    points = _as_points(points)
    chord = points[-1] - points[0]
    norm = float(np.hypot(*chord))
    if norm == 0.0:
        raise ShapeError("mirror: the shape's ends coincide, so it has no chord to mirror across")
    direction = chord / norm
    relative = points - points[0]
    along = relative @ direction
    return points[0] + 2.0 * along[:, None] * direction - relative


def reverse(points) -> np.ndarray:
    """The same shape `(M, 2)` with its points ordered from the other end."""
    return _as_points(points)[::-1].copy()


def resample_by_arc_length(curve, num_points: int) -> np.ndarray:
    """N points at equal fractions of a polyline's arc length, the ends included: the feature
    points a model with N points sees on a cable simulated (or measured) with more or fewer.

    Args:
        curve: `(M, 2)` polyline in m, M >= 2, finite.
        num_points: N (>= 2).

    Returns:
        `(N, 2)` points in m, the first `curve[0]` and the last `curve[-1]`.
    """
    curve = _as_points(curve, "curve")
    if curve.shape[0] < 2 or not np.all(np.isfinite(curve)):
        raise ShapeError(f"curve must be a finite polyline of >= 2 points, got {curve.shape}")
    num_points = _check_count(num_points, "num_points", 2)
    arc = np.concatenate([[0.0], np.cumsum(segment_lengths(curve))])
    fractions = np.linspace(0.0, arc[-1], num_points)
    return np.column_stack([np.interp(fractions, arc, curve[:, i]) for i in range(2)])


def segment_lengths(points) -> np.ndarray:
    """The `(M - 1,)` lengths in m of the segments between consecutive points."""
    return np.linalg.norm(np.diff(_as_points(points), axis=0), axis=1)


def validate_points(
    points,
    num_points: int,
    segment_length: float,
    *,
    rel_tol: float = 0.02,
    name: str = "points",
) -> np.ndarray:
    """Check an explicit point list and project it to exact segment length l_s.

    Checks, in this order: a list of [x, y] pairs, N of them, all finite, no two consecutive
    points equal, every segment within `rel_tol` of l_s. Then keeps point 1 and each segment's
    direction and rescales every segment to exactly l_s, so that algorithms that assume exact
    l_s hold. Points and segments are numbered from 1 in messages (segment k joins points k and
    k + 1).

    Args:
        points: The point list, e.g. `[[x1, y1], [x2, y2], ...]`, in m.
        num_points: N, the expected number of points (>= 2).
        segment_length: l_s in m (> 0).
        rel_tol: Largest allowed relative deviation |segment - l_s| / l_s (>= 0).
        name: What to call the list in error messages, e.g. "scenario.desired_shape.points".

    Returns:
        A float `(N, 2)` array with every segment exactly l_s long.

    Raises:
        ShapeError: the message names `name` and says what is wrong.
    """
    num_points = _check_count(num_points, "num_points", 2)
    segment_length = _check_number(segment_length, "segment_length", "> 0")
    rel_tol = _check_number(rel_tol, "rel_tol", ">= 0")

    array = _as_points(points, name)
    if array.shape[0] != num_points:
        raise ShapeError(f"{name}: expected {num_points} points, got {array.shape[0]}")
    bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
    if bad.size:
        raise ShapeError(
            f"{name}: point {bad[0] + 1} has non-finite values {array[bad[0]].tolist()}"
        )
    steps = np.diff(array, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    duplicate = np.flatnonzero(lengths == 0.0)
    if duplicate.size:
        k = duplicate[0] + 1
        raise ShapeError(f"{name}: points {k} and {k + 1} are the same point {array[k].tolist()}")
    deviation = np.abs(lengths - segment_length) / segment_length
    off = np.flatnonzero(deviation > rel_tol)
    if off.size:
        k = off[0]
        others = f" (and {off.size - 1} more segments)" if off.size > 1 else ""
        raise ShapeError(
            f"{name}: segment {k + 1} (points {k + 1}-{k + 2}) is {lengths[k] * 1e3:.3f} mm "
            f"long, but l_s is {segment_length * 1e3:.3f} mm: off by {deviation[k]:.1%}, more "
            f"than rel_tol {rel_tol:.1%}{others}"
        )
    projected = np.empty_like(array)
    projected[0] = array[0]
    projected[1:] = array[0] + np.cumsum(steps * (segment_length / lengths)[:, None], axis=0)
    return projected


def is_self_intersecting(points) -> bool:
    """Whether any two non-adjacent segments of the polyline `(M, 2)` cross or touch."""
    array = _as_points(points)
    if array.shape[0] < 4:
        return False
    starts, ends = array[:-1], array[1:]
    i, j = np.triu_indices(len(starts), k=2)
    a, b, c, d = starts[i], ends[i], starts[j], ends[j]
    extent = float(np.ptp(array, axis=0).max())
    tolerance = 1e-12 * extent**2  # Orientations below this count as collinear.

    def orientation(p, q, s):
        """Sign (-1, 0, 1) of the turn p -> q -> s."""
        cross = (q[:, 0] - p[:, 0]) * (s[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (
            s[:, 0] - p[:, 0]
        )
        return np.where(np.abs(cross) <= tolerance, 0, np.sign(cross))

    def within(p, q, s):
        """Whether s lies in the bounding box of segment p-q (for collinear s)."""
        slack = 1e-12 * extent
        low, high = np.minimum(p, q) - slack, np.maximum(p, q) + slack
        return np.all((s >= low) & (s <= high), axis=1)

    o1, o2 = orientation(a, b, c), orientation(a, b, d)
    o3, o4 = orientation(c, d, a), orientation(c, d, b)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    touching = (
        ((o1 == 0) & within(a, b, c))
        | ((o2 == 0) & within(a, b, d))
        | ((o3 == 0) & within(c, d, a))
        | ((o4 == 0) & within(c, d, b))
    )
    return bool(np.any(crossing | touching))
