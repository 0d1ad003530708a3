import pytest
from reliability.model_mismatch_cases import CASES, run_case


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=lambda case: f"{case.name} ({case.scenario})")
def test_model_mismatch_and_slip(case, tmp_path):
    """Each mismatch converges or runs out of budget as expected, and says so in the summary
    and in the log."""
    row = run_case(case, tmp_path)
    assert row["passed"], row
