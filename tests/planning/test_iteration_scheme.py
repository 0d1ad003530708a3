import dataclasses
import math

import numpy as np
import pytest

from dlo_drake.planning.iteration_scheme import (
    SETTLE_WINDOW,
    Progress,
    SchemeSettings,
    advance,
    count_iteration,
    improves,
    is_done,
    is_settled,
    track_error,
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


SETTLE = dataclasses.replace(SETTINGS, stop="settle")


def test_improvement_needs_the_margin():
    """An improvement lowers the best by 1 % of it, or by 0.01 mm near zero; any error improves
    on no best yet."""
    assert improves(0.5, math.inf)
    assert improves(0.00989, 0.01) and not improves(0.00991, 0.01)
    assert improves(0.0000489, 0.00006) and not improves(0.0000511, 0.00006)


def test_error_is_tracked_on_the_final_target_only():
    """On an intermediary target nothing is recorded; on the final one the best e_mean and the
    iterations since it."""
    assert track_error(Progress(1, 3, 3), SHAPES, SHAPES[2] + 0.1) == Progress(1, 3, 3)
    first = track_error(Progress(2, 0, 3), SHAPES, SHAPES[2] + 0.004)
    assert first.best_error == pytest.approx(0.004 * math.sqrt(2))
    assert first.iterations_since_best == 0
    worse = track_error(first, SHAPES, SHAPES[2] + 0.005)
    assert worse.best_error == first.best_error and worse.iterations_since_best == 1
    better = track_error(worse, SHAPES, SHAPES[2] + 0.002)
    assert better.best_error < first.best_error and better.iterations_since_best == 0


def test_settle_goes_on_below_the_threshold_while_improving():
    """With stop: settle a run below the threshold is not done while its error improves."""
    progress = Progress(2, 0, 10)
    for offset in (0.004, 0.003, 0.002, 0.001):  # 5.7 mm down to 1.4 mm: below 7 mm
        assert not is_done(progress, SHAPES, SHAPES[2] + offset, SETTLE)
        assert is_done(progress, SHAPES, SHAPES[2] + offset, SETTINGS)
        progress = count_iteration(track_error(progress, SHAPES, SHAPES[2] + offset))


def test_settle_stops_after_the_window_without_improvement_below_the_threshold():
    """Below the threshold, SETTLE_WINDOW iterations without improvement end a settle run."""
    progress = track_error(Progress(2, 0, 10), SHAPES, SHAPES[2] + 0.002)  # 2.8 mm
    for _ in range(SETTLE_WINDOW - 1):
        assert not is_done(progress, SHAPES, SHAPES[2] + 0.002, SETTLE)
        progress = count_iteration(track_error(progress, SHAPES, SHAPES[2] + 0.002))
    assert is_done(progress, SHAPES, SHAPES[2] + 0.002, SETTLE)
    assert not is_settled(progress)  # the window counts the current points too


def test_settle_goes_on_above_the_threshold_until_the_budget():
    """Above the threshold a settle run is not done however long its error has not improved,
    even after it was below the threshold once; at the budget it is."""
    progress = track_error(Progress(2, 0, 10), SHAPES, SHAPES[2] + 0.001)  # 1.4 mm, the best
    for _ in range(3 * SETTLE_WINDOW):
        assert not is_done(progress, SHAPES, SHAPES[2] + 0.02, SETTLE)  # 28 mm
        progress = count_iteration(track_error(progress, SHAPES, SHAPES[2] + 0.02))
    assert is_settled(progress)
    assert is_done(dataclasses.replace(progress, total_iterations=60), SHAPES, SHAPES[2], SETTLE)


def test_settle_respects_the_budget_and_the_intermediary_targets():
    """A settle run ends at the budget and is never done on an intermediary target."""
    stuck = Progress(1, 0, 10, best_error=0.001, iterations_since_best=50)
    assert not is_done(stuck, SHAPES, SHAPES[2], SETTLE)
    assert is_done(Progress(2, 0, 60), SHAPES, SHAPES[2] + 0.5, SETTLE)


def test_unknown_stop_rule_is_rejected():
    """SchemeSettings names the stop rules it accepts."""
    with pytest.raises(ValueError, match="threshold, settle"):
        dataclasses.replace(SETTINGS, stop="patience")
