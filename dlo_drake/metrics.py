"""Shape error metrics (docs/method.md, Metrics; paper eq. 18-21).

`e_n = ||s_n - c_n||` in m for each point; `e_mean` its mean; `e_std` its sample standard
deviation (the paper's eq. 21 lost its square). A run converges when `e_mean < threshold`,
`0.01 L` in simulation and 10 mm on hardware.
"""

import numpy as np

from dlo_drake.status import PlanStatus, SolverStatus, is_set


def point_errors(points: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """e_n = ||desired_n - points_n||, shape (N,), in m."""
    difference = np.asarray(desired) - np.asarray(points)
    return np.sqrt(np.einsum("ij,ij->i", difference, difference))


def mean_error(points: np.ndarray, desired: np.ndarray) -> float:
    """e_mean in m."""
    return float(np.mean(point_errors(points, desired)))


def std_error(points: np.ndarray, desired: np.ndarray) -> float:
    """e_std, the sample standard deviation (N - 1 in the denominator) of e_n, in m."""
    return float(np.std(point_errors(points, desired), ddof=1))


def simulation_threshold(length: float) -> float:
    """The paper's simulation convergence threshold 0.01 L, in m."""
    return 0.01 * length


def iteration_metrics(
    time: float,
    points: np.ndarray,
    target: np.ndarray,
    desired: np.ndarray,
    plan_status: np.ndarray,
    solver_status: np.ndarray,
) -> dict:
    """The metrics of one control tick, as logged and plotted (SI units).

    Args:
        time: simulation time of the tick, s.
        points, target, desired: (N, 2) shapes in m.
        plan_status: the planner's `PlanStatus` vector (dlo_drake.status).
        solver_status: the controller's `SolverStatus` vector.
    """
    plan, solver = PlanStatus(plan_status), SolverStatus(solver_status)
    errors = point_errors(points, desired)
    e_mean = errors.sum() / len(errors)
    return {
        "time_s": float(time),
        "iteration": int(plan.iterations),
        "kappa": int(plan.kappa),
        "K": int(plan.num_shapes),
        "e_mean_m": float(e_mean),
        "e_std_m": float(np.sqrt(np.sum((errors - e_mean) ** 2) / (len(errors) - 1))),
        "e_target_m": float(point_errors(points, target).sum() / len(errors)),
        "ocp_solve_time_s": float(solver.solve_time_s),
        "solver_success": is_set([solver.success]),
        "failed_solves": int(solver.failed_solves),
        "held_ticks": int(solver.held_ticks),
        "shape_age_s": float(solver.shape_age_s),
    }
