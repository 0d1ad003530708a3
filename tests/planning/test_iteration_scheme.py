import numpy as np

from dlo_drake.planning.iteration_scheme import (
    Progress,
    SchemeSettings,
    advance,
    count_iteration,
    is_done,
)

SETTINGS = SchemeSettings(
    intermediary_tolerance=0.005,
    iterations_per_intermediary=20,
    threshold=0.007,
    iteration_budget=60,
)
SHAPES = np.stack([np.full((5, 2), value) for value in (0.1, 0.2, 0.3)])


def test_advances_when_close_to_an_intermediary():
    """Within the tolerance of an intermediary target the next target is taken."""
    near = SHAPES[0] + 0.003  # 4.2 mm from every point
    assert advance(Progress(0, 3, 3), SHAPES, near, SETTINGS) == Progress(1, 0, 3)


def test_advances_after_the_iteration_cap():
    """After 20 iterations on an intermediary target the next one is taken even if far."""
    far = SHAPES[0] + 1.0
    assert advance(Progress(0, 19, 19), SHAPES, far, SETTINGS).kappa == 0
    assert advance(Progress(0, 20, 20), SHAPES, far, SETTINGS).kappa == 1


def test_stays_on_the_final_target():
    """The final target is never left."""
    final = Progress(2, 100, 100)
    assert advance(final, SHAPES, SHAPES[2], SETTINGS) == final


def test_done_when_converged_on_final_or_out_of_budget():
    """Done on the final target below threshold, or at the budget, and not before."""
    assert is_done(Progress(2, 0, 10), SHAPES, SHAPES[2] + 0.004, SETTINGS)  # 5.7 mm
    assert not is_done(Progress(2, 0, 10), SHAPES, SHAPES[2] + 0.006, SETTINGS)  # 8.5 mm
    assert not is_done(Progress(1, 0, 10), SHAPES, SHAPES[2], SETTINGS)
    assert is_done(Progress(1, 0, 60), SHAPES, SHAPES[0], SETTINGS)


def test_counting():
    """One iteration adds one on the target and one in all."""
    assert count_iteration(Progress(1, 4, 9)) == Progress(1, 5, 10)
