"""The VFP's points along its centreline: N points at one chord (the sliding circle, `walk`),
the chord that puts point N at the path's far end when the spacing is free (`fit_spacing`)."""

import bisect
import math

import numpy as np
from scipy.optimize import brentq

from dlo_drake.perception.vfp_sampling import arc_length
from dlo_drake.shapes import circle_crossing


def walk(path: np.ndarray, radius: float, num_points: int) -> np.ndarray:
    """Slide the circle of `radius` along `path`: up to N points, each at chord `radius`.

    From the current point, the next is the first crossing of the circle by the polyline
    ahead (`_Walker`).
    """
    return np.array(_Walker(path).points(radius, num_points))


def fit_spacing(path: np.ndarray, num_points: int, path_length: float) -> float:
    """The chord for which point N lands at the path's far end.

    Solves |end - p_{N-1}(r)| = r for r (Brent's method; p_{N-1}(r) is the (N-1)-th point at
    chord r); r is at most path_length / (N - 1), since chords are no longer than arcs. Each
    radius is walked once (`_Walker`; the residuals of the bracket's ends are kept for Brent's
    method, which asks for them again).
    """
    end = path[-1]
    walker = _Walker(path)
    residuals: dict[float, float] = {}

    def residual(radius: float) -> float:
        if radius not in residuals:
            points = walker.points(radius, num_points - 1)
            if len(points) < num_points - 1:
                residuals[radius] = -radius
            else:
                residuals[radius] = float(np.hypot(*(end - points[-1]))) - radius
        return residuals[radius]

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
    # The root may sit a rounding error beyond the end: step back until all N points fit.
    for shrink in (0.0, 1e-9, 1e-6, 1e-4):
        candidate = radius * (1.0 - shrink)
        if len(walker.points(candidate, num_points)) == num_points:
            return candidate
    return radius


class _Walker:
    """Slides circles along one `(M, 2)` path, for as many radii as asked: `walk`'s points.

    The float64 path's coordinates and arc lengths are read once (memoryviews: each element a
    Python float, no copy), and each radius's
    walk is kept, so `fit_spacing`'s search walks each radius once and the N-th point at the
    root continues its (N-1)-point walk. From the current point the next is the first path
    vertex ahead at a distance >= the radius (then the crossing on the segment before it).
    Vertices the arc length proves inside the circle are skipped (a chord is no longer than
    its arc: a vertex under `radius - margin` of arc from the current point, or from a vertex
    inside at distance d under `radius - d - margin` of arc, is inside) by bisection; the
    margin, 1e-6 px plus the arc lengths' rounding bound, is far above every rounding error,
    so the vertices tested are the first outside ones that testing every vertex finds. The
    same float operations as numpy's in `circle_crossing` and the distance test (u*u + v*v,
    each product and sum rounded once), so the points are the same to the bit.
    """

    def __init__(self, path: np.ndarray):
        self._u, self._v = (memoryview(np.ascontiguousarray(path[:, k])) for k in (0, 1))
        self._arc = memoryview(arc_length(path))
        # Cumulative sums: each arc length within count * 1.1e-16 * length of its exact value.
        self._margin = 1e-6 + 1e-15 * len(self._arc) * self._arc[-1]
        self._walks: dict[float, tuple[list, int, bool]] = {}

    def points(self, radius: float, num_points: int) -> list[tuple[float, float]]:
        """Up to N (u, v) points of `radius` chords (fewer where the path ends)."""
        points, segment, ended = self._walks.get(radius, ([(self._u[0], self._v[0])], 0, False))
        u, v, arc = self._u, self._v, self._arc
        count = len(u)
        radius_squared = radius * radius
        reach = radius - self._margin
        while len(points) < num_points and not ended:
            # The last point lies on the segment u[segment] -> u[segment + 1].
            last_u, last_v = points[-1]
            end = bisect.bisect_left(arc, arc[segment] + reach, segment + 1)
            while end < count:
                du, dv = u[end] - last_u, v[end] - last_v
                squared = du * du + dv * dv
                if squared >= radius_squared:
                    break
                end = bisect.bisect_left(arc, arc[end] + reach - math.sqrt(squared), end + 1)
            if end >= count:
                ended = True
                break
            start_u, start_v = (last_u, last_v) if end == segment + 1 else (u[end - 1], v[end - 1])
            t = _circle_crossing(start_u, start_v, u[end], v[end], last_u, last_v, radius)
            points.append((start_u + t * (u[end] - start_u), start_v + t * (v[end] - start_v)))
            segment = end - 1
        self._walks[radius] = (points, segment, ended)
        return points[:num_points]


def _circle_crossing(start_u, start_v, end_u, end_v, centre_u, centre_v, radius) -> float:
    """`dlo_drake.shapes.circle_crossing` on (u, v) floats, its operations in its order."""
    direction_u, direction_v = end_u - start_u, end_v - start_v
    offset_u, offset_v = start_u - centre_u, start_v - centre_v
    a = direction_u * direction_u + direction_v * direction_v
    b = direction_u * offset_u + direction_v * offset_v
    c = (offset_u * offset_u + offset_v * offset_v) - radius**2
    root = math.sqrt(max(b * b - a * c, 0.0))
    if b >= 0.0 and b + root == 0.0:  # Start on the circle: numpy's 0 / 0 (or -c / 0).
        return circle_crossing(
            np.array([start_u, start_v]), np.array([end_u, end_v]),
            np.array([centre_u, centre_v]), radius,
        )  # fmt: skip
    t = -c / (b + root) if b >= 0.0 else (root - b) / a
    return min(max(t, 0.0), 1.0)
