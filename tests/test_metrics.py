import numpy as np

from dlo_drake.metrics import mean_error, point_errors, simulation_threshold, std_error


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
