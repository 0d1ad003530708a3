"""Intermediary Shapes Generation (ISG) and its baselines (docs/method.md, Planning).

ISG plans a sequence of K shapes from the initial shape `c0` to the desired shape `s`: the point
that moves most (sigma) travels on a straight line in steps of `lambda` (m), and every other
point is placed by rotating each segment heading linearly from its initial to its desired value,
walking out from sigma to both ends. Each intermediary shape therefore keeps every segment at
exactly `l_s`, so the DLO is never asked to compress or stretch.

Baselines: `linear` moves every point on its own straight line (compresses the DLO when the
concavity changes, the paper's Fig. 10) and `none` targets the desired shape directly.
"""

import math

import numpy as np

METHODS = ("isg", "linear", "none")
PIVOT_RULES = ("norm", "y")


def _wrap_to_pi(angle: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) into (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _headings_from_pivot(points: np.ndarray, sigma: int) -> np.ndarray:
    """(N,) heading of each segment walking away from point sigma; entry sigma is unused (0).

    For n > sigma the heading of c_n - c_{n-1}; for n < sigma the heading of c_n - c_{n+1}.
    """
    headings = np.zeros(len(points))
    forward = points[sigma + 1 :] - points[sigma:-1]
    backward = points[:sigma] - points[1 : sigma + 1]
    headings[sigma + 1 :] = np.arctan2(forward[:, 1], forward[:, 0])
    headings[:sigma] = np.arctan2(backward[:, 1], backward[:, 0])
    return headings


def pivot_index(initial: np.ndarray, desired: np.ndarray, pivot: str = "norm") -> int:
    """sigma, the point that moves most: by Euclidean norm ("norm") or by |dy| ("y")."""
    delta = desired - initial
    if pivot == "norm":
        return int(np.argmax(np.linalg.norm(delta, axis=1)))
    return int(np.argmax(np.abs(delta[:, 1])))


def number_of_shapes(
    initial: np.ndarray, desired: np.ndarray, step: float, pivot: str = "norm"
) -> int:
    """K = floor(||s_sigma - c0_sigma|| / lambda) + 1, the number of shapes (the last is s)."""
    sigma = pivot_index(initial, desired, pivot)
    return math.floor(float(np.linalg.norm(desired[sigma] - initial[sigma])) / step) + 1


def generate_intermediary_shapes(
    initial: np.ndarray,
    desired: np.ndarray,
    step: float,
    method: str = "isg",
    pivot: str = "norm",
) -> np.ndarray:
    """Plan the target shapes from `initial` to `desired`.

    Args:
        initial: c0, (N, 2) in m.
        desired: s, (N, 2) in m, with the same segment length as `initial`.
        step: lambda, the pivot point's displacement between shapes, in m (> 0).
        method: "isg" (the paper's algorithm), "linear" (each point on its straight line,
            K shapes) or "none" (only the desired shape).
        pivot: how sigma is chosen: "norm" (largest Euclidean displacement, the default) or "y"
            (largest |y| displacement, as in the authors' prototype).

    Returns:
        (K, N, 2) shapes; the last equals `desired` exactly.
    """
    initial = np.asarray(initial, dtype=float)
    desired = np.asarray(desired, dtype=float)
    if initial.ndim != 2 or initial.shape[1] != 2 or initial.shape != desired.shape:
        raise ValueError(
            f"initial and desired must both be (N, 2) arrays, got {initial.shape} and "
            f"{desired.shape}"
        )
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"isg.step must be a finite length > 0 m, got {step!r}")
    if method not in METHODS:
        raise ValueError(f"isg.method must be one of {METHODS}, got {method!r}")
    if pivot not in PIVOT_RULES:
        raise ValueError(f"isg.pivot must be one of {PIVOT_RULES}, got {pivot!r}")

    if method == "none":
        return desired[np.newaxis].copy()
    num_shapes = number_of_shapes(initial, desired, step, pivot)
    if method == "linear":
        fractions = np.arange(1, num_shapes + 1)[:, None, None] / num_shapes
        shapes = initial + fractions * (desired - initial)
        shapes[-1] = desired
        return shapes
    return _isg(initial, desired, step, num_shapes, pivot)


def _isg(
    initial: np.ndarray, desired: np.ndarray, step: float, num_shapes: int, pivot: str
) -> np.ndarray:
    """The ISG recursion of docs/method.md, Planning, steps 1-6."""
    sigma = pivot_index(initial, desired, pivot)
    delta = desired[sigma] - initial[sigma]
    shapes = np.empty((num_shapes, *initial.shape))
    shapes[-1] = desired
    if num_shapes == 1:
        return shapes

    # The desired shape is validated to exact l_s; the measured initial one is within strain.
    segment_length = float(np.mean(np.linalg.norm(np.diff(desired, axis=0), axis=1)))
    initial_headings = _headings_from_pivot(initial, sigma)
    desired_headings = _headings_from_pivot(desired, sigma)
    heading_steps = _wrap_to_pi(desired_headings - initial_headings) / (num_shapes - 1)
    # The pivot moves on a straight line towards its desired position in steps of lambda; by
    # the definition of K it never passes it ((K - 1) lambda <= ||delta_sigma||).
    pivot_direction = delta / np.linalg.norm(delta)

    kappas = np.arange(1, num_shapes)[:, None]
    headings = initial_headings + kappas * heading_steps  # (K-1, N)
    steps = segment_length * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    steps[:, sigma] = 0.0
    pivots = initial[sigma] + kappas * step * pivot_direction  # (K-1, 2)
    # Walking out from sigma: c_n = c_{n-1} + step_n (n > sigma), c_n = c_{n+1} + step_n
    # (n < sigma).
    forward = pivots[:, None, :] + np.cumsum(steps[:, sigma + 1 :], axis=1)
    backward = pivots[:, None, :] + np.cumsum(steps[:, sigma - 1 :: -1][:, :sigma], axis=1)
    shapes[:-1, sigma] = pivots
    shapes[:-1, sigma + 1 :] = forward
    shapes[:-1, :sigma] = backward[:, ::-1]
    return shapes
