import numpy as np
from reliability.solver_failure_case import run_with_failing_solves, solver_failure_row


def test_a_failed_solve_holds_for_that_cycle_and_the_run_recovers(tmp_path):
    """Real OCP failures on ticks 5-7 (a NaN coefficient the solver rejects) make the controller
    command exactly zero on those ticks (the grippers hold), are counted, and U1 still
    converges afterwards."""
    result = run_with_failing_solves(tmp_path / "run.mcap")
    summary, record = result.summary, result.record
    assert summary.converged and summary.failed_solves == 3
    # The commands solved at ticks 5-7 (logged with ticks 6-8) are zero and the grippers stay
    # put over those periods.
    np.testing.assert_array_equal(record.commands[6:9], 0.0)
    np.testing.assert_allclose(record.gripper_poses[6:9], record.gripper_poses[5:8], atol=1e-15)
    assert np.abs(record.commands[5]).max() > 0 and np.abs(record.commands[9]).max() > 0
    assert [m["solver_success"] for m in record.metrics[6:9]] == [False] * 3


def test_the_table_row_says_it_passed(tmp_path):
    """The reliability table's row for the case reports it passed."""
    row = solver_failure_row(tmp_path)
    assert row["passed"], row
