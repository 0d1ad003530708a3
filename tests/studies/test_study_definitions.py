import json
from collections import Counter
from pathlib import Path

import pytest

from dlo_drake.errors import UserError
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.studies.studies import build_study

MULTIBODY = Path(__file__).resolve().parents[2] / "diagrams" / "multibody.yaml"


def test_run_counts_match_the_paper(studies):
    """table6 20, n 32, concavity 4 and isg-vs-linear 72 per controller, lambda 800."""
    counts = {name: len(study.runs) for name, study in studies.items()}
    assert counts == {"table6": 40, "n": 64, "lambda": 800, "concavity": 8, "isg-vs-linear": 144}
    for name, per_controller in (
        ("table6", 20),
        ("n", 32),
        ("concavity", 4),
        ("isg-vs-linear", 72),
    ):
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
        "isg": 48,
        "linear": 48,
        "none": 48,
    }
    paper = [json.loads(r.override) for r in runs if r.params["controller"] == "paper"]
    assert all(override["controller"] == {"broyden_rate": 0.0} for override in paper)


def test_unknown_study_and_missing_file_are_errors(tmp_path):
    """An unknown study is a ValueError, a missing scenario file a ScenarioError."""
    with pytest.raises(UserError, match="--study"):
        build_study("table7")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        build_study("table6", tmp_path / "missing.yaml")


def test_initial_shapes_option_runs_a_subset():
    """`initial_shapes` K keeps initial shapes 1..K of table6 and of isg-vs-linear's U/L/S/M
    scenarios (isg-vs-linear keeps OC1..OC4); concavity ignores it; K outside 1..5 is an error."""
    table6 = build_study("table6", initial_shapes=2).runs
    assert len(table6) == 16 and {r.params["initial"] for r in table6} == {1, 2}
    isg = build_study("isg-vs-linear", initial_shapes=1).runs
    assert sorted({r.name for r in isg}) == sorted(
        ["U1", "L1", "S1", "M1", "OC1", "OC2", "OC3", "OC4"]
    )
    assert len(isg) == 8 * 3 * 2
    assert len(build_study("concavity", initial_shapes=1).runs) == 8
    for bad in (0, 6, True, 2.0):
        with pytest.raises(UserError, match="--initial-shapes"):
            build_study("table6", initial_shapes=bad)


def test_studies_run_on_the_scenario_files_plant():
    """On diagrams/multibody.yaml every study's run loads with the MultibodyPlant cable, its
    override (the paper's controller, a planner) applied over it."""
    for name in ("table6", "concavity", "isg-vs-linear"):
        for run in build_study(name, MULTIBODY, initial_shapes=1).runs:
            assert run.scenario_file == str(MULTIBODY)
        last = run  # the paper's controller, the last scenario
        scenario = load_scenario(last.scenario_file, last.name, last.override)
        assert scenario.plant == MultibodyCable()
        assert scenario.controller.broyden_rate == 0.0
