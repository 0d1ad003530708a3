import argparse
import json

import numpy as np
import pytest

from dlo_drake.dlo import DloParams
from dlo_drake.plants.mass_spring import MassSpringModel, gripper_poses_from_points
from dlo_drake.shapes import family_shape
from dlo_drake.studies import optimality, report, reporting
from dlo_drake.studies.cli import add_reproduce_parser, reproduce_command
from dlo_drake.studies.pool import Runner

DLO1 = DloParams(0.7, 0.007, 126e6, 10)


@pytest.fixture(scope="module")
def tiny_results(studies):
    """Two runs of every study (the first and the last), run in this process."""
    results = {}
    with Runner(1, progress=False) as runner:
        for name, study in studies.items():
            results[name] = runner.run([study.runs[0], study.runs[-1]])
    return results


def test_every_study_writes_json_figures_and_markdown(tiny_results, tmp_path):
    """Each study's report writes STUDY.json, its PNG figures and STUDY.md."""
    for name, summaries in tiny_results.items():
        paths = report.write_study(name, summaries, {}, tmp_path, {"wall_time_s": 1.0})
        assert all(path.is_file() and path.stat().st_size > 0 for path in paths)
        assert paths[0].name == f"{name}.json" and paths[-1].name == f"{name}.md"
        assert any(path.suffix == ".png" for path in paths)
        rows = json.loads(paths[0].read_text())
        assert [row["run_id"] for row in rows] == [s["run_id"] for s in summaries]
        assert "What differs from the paper" in paths[-1].read_text()


def test_table6_report_puts_the_papers_numbers_beside_ours(tiny_results, tmp_path):
    """The table6 report shows the paper's Table 6 means next to our runs."""
    report.write_study("table6", tiny_results["table6"], {}, tmp_path)
    text = (tmp_path / "table6.md").read_text()
    assert "4.40" in text and "7.24" in text and "paper (Table 6)" in text


def test_isg_plans_never_compress_linear_ones_do(tiny_results):
    """ISG keeps every planned segment at l_s; linear interpolation of OC scenarios may not."""
    isg, last = tiny_results["isg-vs-linear"]  # U1 with isg, OC4 with none
    assert reporting.min_segment_ratio(isg) == pytest.approx(1.0, abs=1e-9)
    assert reporting.min_segment_ratio(last) == pytest.approx(1.0, abs=1e-9)
    oc1 = dict(isg, method="linear", **_oc1_shapes())
    assert reporting.min_segment_ratio(oc1) < 0.9


def _oc1_shapes():
    desired = family_shape("U", 0.7, 10, translation=(0.1, 0.0))
    initial = family_shape("U", 0.7, 10, mirror=True)
    return {"settled_initial_points": initial.tolist(), "desired_points": desired.tolist()}


def test_optimality_gap_is_zero_for_an_equilibrium_shape():
    """A desired shape that is itself an equilibrium is reachable exactly: limit ~0."""
    model = MassSpringModel(DLO1)
    guess = family_shape("U", 0.7, 10)
    desired = model.equilibrium(gripper_poses_from_points(guess), guess)
    result = optimality.reachable_limit(desired, DLO1, starts=1, max_evaluations=200)
    assert result["at_clamp_poses_e_mean_m"] < 1e-9
    assert result["limit_e_mean_m"] < 1e-9
    assert np.allclose(result["shape"], desired, atol=1e-8)


def test_optimality_search_improves_on_the_clamp_poses():
    """For the L shape (not an equilibrium) the search beats the shape's own clamp poses."""
    desired = family_shape("L", 0.7, 10, translation=(0.1, 0.0))
    result = optimality.reachable_limit(desired, DLO1, starts=1, max_evaluations=300)
    assert result["limit_e_mean_m"] < result["at_clamp_poses_e_mean_m"]
    assert result["limit_e_mean_m"] < 0.007  # reachable: under the threshold 0.01 L


def test_limits_attach_to_run_summaries(tiny_results):
    """Each summary gets its desired shape's limit and its gap to it."""
    summaries = [dict(s) for s in tiny_results["concavity"]]
    tasks = optimality.tasks_for(summaries, starts=1, max_evaluations=50)
    assert len(tasks) == 2
    limits = {key: optimality.solve_task(task) for key, task in tasks.items()}
    optimality.attach_limits(summaries, limits)
    for s in summaries:
        assert s["gap_m"] == pytest.approx(s["e_mean_m"] - s["limit_e_mean_m"])


def _args(*argv):
    parser = argparse.ArgumentParser()
    add_reproduce_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["reproduce", *map(str, argv)])


def test_reproduce_command_writes_the_report_and_rewrites_it(tmp_path, capsys):
    """`reproduce --study concavity` writes its files and exits 0; `--report-only` rewrites
    the same report from the JSON files alone."""
    args = _args("--study", "concavity", "--out", tmp_path, "--workers", 1, "--quiet")
    args.no_limits = True
    assert reproduce_command(args) == 0
    assert (tmp_path / "concavity.json").is_file() and (tmp_path / "concavity_meta.json").is_file()
    assert "concavity: 8 runs" in capsys.readouterr().out
    first = (tmp_path / "concavity.md").read_text()
    (tmp_path / "concavity.md").unlink()
    args.report_only = True
    assert reproduce_command(args) == 0
    assert (tmp_path / "concavity.md").read_text() == first


def test_reproduce_command_user_mistake_exits_2(tmp_path, capsys):
    """A missing scenario file is a user mistake: exit 2 with a message naming it."""
    args = _args("--study", "table6", "--out", tmp_path, "--scenarios", tmp_path / "no.yaml")
    assert reproduce_command(args) == 2
    assert "no.yaml" in capsys.readouterr().err


def test_reproduce_command_option_mistakes_exit_2(tmp_path, capsys):
    """A bad --initial-shapes or an unknown study in a list is a one-line error, exit 2."""
    args = _args("--study", "table6", "--out", tmp_path, "--initial-shapes", 7)
    assert reproduce_command(args) == 2
    assert "--initial-shapes must be an integer in 1..5, got 7" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        _args("--study", "table6,table7", "--out", tmp_path)
    assert exit_info.value.code == 2
    assert "table7" in capsys.readouterr().err


def test_study_list_names_several_studies():
    """`--study a,b` runs a and b (in that order, once each); all is the paper's five."""
    assert _args("--study", "concavity,table6,concavity").study == ("concavity", "table6")
    assert _args("--study", "all").study == ("table6", "n", "lambda", "concavity", "isg-vs-linear")


def test_index_names_the_plant_and_links_other_plants(tiny_results, tmp_path):
    """The index says which scenario file and plant its studies ran on, and links the indexes
    of the studies in its subdirectories (other scenario files and plants)."""
    meta = {"scenarios": "diagrams/multibody.yaml", "plant": "MultibodyCable"}
    sub = tmp_path / "multibody"
    sub.mkdir()
    report.write_index({"concavity": tiny_results["concavity"]}, sub, meta)
    text = (sub / "README.md").read_text()
    assert "`diagrams/multibody.yaml`, the MultibodyPlant cable plant" in text
    report.write_index({"concavity": tiny_results["concavity"]}, tmp_path, {})
    text = (tmp_path / "README.md").read_text()
    assert "the quasi-static mass-spring plant" in text
    assert "[multibody/README.md](multibody/README.md): Reproduced simulation studies: The" in text
    (sub / "plants.md").write_text("# The scenarios on each plant\n")
    report.write_index({"concavity": tiny_results["concavity"]}, tmp_path, {})
    text = (tmp_path / "README.md").read_text()
    assert "- [multibody/plants.md](multibody/plants.md): The scenarios on each plant" in text


def test_subset_note_says_what_a_subset_left_out():
    """A sweep with --initial-shapes or --planners says so in its report; a full one says
    nothing."""
    note = reporting.subset_note({"initial_shapes": 2, "planners": ["isg", "none"]})[0]
    assert "initial shapes 1..2 of each desired shape only" in note
    assert "isg-vs-linear compares isg, none only" in note
    assert reporting.subset_note({"initial_shapes": 5, "planners": ["isg", "linear", "none"]}) == []
    assert "3 of these runs" in reporting.subset_note({"reused_runs": 3})[0]
