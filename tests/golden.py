"""Small shapes with known geometry, shared by the tests (no dependency on dlo_drake.shapes)."""

import numpy as np


def arc(num_points: int, length: float, curvature: float, start=(0.0, 0.0), heading=0.0):
    """(N, 2) points at exact chord l_s on a circular arc of signed curvature (1/m)."""
    segment = length / (num_points - 1)
    if curvature == 0.0:
        turn = 0.0
    else:
        turn = 2.0 * np.arcsin(0.5 * segment * curvature)  # heading change per chord
    headings = heading + turn * (np.arange(num_points - 1) + 0.5) - 0.5 * turn
    steps = segment * np.stack([np.cos(headings), np.sin(headings)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)]) + np.asarray(start)


def segment_lengths(points):
    """(N-1,) distances between consecutive points."""
    return np.linalg.norm(np.diff(points, axis=0), axis=1)
