import json

import numpy as np
import pytest

from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.studies import random_targets, report
from dlo_drake.studies.base import DEFAULT_SCENARIO_FILE
from dlo_drake.studies.pool import Runner, execute
from dlo_drake.studies.studies import build_study

REQUIRED = (
    "scenario",
    "plant",
    "method",
    "controller",
    "stop",
    "outcome",
    "converged",
    "iterations",
    "e_mean_m",
    "dlo_length_m",
    "initial_points",
    "desired_points",
    "final_points",
)


@pytest.fixture(scope="module")
def study():
    return build_study("random-targets", count=2, seed=3)


def test_every_task_runs_with_every_stop_controller_and_planner(study):
    """12 runs per task: threshold and settle x ours and paper x isg, linear and none, each
    loading as the first scenario with the task's shapes and those settings."""
    assert len(study.runs) == 24
    combos = {(r.params["stop"], r.params["controller"], r.params["planner"]) for r in study.runs}
    assert len(combos) == 12
    run = next(
        r for r in study.runs if r.params["stop"] == "settle" and r.params["controller"] == "paper"
    )
    scenario = load_scenario(run.scenario_file, run.name, run.override)
    assert scenario.controller.stop == "settle" and scenario.controller.broyden_rate == 0.0
    assert scenario.isg.method == run.params["planner"]
    assert run.label == f"T{run.params['target']:03d}" and run.params["plant"] == "MassSpring"


def test_study_is_deterministic_and_prefix_stable():
    """The same seed gives the same runs; a larger count starts with the smaller one's."""
    first = build_study("random-targets", count=1, seed=3)
    again = build_study("random-targets", count=2, seed=3)
    assert first.runs == again.runs[:12]


def test_a_run_has_the_required_fields_and_settle_beats_the_threshold_rule(study):
    """A run's summary has the fields the study reports; with settle the loop goes on past the
    threshold and ends closer than with threshold."""
    runs = {
        r.params["stop"]: r
        for r in study.runs
        if r.params["target"] == 0
        and r.params["controller"] == "ours"
        and r.params["planner"] == "isg"
    }
    threshold, settle = execute(runs["threshold"]), execute(runs["settle"])
    for summary in (threshold, settle):
        assert all(field in summary for field in REQUIRED)
        assert summary["scenario"] == "T000" and summary["outcome"] != "error"
    assert threshold["converged"] and settle["iterations"] > threshold["iterations"]
    assert settle["e_mean_m"] < threshold["e_mean_m"]
    # The loop is given the generated equilibrium up to the loader's exact-l_s projection.
    floor = runs["settle"].params["reachability_floor_m"]
    assert floor < 1e-3
    overridden = json.loads(runs["settle"].override)["task"]["desired"]["points"]
    assert np.mean(np.linalg.norm(np.subtract(overridden, settle["desired_points"]), axis=1)) == (
        pytest.approx(floor, abs=2e-6)
    )


def _fake(stop, controller, planner, target, e_mean, converged, hard=False, outcome=None):
    return {
        "stop": stop,
        "controller": controller,
        "planner": planner,
        "target": target,
        "e_mean_m": e_mean,
        "converged": converged,
        "iterations": 10 * (target + 1),
        "outcome": outcome or ("converged" if converged else "budget_exhausted"),
        "hard": hard,
    }


def test_group_stats_and_benchmark_verdict():
    """Success rates count errors as failures; the benchmark needs 95 % and a 2 mm median."""
    runs = [_fake("settle", "ours", "isg", k, 0.001, True) for k in range(19)]
    runs.append(_fake("settle", "ours", "isg", 19, 0.02, False))
    stats = random_targets.group_stats(runs)
    assert stats["success_threshold"] == pytest.approx(0.95)
    assert stats["success_5mm"] == pytest.approx(0.95)
    assert stats["median_e_mean_m"] == pytest.approx(0.001)
    assert stats["outcomes"] == {"budget_exhausted": 1, "converged": 19}
    assert random_targets.benchmark(runs)[0]["met"]
    runs[0] = _fake("settle", "ours", "isg", 0, None, False, outcome="error")
    assert random_targets.group_stats(runs)["success_threshold"] == pytest.approx(0.9)
    assert not random_targets.benchmark(runs)[0]["met"]


def test_report_is_written_with_failures_and_errors(study, tmp_path):
    """The report, its figures and its stats are written even when runs fail or error."""
    specs = [r for r in study.runs if r.params["target"] == 0 and r.params["planner"] != "linear"]
    with Runner(1, progress=False) as runner:
        summaries = runner.run(specs)
    summaries.append({**summaries[-1], "outcome": "error", "e_mean_m": None, "converged": False})
    paths = report.write_study("random-targets", summaries, {}, tmp_path, {"wall_time_s": 1.0})
    assert [p.name for p in paths] == [
        "random-targets.json",
        "random-targets_failures.png",
        "random-targets_cdf.png",
        "random-targets_stats.json",
        "random-targets.md",
    ]
    text = paths[-1].read_text()
    assert "1 failed with an error" in text and "Hard subset" in text and "Benchmark" in text
    stats = json.loads(paths[3].read_text())
    assert "all/settle/ours/isg" in stats["groups"]
    rows = json.loads(paths[0].read_text())
    assert len(rows) == len(summaries) and all("override" not in row for row in rows)
    # The `all` index of that directory lists the study under "Other studies".
    index = report.write_index({}, tmp_path, {}).read_text()
    assert "Other studies" in index and "(random-targets.md)" in index


def test_a_plant_without_a_generator_is_a_scenario_error(monkeypatch):
    """A plant type the generator does not know is a user mistake naming the registry."""
    monkeypatch.setattr(random_targets, "EQUILIBRIA", {})
    with pytest.raises(ScenarioError, match="EQUILIBRIA"):
        build_study("random-targets", count=1)


def test_stop_must_be_threshold_or_settle():
    """controller.stop accepts only the two rules, naming the field."""
    with pytest.raises(ScenarioError, match="controller.stop"):
        load_scenario(
            DEFAULT_SCENARIO_FILE,
            "U1",
            '{"controller": {"stop": "patience"}}',
        )
