"""The LCM loop across processes on one machine: the fake station and the controller talk over
udpm with ttl=0 (every packet stays on this host), a free port per test."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from lcm_ports import free_udpm_url
from processes import boost_priority
from pydrake.lcm import DrakeLcm

ROOT = Path(__file__).parents[2]
LCM_FILE = ROOT / "diagrams" / "iiwa_lcm.yaml"
# The watchdogs of the runs here: the default 0.1 s on the statuses tripped when the machine was
# loaded (`make stress-test`) and a process was not scheduled for that long, so 0.4 s; the
# shapes' (the station's points) 1 s, longer, so that a dead station trips the status watchdog
# first. The defaults' own trips are reliability cases (tests/reliability, the LCM faults).
STATUS_TIMEOUT = "{plant: !IiwaLcm {status_timeout: 0.4, shape_timeout: 1.0}}"


def dlo_drake(*args) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "dlo_drake.cli", *map(str, args)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=boost_priority,
    )


@pytest.fixture
def station_factory():
    started = []

    def start(url: str) -> subprocess.Popen:
        process = dlo_drake("fake-station", LCM_FILE, "--scenario", "U1", "--lcm-url", url)
        started.append(process)
        return process

    yield start
    for process in started:
        if process.poll() is None:
            process.terminate()
            process.communicate(timeout=20)


@pytest.mark.slow
def test_u1_converges_over_lcm(tmp_path, station_factory):
    """The fake station and the controller, two processes, converge U1 over LCM."""
    url = free_udpm_url()
    station_factory(url)
    run = dlo_drake(
        "run", LCM_FILE, "--scenario", "U1", "--lcm-url", url, "--out", tmp_path,
        "--override", STATUS_TIMEOUT,
    )  # fmt: skip
    _stdout, stderr = run.communicate(timeout=180)
    assert run.returncode == 0, stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["converged"], summary["e_mean_m"]
    # Every link's messages are counted: 200 statuses/s per arm, 20 shapes/s from the station
    # (fewer are used on a loaded machine; benchmarks/lcm_loop.py measures the rates).
    links = summary["lcm_links"]
    assert set(links) == {"IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT", "DLO_POINTS"}
    duration = summary["simulated_time_s"]
    assert links["IIWA_STATUS_LEFT"]["used"] > 20 * duration
    assert links["DLO_POINTS"]["used"] > 2 * duration


def test_start_up_commands_the_measured_positions_and_a_dead_station_stops_the_run(
    tmp_path, station_factory
):
    """The first command of each arm is its measured position (no jump); killing the station
    makes the controller hold and exit 3, naming the silent status channel, promptly (the
    watchdog, then the summary, the log and the figures: a few seconds on a loaded machine)."""
    url = free_udpm_url()
    station = station_factory(url)
    listener = DrakeLcm(url)
    first_command, last_command, last_status = {}, {}, {}

    def on_command(channel):
        def handle(data):
            last_command[channel] = lcmt_iiwa_command.decode(data)
            first_command.setdefault(channel, last_command[channel])

        return handle

    def on_status(channel):
        def handle(data):
            if channel not in first_command:
                last_status[channel] = lcmt_iiwa_status.decode(data)

        return handle

    for side in ("LEFT", "RIGHT"):
        listener.Subscribe(f"IIWA_COMMAND_{side}", on_command(side))
        listener.Subscribe(f"IIWA_STATUS_{side}", on_status(side))
    run = dlo_drake(
        "run", LCM_FILE, "--scenario", "OC1", "--lcm-url", url, "--out", tmp_path,
        "--override", STATUS_TIMEOUT,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while len(first_command) < 2 and time.monotonic() < deadline:
        listener.HandleSubscriptions(10)
    assert set(first_command) == {"LEFT", "RIGHT"}, run.stderr.read() if run.poll() else ""
    for side in ("LEFT", "RIGHT"):
        np.testing.assert_allclose(
            first_command[side].joint_position,
            last_status[side].joint_position_measured,
            atol=1e-3,
        )

    def moving() -> bool:
        """Whether the controller has commanded an arm away from its first command."""
        return any(
            np.abs(np.subtract(last_command[side].joint_position, first.joint_position)).max()
            > 1e-4
            for side, first in first_command.items()
        )

    # Kill the station mid-run: once the loop runs and moves the arms.
    deadline = time.monotonic() + 60
    while not moving() and time.monotonic() < deadline:
        listener.HandleSubscriptions(10)
    assert moving(), run.stderr.read() if run.poll() else "the arms never moved"
    station.kill()
    killed_at = time.monotonic()
    _stdout, stderr = run.communicate(timeout=30)
    stopped_after = time.monotonic() - killed_at
    assert run.returncode == 3, stderr
    assert "no valid message on IIWA_STATUS_" in stderr
    assert stopped_after < 10.0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "fault"


def test_a_silent_arm_at_start_up_is_named(tmp_path):
    """With no station, the run exits 2 naming the silent status channel."""
    run = dlo_drake(
        "run",
        LCM_FILE,
        "--scenario",
        "U1",
        "--lcm-url",
        free_udpm_url(),
        "--out",
        tmp_path,
        "--override",
        "{plant: !IiwaLcm {startup_timeout: 0.5}}",
    )
    _stdout, stderr = run.communicate(timeout=60)
    assert run.returncode == 2
    assert "IIWA_STATUS_LEFT" in stderr and "Traceback" not in stderr
