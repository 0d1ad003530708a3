"""plant_tables: the scenarios on several plants side by side and the hardware scenarios beside
the paper's bounds, every number read from the summaries files."""

import json

from dlo_drake.studies import plant_tables


def _run(name, outcome, e_mean, iterations, simulated, wall, **extra):
    return {
        "scenario": name,
        "outcome": outcome,
        "converged": outcome == "converged",
        "e_mean_m": e_mean,
        "e_std_m": e_mean / 4,
        "iterations": iterations,
        "simulated_time_s": simulated,
        "wall_time_s": wall,
        "realtime_factor": simulated / wall,
        **extra,
    }


def _write(directory, runs):
    directory.mkdir(parents=True)
    (directory / "summaries.json").write_text(json.dumps(runs))
    return directory


def test_report_puts_plants_side_by_side_and_totals_them(tmp_path):
    first = _write(
        tmp_path / "a",
        [_run("U1", "converged", 0.004, 10, 10.0, 1.0), _run("L1", "converged", 0.006, 20, 20, 2)],
    )
    second = _write(
        tmp_path / "b",
        [
            _run("U1", "converged", 0.005, 12, 12.0, 4.0),
            _run("L1", "max_iterations", 0.009, 40, 40, 8),
        ],
    )
    out = tmp_path / "report.md"
    assert (
        plant_tables.main(["--plant", f"ms={first}", "--plant", f"mb={second}", "--out", str(out)])
        == 0
    )
    text = out.read_text()
    assert "| U1 | converged | 4.00 | 10 | 10.0 | converged | 5.00 | 12 | 3.0 |" in text
    assert (
        "| **all** | 2/2 converged | 5.00 | 30 | 10.0 | 1/2 converged | 5.00 | 52 | 4.3 |" in text
    )
    assert "e_mean differs by +1.00 mm" in text
    assert "Outcome changed from ms to mb: L1 (converged -> max_iterations)." in text
    assert "[`ms`](a/table.md)" in text


def test_hardware_table_compares_with_the_papers_bounds(tmp_path):
    runs = _write(
        tmp_path / "hw",
        [
            _run("P7_U", "converged", 0.0088, 14, 14.0, 12.0, vfp_error_mean_m=0.006),
            _run("P7_OC1", "converged", 0.0132, 30, 30.0, 20.0),
        ],
    )
    out = tmp_path / "hw.md"
    assert plant_tables.main(["--hardware", f"camera={runs}", "--out", str(out)]) == 0
    text = out.read_text()
    assert "| P7_U | 5.2-11.7 (Table 7) | converged | 8.80 | 2.20 | 14 | 6.00 mm mean |" in text
    assert "| P7_OC1 | < 12.5 (Table 8) | converged | 13.20 | 3.30 | 30 | ground truth |" in text
    assert "opposite concavity 13.20 to 13.20 mm, 0 of 1 below the paper's 12.5 mm" in text


def test_missing_or_malformed_summaries_exit_2(tmp_path, capsys):
    out = str(tmp_path / "x.md")
    assert plant_tables.main(["--plant", f"a={tmp_path / 'none'}", "--out", out]) == 2
    assert "summaries.json: cannot read" in capsys.readouterr().err
    assert plant_tables.main(["--plant", "no-equals-sign", "--out", out]) == 2
    assert "expected LABEL=DIR" in capsys.readouterr().err
    _write(tmp_path / "bad", {"not": "a list"})
    assert plant_tables.main(["--plant", f"a={tmp_path / 'bad'}", "--out", out]) == 2
    assert "expected a JSON list" in capsys.readouterr().err


def test_a_label_given_twice_joins_its_directories(tmp_path):
    """One scenario file run in parts: the runs of both directories are one column."""
    first = _write(tmp_path / "p1", [_run("P7_U", "converged", 0.004, 14, 14.0, 7.0)])
    second = _write(tmp_path / "p2", [_run("P7_OC1", "converged", 0.006, 28, 28.0, 7.0)])
    out = tmp_path / "hw.md"
    argv = ["--hardware", f"cam={first}", "--hardware", f"cam={second}", "--out", str(out)]
    assert plant_tables.main(argv) == 0
    text = out.read_text()
    assert "| P7_U | 5.2-11.7 (Table 7) | converged | 4.00 |" in text
    assert "| P7_OC1 | < 12.5 (Table 8) | converged | 6.00 |" in text
    assert "[`cam: p1`](p1/table.md), [`cam: p2`](p2/table.md)" in text
    assert "- cam: 2 of 2 converged" in text
