"""Failure modes named from run summaries (dlo_drake.studies.failure_modes)."""

import pytest

from dlo_drake.studies.failure_modes import failure_mode, failure_mode_lines, removed_share

THRESHOLD = 0.007


def row(outcome="converged", e_mean=0.002, converged=None, reason="", **extra):
    return {
        "run_id": f"random-targets/{extra.pop('run', 'settle/ours/isg/T000')}",
        "outcome": outcome,
        "reason": reason,
        "e_mean_m": e_mean,
        "converged": outcome == "converged" if converged is None else converged,
        "threshold_m": THRESHOLD,
        "initial_e_mean_m": 0.08,
        "iterations": 30,
        **extra,
    }


@pytest.mark.parametrize(
    ("summary", "mode"),
    [
        (row(e_mean=0.002), "ok"),
        (row(e_mean=0.006), "converged above 5 mm"),
        (row("budget_exhausted", e_mean=0.010), "stalled near the target"),
        (row("budget_exhausted", e_mean=0.020), "stalled far from the target"),
        (
            row(
                "plant_failed",
                e_mean=0.05,
                reason="multibody cable simulation failed at t = 3.000 s: the cable's end is "
                "20.1 mm off its tool, more than max_stretch 0.02 L",
            ),
            "plant failed: cable pulled apart (an end off its tool by more than max_stretch)",
        ),
        (
            row("plant_failed", e_mean=0.05, reason="...: the cable fell through the table"),
            "plant failed: cable fell through the table",
        ),
        (row("error", e_mean=None, reason="ShapeError: points: bad"), "error: ShapeError"),
    ],
)
def test_each_row_gets_its_mode(summary, mode):
    assert failure_mode(summary, 0.005) == mode


def test_removed_share_is_the_initial_error_removed():
    assert removed_share(row(e_mean=0.02)) == pytest.approx(0.75)
    assert removed_share(row("error", e_mean=None)) is None


def test_the_section_pairs_the_paper_controller_with_ours_on_the_same_tasks():
    """One task, planner isg: ours converges, the paper's stalls; the section counts one pair
    'only ours' and lists the paper's run."""
    rows = [
        row(run="settle/ours/isg/T000", stop="settle", controller="ours", planner="isg"),
        row(
            "budget_exhausted",
            e_mean=0.012,
            run="settle/paper/isg/T000",
            stop="settle",
            controller="paper",
            planner="isg",
            reason="the iteration budget ran out above the threshold",
        ),
    ]
    for r in rows:
        r["target"] = 0
    text = "\n".join(failure_mode_lines(rows, ("settle",), 0.005))
    assert "| settle | 0.01 L | 1 | 0 | 1 | 0 | 0 |" in text
    assert "`settle/paper/isg/T000`: stalled near the target; 12.00 mm" in text
