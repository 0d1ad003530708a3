import pytest
from reliability.perception_loop_cases import CASES, run_case


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=lambda case: case.name)
def test_perception_fault_in_the_loop(case, tmp_path):
    """The loop holds on every failed frame, resumes when frames return, and ends as expected;
    the log holds the outcome."""
    row = run_case(case, tmp_path)
    assert row["passed"], row
