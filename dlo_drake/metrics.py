"""Shape error metrics (REFERENCE.md section 4, paper eq. 18-21).

`e_n = ||s_n - c_n||` in m for each point; `e_mean` its mean; `e_std` its sample standard
deviation (the paper's eq. 21 lost its square). A run converges when `e_mean < threshold`,
`0.01 L` in simulation and 10 mm on hardware.
"""

import numpy as np


def point_errors(points: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """e_n = ||desired_n - points_n||, shape (N,), in m."""
    return np.linalg.norm(np.asarray(desired) - np.asarray(points), axis=1)


def mean_error(points: np.ndarray, desired: np.ndarray) -> float:
    """e_mean in m."""
    return float(np.mean(point_errors(points, desired)))


def std_error(points: np.ndarray, desired: np.ndarray) -> float:
    """e_std, the sample standard deviation (N - 1 in the denominator) of e_n, in m."""
    return float(np.std(point_errors(points, desired), ddof=1))


def simulation_threshold(length: float) -> float:
    """The paper's simulation convergence threshold 0.01 L, in m."""
    return 0.01 * length
