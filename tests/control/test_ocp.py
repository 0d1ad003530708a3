import numpy as np
import pytest
from golden import arc
from pydrake.solvers import ClarabelSolver, OsqpSolver, ScsSolver

from dlo_drake.control.jacobian import diminishing_rigidity_jacobian
from dlo_drake.control.ocp import ShapeControlProblem

N, L = 10, 0.7
LS = L / (N - 1)
BOUNDS = np.array([0.003, 0.003, 0.008] * 2)
CONFIGS = [
    ("sum_of_norms", "clarabel"),
    ("sum_of_norms", "scs"),
    ("squared", "clarabel"),
    ("squared", "osqp"),
]


def problem_data(curvature=3.0, offset=(0.01, -0.02)):
    points = arc(N, L, curvature, heading=0.2)
    d1, d2 = points[1] - points[0], points[-2] - points[-1]
    poses = np.array([*points[0], np.arctan2(d1[1], d1[0]), *points[-1], np.arctan2(d2[1], d2[0])])
    target = arc(N, L, -curvature, heading=0.1) + np.asarray(offset)
    return points, target, diminishing_rigidity_jacobian(points, poses, LS)


def linearized_error(points, target, jacobian, step, squared):
    residual = (target - points).reshape(-1) - jacobian @ step
    norms = np.linalg.norm(residual.reshape(-1, 2), axis=1)
    return float(np.sum(norms**2) if squared else np.sum(norms))


@pytest.mark.parametrize("cost, solver", CONFIGS)
def test_bounds_hold_and_linearized_error_decreases(cost, solver):
    """The step respects |dr_i| <= v_i dt and lowers the linearized error below dr = 0."""
    points, target, J = problem_data()
    solution = ShapeControlProblem(N, BOUNDS, cost, solver).solve(points, target, J)
    assert solution.success, solution.status
    tolerance = 1e-6 if solver == "scs" else 1e-8
    assert np.all(np.abs(solution.step) <= BOUNDS + tolerance)
    squared = cost == "squared"
    assert linearized_error(points, target, J, solution.step, squared) < linearized_error(
        points, target, J, np.zeros(6), squared
    )


@pytest.mark.parametrize("cost, solver", CONFIGS)
def test_step_is_optimal_against_random_feasible_steps(cost, solver):
    """No random feasible step has a lower cost than the solver's (optimality spot check)."""
    points, target, J = problem_data()
    solution = ShapeControlProblem(N, BOUNDS, cost, solver).solve(points, target, J)
    squared = cost == "squared"
    best = linearized_error(points, target, J, solution.step, squared)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        step = rng.uniform(-BOUNDS, BOUNDS)
        assert linearized_error(points, target, J, step, squared) >= best - 1e-6


def test_unconstrained_reachable_target_is_reached_exactly():
    """A target that one small rigid motion of gripper 1 reaches is solved to zero error."""
    points, _, J = problem_data()
    step = np.array([0.001, -0.002, 0.0, 0.0, 0.0, 0.0])
    target = points + (J @ step).reshape(-1, 2)
    for cost, solver in CONFIGS:
        solution = ShapeControlProblem(N, BOUNDS, cost, solver).solve(points, target, J)
        np.testing.assert_allclose(solution.step, step, atol=1e-5 if solver == "scs" else 1e-7)


def test_updating_in_place_matches_a_fresh_program():
    """Solving a second problem with the same object equals solving it with a new one."""
    problem = ShapeControlProblem(N, BOUNDS)
    problem.solve(*problem_data(2.0, (0.0, 0.05)))
    second = problem_data(-1.0, (0.03, 0.0))
    np.testing.assert_allclose(
        problem.solve(*second).step, ShapeControlProblem(N, BOUNDS).solve(*second).step, atol=1e-8
    )


@pytest.mark.parametrize("cost, solver", CONFIGS)
def test_a_nan_coefficient_fails_the_solve_and_gives_the_zero_step(cost, solver):
    """A NaN in the target (a coefficient of the cone or quadratic) makes the solver itself
    report failure, and the step is then exactly zero: the fail-safe, never a guess."""
    points, target, J = problem_data()
    target[3, 0] = np.nan
    solution = ShapeControlProblem(N, BOUNDS, cost, solver).solve(points, target, J)
    assert not solution.success, solution.status
    np.testing.assert_array_equal(solution.step, np.zeros(6))


ITERATION_LIMITS = {
    "clarabel": (ClarabelSolver.id(), "max_iter"),
    "osqp": (OsqpSolver.id(), "max_iter"),
}


@pytest.mark.parametrize("cost, solver", [c for c in CONFIGS if c[1] in ITERATION_LIMITS])
def test_an_iteration_limit_of_one_fails_the_solve_and_gives_the_zero_step(cost, solver):
    """Stopped after one iteration, the solver reports kIterationLimit (not success) and the
    step is exactly zero; the same problem then solves again once the limit is lifted."""
    points, target, J = problem_data()
    problem = ShapeControlProblem(N, BOUNDS, cost, solver)
    solver_id, option = ITERATION_LIMITS[solver]
    problem.prog.SetSolverOption(solver_id, option, 1)
    solution = problem.solve(points, target, J)
    assert (solution.success, solution.status) == (False, "SolutionResult.kIterationLimit")
    np.testing.assert_array_equal(solution.step, np.zeros(6))
    problem.prog.SetSolverOption(solver_id, option, 1000)
    assert problem.solve(points, target, J).success


@pytest.mark.parametrize("cost", ["sum_of_norms", "squared"])
def test_scs_solved_inaccurate_is_a_failure_and_gives_the_zero_step(cost):
    """Stopped after a few iterations, SCS returns "solved inaccurate", which Drake reports as
    kSolutionFound (is_success() is True): the OCP counts it as a failure, the step is zero
    and the status names SCS's own code; lifting the limit solves it again."""
    points, target, J = problem_data()
    problem = ShapeControlProblem(N, BOUNDS, cost, "scs")
    problem.prog.SetSolverOption(ScsSolver.id(), "max_iters", 2)
    solution = problem.solve(points, target, J)
    assert not solution.success
    assert solution.status == "SolutionResult.kSolutionFound (scs scs_status 2, not 1)"
    np.testing.assert_array_equal(solution.step, np.zeros(6))
    problem.prog.SetSolverOption(ScsSolver.id(), "max_iters", 100000)
    assert problem.solve(points, target, J).success


def test_invalid_settings_are_rejected():
    """Unknown cost or solver, osqp with the SOCP and bad bounds raise ValueError."""
    with pytest.raises(ValueError, match="controller.cost"):
        ShapeControlProblem(N, BOUNDS, cost="huber")
    with pytest.raises(ValueError, match="controller.solver"):
        ShapeControlProblem(N, BOUNDS, solver="gurobi")
    with pytest.raises(ValueError, match="osqp"):
        ShapeControlProblem(N, BOUNDS, cost="sum_of_norms", solver="osqp")
    with pytest.raises(ValueError, match="step_bounds"):
        ShapeControlProblem(N, -BOUNDS)
