"""Perception faults frame by frame (tests/reliability/perception_fault_cases.py): each bad or
faulted frame gives accurate points or the expected typed error, never an untyped one."""

import pytest
from reliability.perception_fault_cases import CASES, render_shapes, run_case


@pytest.fixture(scope="module")
def shapes():
    return render_shapes()


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(
            case,
            marks=pytest.mark.xfail(strict=True, reason="known limit: see the case")
            if case.known_limit
            else (),
        )
        for case in CASES
    ],
    ids=[case.name for case in CASES],
)
def test_perception_fault(case, shapes):
    """The case's frames behave as it expects (its row passes)."""
    row = run_case(case, shapes)
    assert row["passed"], row
