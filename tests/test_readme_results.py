"""README.md's Results block is what docs/readme_results.py renders from the results files."""

import importlib.util
import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("readme_results", ROOT / "docs/readme_results.py")
readme_results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(readme_results)


def test_the_readme_block_is_rendered_from_the_committed_results_files():
    readme = (ROOT / "README.md").read_text()
    rendered = readme_results.replace_block(readme, readme_results.render(ROOT))
    assert rendered == readme, (
        "README.md's results block differs from the results files: run "
        "`python docs/readme_results.py --write` (after regenerating the file that changed)"
    )


def summary(name: str, outcome: str, e_mean_m: float) -> dict:
    return {"scenario": name, "outcome": outcome, "e_mean_m": e_mean_m, "threshold_m": 0.007}


def write_table(root: Path, name: str, rows: list[dict]) -> None:
    folder = root / readme_results.TABLES / name
    folder.mkdir(parents=True)
    (folder / "summaries.json").write_text(json.dumps(rows))


def test_a_table_is_summarized_by_outcome_and_paired_with_the_papers_controller(tmp_path):
    write_table(
        tmp_path,
        "mass_spring",
        [summary("U1", "converged", 0.00697), summary("L1", "converged", 0.00135)],
    )
    write_table(
        tmp_path,
        "mass_spring_paper",
        [summary("U1", "converged", 0.00697), summary("L1", "budget_exhausted", 0.00855)],
    )
    text = " ".join(readme_results.mass_spring(tmp_path))
    assert "ours: 2 of 2 converge (e_mean 1.35 to 6.97 mm against a 7.0 mm threshold)." in text
    assert (
        "--out docs/results/tables/mass_spring_paper`): 1 of 2 converge (e_mean 6.97 mm against "
        "a 7.0 mm threshold); L1 ends `budget_exhausted` at e_mean 8.55 mm." in text
    )


def test_a_changed_results_file_makes_the_readme_stale(tmp_path):
    """The check compares figures, not only the markers: a rerun that moves one e_mean by
    0.01 mm makes the committed README differ."""
    for name in ("mass_spring", "mass_spring_paper"):
        source = ROOT / readme_results.TABLES / name / "summaries.json"
        (tmp_path / readme_results.TABLES / name).mkdir(parents=True)
        shutil.copy(source, tmp_path / readme_results.TABLES / name / "summaries.json")
    readme = f"# R\n\n{readme_results.render(tmp_path)}\n\n## Next\n"
    assert readme_results.replace_block(readme, readme_results.render(tmp_path)) == readme
    path = tmp_path / readme_results.TABLES / "mass_spring" / "summaries.json"
    rows = json.loads(path.read_text())
    largest = max(rows, key=lambda row: row["e_mean_m"])
    largest["e_mean_m"] += 1e-5
    path.write_text(json.dumps(rows))
    assert readme_results.replace_block(readme, readme_results.render(tmp_path)) != readme


def test_missing_results_files_leave_their_bullets_out(tmp_path):
    assert readme_results.render(tmp_path).splitlines()[-1] == readme_results.END
    assert "\n- " not in readme_results.render(tmp_path)


def test_reliability_counts_come_from_its_table(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs/reliability.md").write_text(
        "# Reliability\n\n**9 of 10 cases behave as expected; 1 known limit.**\n\n"
        "## Scenario input: 4 of 4 as expected\n\n## LCM: 5 of 6 as expected\n"
    )
    text = " ".join(readme_results.reliability(tmp_path))
    assert (
        "9 of 10 fault-injection and bad-input cases behave as expected (Scenario input 4 of 4; "
        "LCM 5 of 6), 1 known limit;" in text
    )


@pytest.mark.parametrize(
    "readme",
    [
        "no markers",
        f"{readme_results.END}\n{readme_results.BEGIN}\n",
        f"{readme_results.BEGIN}\n{readme_results.BEGIN}\n{readme_results.END}\n",
    ],
)
def test_a_readme_without_one_well_formed_block_is_an_error(readme):
    with pytest.raises(readme_results.ResultsError, match="expected one"):
        readme_results.replace_block(readme, "block")


def test_a_table_of_some_of_the_files_scenarios_names_them_in_its_command(tmp_path):
    (tmp_path / "diagrams").mkdir()
    text = "_arms: &arms\n  plant: {}\nU1:\n  <<: *arms\nL1: {}\n"
    (tmp_path / "diagrams/s.yaml").write_text(text)
    write_table(tmp_path, "all", [summary("U1", "converged", 0.001), summary("L1", "converged", 0)])
    write_table(tmp_path, "some", [summary("L1", "converged", 0.001)])
    command = readme_results._table_command
    assert command("s.yaml", "all", root=tmp_path) == (
        "`dlo-drake table diagrams/s.yaml --out docs/results/tables/all`"
    )
    assert command("s.yaml", "some", root=tmp_path) == (
        "`dlo-drake table diagrams/s.yaml --scenario L1 --out docs/results/tables/some`"
    )
