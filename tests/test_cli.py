import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError

from dlo_drake.io.mcap_log import read_run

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


def test_run_writes_summary_log_and_report(tmp_path):
    """`dlo-drake run` exits 0, prints one result line and writes summary.json, run.mcap and
    the report; `report` and `replay` remake it from the log."""
    result = dlo_drake("run", MASS_SPRING, "--scenario", "U1", "--out", tmp_path, "--quiet")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("U1: converged")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_FIELDS <= summary.keys()
    assert summary["converged"] and summary["e_mean_m"] < summary["threshold_m"]
    assert len(summary["final_points"]) == 10
    for name in ("shapes.png", "error.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert "| outcome | converged |" in (tmp_path / "report.md").read_text()
    assert read_run(tmp_path / "run.mcap").summary.to_dict() == summary
    again = tmp_path / "again"
    assert dlo_drake("report", tmp_path / "run.mcap", "--out", again).returncode == 0
    assert (again / "report.md").read_text() == (tmp_path / "report.md").read_text()
    replay = dlo_drake("replay", tmp_path / "run.mcap", "--html", tmp_path / "replay.html")
    assert replay.returncode == 0, replay.stderr
    assert "<html" in (tmp_path / "replay.html").read_text()[:2000].lower()


@pytest.mark.parametrize(
    "args, message",
    [
        (["run", "missing.yaml", "--scenario", "U1"], "no such scenario file"),
        (["run", MASS_SPRING], "choose one with --scenario"),
        (["run", MASS_SPRING, "--scenario", "X9"], "no scenario 'X9'"),
        (["report", "missing.mcap"], "no such log file"),
        (["report", MASS_SPRING], "not a readable dlo-drake MCAP log"),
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


def _logged_samples(log: Path) -> int:
    """The number of samples a (growing) run log holds so far, 0 before it has any."""
    try:
        return len(read_run(log).times)
    except (OSError, McapError):
        return 0  # Not created yet, or not yet past the MCAP magic.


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
    # Interrupt it mid-way: once its log holds a sample after the first (a growing log reads
    # up to its last flushed chunk).
    log = tmp_path / "run.mcap"
    deadline = time.monotonic() + 60
    while not _logged_samples(log) >= 2 and time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()[1]
        time.sleep(0.05)
    assert _logged_samples(log) >= 2
    process.send_signal(signum)
    _stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] and summary["outcome"] == "interrupted"
    assert 0 < summary["iterations"] < summary["iteration_budget"]
    record = read_run(log)
    assert record.summary.to_dict() == summary
    assert len(record.metrics) == summary["iterations"] + 1


def test_vfp_command_writes_points_and_debug_image(tmp_path):
    """`dlo-drake vfp` finds N points on a rendered frame and writes the JSON and debug image;
    a missing image exits 2 with one message."""
    import cv2

    from dlo_drake.testing import Scene, render

    frame = render(Scene(family="U"))
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), frame.image)
    result = dlo_drake(
        "vfp",
        image,
        "--num-points",
        "10",
        "--json",
        tmp_path / "p.json",
        "--debug-image",
        tmp_path / "debug.png",
    )
    assert result.returncode == 0, result.stderr
    points = np.array(json.loads((tmp_path / "p.json").read_text())["points_px"])
    assert points.shape == (10, 2)
    assert (tmp_path / "debug.png").stat().st_size > 1000
    missing = dlo_drake("vfp", tmp_path / "none.png", "--num-points", "10")
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
