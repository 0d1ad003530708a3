"""How the controller works through the planned shapes (docs/method.md, "Iteration scheme").

Targets kappa = 1..K are taken in order. On an intermediary target the scheme advances when the
mean point distance to it is below `intermediary_tolerance` (m) or after
`iterations_per_intermediary` iterations on it. On the final target it iterates until the
stop rule ends the run or the total reaches `iteration_budget`, 20 K of the ISG plan in the
paper (every method gets the same budget, so `none`, with K = 1, is not cut off early).

Stop rules (`SchemeSettings.stop`, docs/method.md "Stop rules"):

- "threshold" (the paper's, the default): stop at the first iteration on the final target with
  `e_mean < threshold`.
- "settle": go on below the threshold while e_mean keeps improving; stop once e_mean is below
  the threshold and `SETTLE_WINDOW` iterations on the final target have passed without e_mean
  falling below the best so far by at least `SETTLE_RELATIVE_IMPROVEMENT` of it (or
  `SETTLE_ABSOLUTE_IMPROVEMENT`, whichever is larger). Above the threshold it goes on, as
  "threshold" does, until the budget: a run ends converged or at the budget, never earlier.
"""

import dataclasses
import math

import numpy as np

from dlo_drake.metrics import mean_error

STOP_RULES = ("threshold", "settle")
# The settle rule: iterations on the final target without an improvement that end the run...
SETTLE_WINDOW = 10
# ...where an improvement lowers the best e_mean so far by this fraction of it...
SETTLE_RELATIVE_IMPROVEMENT = 0.01
# ...or by this much (m), whichever is larger (so that errors near zero settle too).
SETTLE_ABSOLUTE_IMPROVEMENT = 1.0e-5


@dataclasses.dataclass(frozen=True)
class SchemeSettings:
    """Args:
    intermediary_tolerance: mean distance to an intermediary target to advance, m.
    iterations_per_intermediary: iterations after which an intermediary target is left.
    threshold: convergence threshold on e_mean w.r.t. the desired shape, m.
    iteration_budget: the total number of control iterations allowed.
    stop: the stop rule on the final target, "threshold" or "settle" (see the module).
    """

    intermediary_tolerance: float
    iterations_per_intermediary: int
    threshold: float
    iteration_budget: int
    stop: str = "threshold"

    def __post_init__(self):
        if self.stop not in STOP_RULES:
            raise ValueError(f"stop must be one of {', '.join(STOP_RULES)}, got {self.stop!r}")


@dataclasses.dataclass(frozen=True)
class Progress:
    """Where a run is: target index `kappa` (0-based into the shapes), iterations spent on that
    target, iterations in all, and for the settle rule the best e_mean on the final target so
    far (m) and the iterations since it last improved."""

    kappa: int = 0
    iterations_on_target: int = 0
    total_iterations: int = 0
    best_error: float = math.inf
    iterations_since_best: int = 0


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


def improves(error: float, best: float) -> bool:
    """Whether e_mean `error` (m) improves on `best` by the settle rule's margin."""
    if math.isinf(best):
        return True
    margin = max(SETTLE_RELATIVE_IMPROVEMENT * best, SETTLE_ABSOLUTE_IMPROVEMENT)
    return error < best - margin


def track_error(progress: Progress, shapes: np.ndarray, points: np.ndarray) -> Progress:
    """The progress with the current e_mean to the desired shape recorded (the settle rule's
    best and the iterations since it), on the final target only."""
    if progress.kappa != len(shapes) - 1:
        return progress
    error = mean_error(points, shapes[-1])
    if improves(error, progress.best_error):
        return dataclasses.replace(progress, best_error=error, iterations_since_best=0)
    return dataclasses.replace(progress, iterations_since_best=progress.iterations_since_best + 1)


def is_settled(progress: Progress) -> bool:
    """The settle rule: `SETTLE_WINDOW` iterations since e_mean last improved."""
    return progress.iterations_since_best >= SETTLE_WINDOW


def is_done(
    progress: Progress, shapes: np.ndarray, points: np.ndarray, settings: SchemeSettings
) -> bool:
    """Done: out of iterations, or on the final target and stopped by the stop rule
    ("threshold": converged; "settle": converged and e_mean no longer improving, counting the
    current points)."""
    if progress.total_iterations >= settings.iteration_budget:
        return True
    if progress.kappa != len(shapes) - 1:
        return False
    converged = is_converged(points, shapes[-1], settings)
    if settings.stop == "settle":
        return converged and is_settled(track_error(progress, shapes, points))
    return converged


def count_iteration(progress: Progress) -> Progress:
    """The progress after one more control iteration on its target."""
    return dataclasses.replace(
        progress,
        iterations_on_target=progress.iterations_on_target + 1,
        total_iterations=progress.total_iterations + 1,
    )
