import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
MASS_SPRING = ROOT / "diagrams" / "mass_spring.yaml"
SUMMARY_FIELDS = {
    "scenario",
    "method",
    "converged",
    "iterations",
    "num_shapes",
    "e_mean_m",
    "e_std_m",
    "threshold_m",
    "wall_time_s",
    "initial_points",
    "desired_points",
    "final_points",
}


def dlo_drake(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "dlo_drake.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def test_run_writes_summary_and_plot(tmp_path):
    """`dlo-drake run` exits 0, prints one result line and writes summary.json and a plot."""
    result = dlo_drake("run", MASS_SPRING, "--scenario", "U1", "--out", tmp_path, "--quiet")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("U1: converged")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_FIELDS <= summary.keys()
    assert summary["converged"] and summary["e_mean_m"] < summary["threshold_m"]
    assert len(summary["final_points"]) == 10
    assert (tmp_path / "shapes.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "missing.yaml", "--scenario", "U1"], "no such scenario file"),
        (["run", MASS_SPRING], "choose one with --scenario"),
        (["run", MASS_SPRING, "--scenario", "X9"], "no scenario 'X9'"),
        (
            ["run", MASS_SPRING, "--scenario", "U1", "--override", "{dlo: {num_points: 3}}"],
            "dlo.num_points",
        ),
        (["run", MASS_SPRING, "--scenario", "U1", "--override", "{isg: {step: -1}}"], "isg.step"),
        (
            [
                "run",
                MASS_SPRING,
                "--scenario",
                "U1",
                "--override",
                "{task: {desired: {points: [[0, 0], [1, 1]]}}}",
            ],
            "task.desired.points",
        ),
    ],
)
def test_user_mistakes_exit_2_with_one_clear_line(tmp_path, args, message):
    """A user mistake exits 2 with one message naming what is wrong and no traceback."""
    result = dlo_drake(*args, "--out", tmp_path / "out")
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_list_names_the_scenarios():
    """`dlo-drake list` prints the scenario names."""
    result = dlo_drake("list", MASS_SPRING)
    assert result.returncode == 0 and result.stdout.split()[:2] == ["U1", "U2"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_exits_130_and_leaves_its_summary(tmp_path, signum):
    """A run stopped by SIGINT or SIGTERM mid-way writes a summary saying so and exits 130."""
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dlo_drake.cli",
            "run",
            str(MASS_SPRING),
            "--scenario",
            "OC2",
            "--out",
            str(tmp_path),
            "--override",
            "{controller: {threshold: 1.0e-9, budget_per_shape: 100000}}",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # The first progress line comes a second into the closed loop.
    assert "iteration" in process.stderr.readline()
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] and summary["outcome"] == "interrupted"
    assert 0 < summary["iterations"] < summary["iteration_budget"]
