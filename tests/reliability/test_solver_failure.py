from pathlib import Path

import numpy as np

from dlo_drake.control import ocp
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"


def test_a_failed_solve_holds_for_that_cycle_and_the_run_recovers(monkeypatch):
    """Forced OCP failures on ticks 5-7 command zero motion on those ticks (the grippers hold),
    are counted, and U1 still converges afterwards."""
    original = ocp.ShapeControlProblem.solve
    calls = {"n": 0}

    def failing_solve(self, points, target, jacobian):
        calls["n"] += 1
        if calls["n"] in (6, 7, 8):  # ticks 5, 6, 7 (tick 0 is the first solve)
            return ocp.OcpSolution(np.zeros(6), False, "forced failure", 0.0)
        return original(self, points, target, jacobian)

    monkeypatch.setattr(ocp.ShapeControlProblem, "solve", failing_solve)
    result = run(load_scenario(MASS_SPRING, "U1"), name="U1")
    summary, record = result.summary, result.record
    assert summary["converged"] and summary["failed_solves"] == 3
    # The commands solved at ticks 5-7 (logged with ticks 6-8) are zero and the grippers stay
    # put over those periods.
    np.testing.assert_array_equal(record.commands[6:9], 0.0)
    np.testing.assert_allclose(record.gripper_poses[6:9], record.gripper_poses[5:8], atol=1e-15)
    assert np.abs(record.commands[5]).max() > 0 and np.abs(record.commands[9]).max() > 0
    assert [m["solver_success"] for m in record.metrics[6:9]] == [False] * 3
