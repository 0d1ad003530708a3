import json
from collections import Counter

import pytest

from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.studies.studies import build_study


def test_run_counts_match_the_paper(studies):
    """table6 20 and n 32 per controller, lambda 800, concavity 4, isg-vs-linear 72."""
    counts = {name: len(study.runs) for name, study in studies.items()}
    assert counts == {"table6": 40, "n": 64, "lambda": 800, "concavity": 4, "isg-vs-linear": 72}
    for name, per_controller in (("table6", 20), ("n", 32)):
        controllers = Counter(run.params["controller"] for run in studies[name].runs)
        assert controllers == {"ours": per_controller, "paper": per_controller}


def test_run_ids_are_unique(studies):
    """No two runs of a study share a run_id."""
    for study in studies.values():
        ids = [run.params["run_id"] for run in study.runs]
        assert len(set(ids)) == len(ids)


def test_table6_runs_every_shape_from_five_initial_shapes(studies):
    """table6 pairs U, L, S, M with initial shapes 1..5, the paper's controller at rate 0."""
    runs = studies["table6"].runs
    assert {(r.params["desired_shape"], r.params["initial"]) for r in runs} == {
        (shape, index) for shape in "ULSM" for index in range(1, 6)
    }
    paper = [r for r in runs if r.params["controller"] == "paper"]
    assert all(json.loads(r.override) == {"controller": {"broyden_rate": 0.0}} for r in paper)


def test_n_study_overrides_load_as_dlo2(studies):
    """The n study's DLO2 runs load with L 0.5 m, d 4 mm, E 100 MPa and their N."""
    runs = [
        r
        for r in studies["n"].runs
        if r.params["dlo"] == "DLO2" and r.params["controller"] == "ours"
    ]
    assert {r.name for r in runs} == {"U1", "L1", "S1", "M1"}
    scenario = load_scenario(runs[-1].scenario_file, runs[-1].name, runs[-1].override)
    assert (scenario.dlo.length, scenario.dlo.diameter) == (0.5, 0.004)
    assert scenario.dlo.youngs_modulus == 100e6 and scenario.dlo.num_points == 14


def test_lambda_study_steps_one_to_hundred_mm(studies):
    """Eight scenarios, each at lambda = 1..100 mm, loading as isg.step in m."""
    runs = studies["lambda"].runs
    assert {r.name for r in runs} == {"U1", "U2", "L1", "L2", "S1", "S2", "M1", "M2"}
    assert sorted({r.params["step_mm"] for r in runs}) == list(range(1, 101))
    assert load_scenario(runs[36].scenario_file, runs[36].name, runs[36].override).isg.step == (
        pytest.approx(0.037)
    )


def test_isg_vs_linear_runs_three_planners_on_every_scenario(studies):
    """Every scenario of the file runs with isg, linear and none."""
    runs = studies["isg-vs-linear"].runs
    assert Counter(json.loads(r.override)["isg"]["method"] for r in runs) == {
        "isg": 24,
        "linear": 24,
        "none": 24,
    }


def test_unknown_study_and_missing_file_are_errors(tmp_path):
    """An unknown study is a ValueError, a missing scenario file a ScenarioError."""
    with pytest.raises(ValueError, match="--study"):
        build_study("table7")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        build_study("table6", tmp_path / "missing.yaml")
