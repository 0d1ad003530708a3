"""The OCP's separation limit: the grippers never pull the cable taut (control.ocp)."""

import numpy as np
import pytest
from golden import arc

from dlo_drake.control.jacobian import diminishing_rigidity_jacobian
from dlo_drake.control.ocp import ShapeControlProblem, separation_constraint
from dlo_drake.io.mcap_reader import read_run
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

N, L = 10, 0.7
BOUNDS = np.array([0.01, 0.01, 0.03] * 2)
CONFIGS = [("sum_of_norms", "clarabel"), ("sum_of_norms", "scs"), ("squared", "osqp")]
# How far past a constraint each solver's tolerance may leave the step, m.
TOLERANCE = {"clarabel": 1e-7, "scs": 2e-5, "osqp": 2e-5}
ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_the_constraint_is_the_separation_growth_along_the_grippers_line():
    """Grippers 0.6 m apart along a line at 30 degrees: the row is u on gripper 2's step and
    -u on gripper 1's, the bound the distance left to the limit, 0 past it."""
    u = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    poses = np.array([0.1, 0.2, 0.0, *(np.array([0.1, 0.2]) + 0.6 * u), 1.0])
    row, bound = separation_constraint(poses, 0.65)
    np.testing.assert_allclose(row, [[-u[0], -u[1], 0.0, u[0], u[1], 0.0]], atol=1e-15)
    assert bound == pytest.approx(0.05)
    assert separation_constraint(poses, 0.55)[1] == 0.0


def stretching_problem():
    """A nearly straight cable whose target lies farther out on both sides: the step that best
    reaches it pulls the grippers apart."""
    points = arc(N, L, 0.5)
    d1, d2 = points[1] - points[0], points[-2] - points[-1]
    poses = np.array([*points[0], np.arctan2(d1[1], d1[0]), *points[-1], np.arctan2(d2[1], d2[0])])
    centre = points.mean(axis=0)
    target = centre + 1.05 * (points - centre)
    jacobian = diminishing_rigidity_jacobian(points, poses, L / (N - 1))
    return points, target, jacobian, poses


@pytest.mark.parametrize("cost, solver", CONFIGS)
def test_the_step_keeps_the_grippers_within_the_limit(cost, solver):
    """Unlimited, the step pulls the grippers more than 5 mm apart; limited to 3 mm more than
    now, it grows their distance along their line by at most 3 mm."""
    points, target, jacobian, poses = stretching_problem()
    distance = np.linalg.norm(poses[3:5] - poses[0:2])
    row, _ = separation_constraint(poses, 1.0)
    free = ShapeControlProblem(N, BOUNDS, cost, solver).solve(points, target, jacobian)
    assert free.success and (row @ free.step).item() > 0.005
    limited = ShapeControlProblem(N, BOUNDS, cost, solver, distance + 0.003).solve(
        points, target, jacobian, poses
    )
    assert limited.success, limited.status
    assert (row @ limited.step).item() <= 0.003 + TOLERANCE[solver]


@pytest.mark.parametrize("cost, solver", CONFIGS)
def test_past_the_limit_the_step_does_not_pull_the_grippers_farther_apart(cost, solver):
    """Grippers 2 cm past the limit: the step is feasible and does not grow their distance
    along their line, whatever the target asks."""
    points, target, jacobian, poses = stretching_problem()
    distance = np.linalg.norm(poses[3:5] - poses[0:2])
    solution = ShapeControlProblem(N, BOUNDS, cost, solver, distance - 0.02).solve(
        points, target, jacobian, poses
    )
    assert solution.success, solution.status
    row, _ = separation_constraint(poses, 1.0)
    assert (row @ solution.step).item() <= TOLERANCE[solver]


def test_a_limit_needs_the_poses_and_a_valid_length():
    points, target, jacobian, _ = stretching_problem()
    with pytest.raises(ValueError, match="gripper poses"):
        ShapeControlProblem(N, BOUNDS, max_separation_m=0.6).solve(points, target, jacobian)
    with pytest.raises(ValueError, match="max_separation_m"):
        ShapeControlProblem(N, BOUNDS, max_separation_m=-0.1)


def largest_separation(tmp_path, override: str) -> float:
    """The grippers' largest distance over OC1 on the mass-spring plant, as a fraction of L."""
    scenario = load_scenario(ROOT / "diagrams" / "mass_spring.yaml", "OC1", override)
    result = run(scenario, name="OC1", log_path=tmp_path / "run.mcap")
    assert result.summary.outcome == "converged", result.summary.reason
    poses = read_run(tmp_path / "run.mcap").gripper_poses
    return float(np.linalg.norm(poses[:, 3:5] - poses[:, 0:2], axis=1).max()) / scenario.dlo.length


def test_a_closed_loop_with_the_limit_stays_within_it(tmp_path):
    """OC1 on the mass-spring plant pulls the grippers over 0.985 L apart on its way (the
    model's springs let it); with `max_separation: 0.98` it converges at most 2 mm past that
    (the sideways steps' second-order growth at the limit)."""
    assert largest_separation(tmp_path, "{}") > 0.985
    limited = largest_separation(tmp_path, "{controller: {max_separation: 0.98}}")
    assert limited <= 0.98 + 0.002 / 0.7
