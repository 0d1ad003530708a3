"""How the controller works through the planned shapes (REFERENCE.md section 3).

Targets kappa = 1..K are taken in order. On an intermediary target the scheme advances when the
mean point distance to it is below `intermediary_tolerance` (m) or after
`iterations_per_intermediary` iterations on it. On the final target it iterates until
`e_mean < threshold` or the total reaches `iteration_budget`, 20 K of the ISG plan in the paper
(every method gets the same budget, so `none`, with K = 1, is not cut off early).
"""

import dataclasses

import numpy as np

from dlo_drake.metrics import mean_error


@dataclasses.dataclass(frozen=True)
class SchemeSettings:
    """Args:
    intermediary_tolerance: mean distance to an intermediary target to advance, m.
    iterations_per_intermediary: iterations after which an intermediary target is left.
    threshold: convergence threshold on e_mean w.r.t. the desired shape, m.
    iteration_budget: the total number of control iterations allowed.
    """

    intermediary_tolerance: float
    iterations_per_intermediary: int
    threshold: float
    iteration_budget: int


@dataclasses.dataclass(frozen=True)
class Progress:
    """Where a run is: target index `kappa` (0-based into the shapes), iterations spent on that
    target, and iterations in all."""

    kappa: int = 0
    iterations_on_target: int = 0
    total_iterations: int = 0


def advance(
    progress: Progress, shapes: np.ndarray, points: np.ndarray, settings: SchemeSettings
) -> Progress:
    """The progress with the target the next iteration works on, given the current points."""
    is_intermediary = progress.kappa < len(shapes) - 1
    if is_intermediary and (
        progress.iterations_on_target >= settings.iterations_per_intermediary
        or mean_error(points, shapes[progress.kappa]) < settings.intermediary_tolerance
    ):
        return dataclasses.replace(progress, kappa=progress.kappa + 1, iterations_on_target=0)
    return progress


def is_converged(points: np.ndarray, desired: np.ndarray, settings: SchemeSettings) -> bool:
    """e_mean < threshold w.r.t. the desired shape."""
    return mean_error(points, desired) < settings.threshold


def is_done(
    progress: Progress, shapes: np.ndarray, points: np.ndarray, settings: SchemeSettings
) -> bool:
    """Done: on the final target and converged, or out of iterations."""
    on_final = progress.kappa == len(shapes) - 1
    return progress.total_iterations >= settings.iteration_budget or (
        on_final and is_converged(points, shapes[-1], settings)
    )


def count_iteration(progress: Progress) -> Progress:
    """The progress after one more control iteration on its target."""
    return dataclasses.replace(
        progress,
        iterations_on_target=progress.iterations_on_target + 1,
        total_iterations=progress.total_iterations + 1,
    )
