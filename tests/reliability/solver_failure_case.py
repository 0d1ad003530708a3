"""A real OCP failure: the solves at ticks 5-7 of U1 get a NaN coefficient (one target
coordinate), which the solver itself reports as a failure. Expected: the controller's fail-safe
commands zero on those ticks (the grippers hold), the failures are counted, and the run recovers
to converge. Shared by tests/reliability/test_solver_failure.py and make_table.py."""

from pathlib import Path

import numpy as np

from dlo_drake.control import ocp
from dlo_drake.io.mcap_log import read_run
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"
FAILING_SOLVES = (6, 7, 8)  # the solves of ticks 5, 6, 7 (the first solve is at tick 0)


def run_with_failing_solves(log_path: Path):
    """U1 with the solves FAILING_SOLVES handed a NaN target coordinate (the real solver runs
    and fails; the controller's own fail-safe decides the command); its RunResult."""
    original = ocp.ShapeControlProblem.solve
    calls = {"n": 0}

    def failing_solve(self, points, target, jacobian, poses=None):
        calls["n"] += 1
        if calls["n"] in FAILING_SOLVES:
            target = np.array(target, dtype=float)
            target[0, 0] = np.nan
            solution = original(self, points, target, jacobian, poses)
            if solution.success:
                raise AssertionError(f"the solver accepted a NaN target: {solution.status}")
            return solution
        return original(self, points, target, jacobian, poses)

    ocp.ShapeControlProblem.solve = failing_solve
    try:
        return run(load_scenario(MASS_SPRING, "U1"), name="U1", log_path=log_path)
    finally:
        ocp.ShapeControlProblem.solve = original


def solver_failure_row(directory: Path) -> dict:
    """Run the case; its row: case, fault, expected, observed, figures, passed."""
    log = directory / "solver_failure.mcap"
    result = run_with_failing_solves(log)
    summary, record = result.summary, result.record
    # The commands solved at ticks 5-7 are logged with ticks 6-8.
    held = np.all(record.commands[6:9] == 0.0) and np.allclose(
        record.gripper_poses[6:9], record.gripper_poses[5:8], atol=1e-15
    )
    logged = read_run(log).summary
    passed = bool(summary.converged and summary.failed_solves == 3 and held and logged.outcome)
    return {
        "case": "forced OCP failure (U1)",
        "fault": "the solves of ticks 5-7 fail",
        "expected": "zero command on those ticks, failures counted, then converged",
        "observed": f"{summary.outcome}: {summary.reason}; "
        f"{'held' if held else 'MOVED'} on the failed ticks",
        "figures": f"{summary.failed_solves} failed solves, e_mean "
        f"{summary.e_mean_m * 1e3:.2f} mm, {summary.iterations} iterations",
        "passed": passed,
    }
