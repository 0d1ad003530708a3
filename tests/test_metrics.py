import numpy as np

from dlo_drake.metrics import (
    iteration_metrics,
    mean_error,
    point_errors,
    simulation_threshold,
    std_error,
)


def test_golden_errors():
    """e_n, e_mean and the sample e_std of a 3-4-5 example."""
    desired = np.zeros((3, 2))
    points = np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(point_errors(points, desired), [5.0, 1.0, 0.0])
    assert mean_error(points, desired) == 2.0
    np.testing.assert_allclose(std_error(points, desired), np.sqrt((9 + 1 + 4) / 2))


def test_threshold_is_one_percent_of_length():
    """The simulation threshold is 0.01 L."""
    assert np.isclose(simulation_threshold(0.7), 0.007, rtol=1e-15)


def test_iteration_metrics_fields():
    """iteration_metrics reports the tick's errors and the planner's and solver's status."""
    desired = np.zeros((3, 2))
    points = np.array([[3.0, 4.0], [0.0, 1.0], [0.0, 0.0]])
    metrics = iteration_metrics(2.0, points, points, desired, [4, 9, 17], [1e-4, 1.0, 2, 3, 0.25])
    assert metrics == {
        "time_s": 2.0,
        "iteration": 17,
        "kappa": 4,
        "K": 9,
        "e_mean_m": 2.0,
        "e_std_m": std_error(points, desired),
        "e_target_m": 0.0,
        "ocp_solve_time_s": 1e-4,
        "solver_success": True,
        "failed_solves": 2,
        "held_ticks": 3,
        "shape_age_s": 0.25,
    }
