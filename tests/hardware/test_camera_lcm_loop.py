"""The camera pipeline of a real-arm deployment, rehearsed on one machine: three processes over
udpm with ttl=0 (every packet stays on this host), a distinct port per test.

    fake-station --camera ──JPEG frames, DLO_CAMERA──▶ camera-shapes ──VFP shapes, DLO_POINTS──▶ run
          ▲  (true points on DLO_TRUTH, for the figures)                                     │
          └────────────────────────────── IIWA_COMMAND_* ◀─────────────────────────────────────┘

Run as a script (`PYTHONPATH=tests .venv/bin/python tests/hardware/test_camera_lcm_loop.py`)
it prints the figures of one converging run: the station's pace, the frame and shape rates,
the latency from a frame's arrival to its shape's, the age of the shapes the controller solved
from, and the VFP's error against the station's true points while the cable lies still,
before and after the run. With `--pairs P --loads K --out FILE.json` it runs P pairs of
converging runs, our controller and the paper's (`PAPER_CONTROLLER`) in turn, beside K
busy-looping processes, and writes each run's figures and the counts.
"""

import argparse
import contextlib
import dataclasses
import functools
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_image_array, lcmt_scope
from processes import boost_priority
from pydrake.lcm import DrakeLcm

from dlo_drake.io.mcap_reader import read_run

ROOT = Path(__file__).parents[2]
LCM_FILE = ROOT / "diagrams" / "iiwa_lcm.yaml"
CAMERA_CHANNEL, TRUTH_CHANNEL, SHAPE_CHANNEL = "DLO_CAMERA", "DLO_TRUTH", "DLO_POINTS"
CAMERA_RATE = 5.0  # Frames and shapes per second, Hz (camera-shapes --rate, the same).
CLAMP_OFFSET = -0.02  # m: c_1 lies CLAMP_HIDDEN_LENGTH inside the start tool's jaw.
STARTUP_TIMEOUT_S = 60.0  # For a process's first message (it imports pydrake first), s.
FRAMES_FOR_A_SHAPE = 10  # camera-shapes, once up, must publish a shape within this many frames.
STILL_SHAPES = 5  # Shapes compared with the truth while the cable lies still, before and after.
# The VFP's error of a still cable's points, m: mean over the shapes' points, and the largest
# (measured: 1.2 mm mean, 1.2 mm max on the initial I; 2.3 to 2.8 mm mean, 3.1 to 4.7 mm max on
# the final U, the tilted view's bias along a curved cable; in-process, iiwa_camera.yaml's U1
# has 2.8 and 4.7 mm).
STILL_MEAN_TOLERANCE, STILL_MAX_TOLERANCE = 0.005, 0.008
# The shape watchdog (and the oldest shape used) of every run here, s, and camera-shapes'
# --max-age. The default 0.5 s suits a real camera (frames tens of ms old on arrival). The
# shapes carry their frames' capture time (shape_stamps: capture), and these frames come from
# a CPU render at 5 Hz sharing 2 cores with three processes and whatever else runs (the camera
# process at a lower priority than the arms): each is 0.2 to 0.6 s old when it arrives, and on
# a loaded machine frames came over a second apart. The controller predicts the shape now from
# these late ones (docs/method.md 3.5; study shape-latency).
SHAPE_TIMEOUT_S = 2.0
# The status watchdog of every run here, s: the default 0.1 s, and 0.4 s, tripped when the
# machine was loaded (`make stress-test`: four processes beside two busy loops on 2 cores): a
# station that stalls catches up faster than real time, and its statuses, ahead of the
# controller's clock by more than half this, are ignored. The default's own trip is a
# reliability case.
STATUS_TIMEOUT_S = 1.0
# The least fraction of the camera's frames whose shape the controller uses: a frame is lost
# when its VFP fails, or when two arrive within one camera-shapes tick.
SHAPES_PER_FRAME = 0.7
SHAPE_HELD_S = 0.05  # The controller's hold before it exits on a fault (simulation.py), s.


def lcm_url(offset: int) -> str:
    return f"udpm://239.255.76.67:{7900 + (os.getpid() * 7 + offset) % 41}?ttl=0"


@dataclasses.dataclass
class Bus:
    """What the test hears on the bus, kept raw (decoding 400 commands a second as they come
    would take CPU from the three processes): `heard(channel)` decodes it into (arrival s
    monotonic, utime us, payload: the points, the joint positions, or None for a frame)."""

    url: str

    def __post_init__(self):
        self._lcm = DrakeLcm(self.url)
        self._raw: dict[str, list[tuple[float, bytes]]] = {}
        for channel in DECODERS:
            self._raw[channel] = []
            self._lcm.Subscribe(channel, functools.partial(self._on, channel))

    def _on(self, channel, data):
        self._raw[channel].append((time.monotonic(), data))

    def count(self, channel: str) -> int:
        return len(self._raw[channel])

    def heard(self, channel: str) -> list[tuple[float, int, np.ndarray | None]]:
        decode = DECODERS[channel]
        return [(arrival, *decode(data)) for arrival, data in self._raw[channel]]

    def poll(self, seconds: float = 0.0) -> None:
        """Handle what arrived, for about `seconds`."""
        end = time.monotonic() + seconds
        while True:
            self._lcm.HandleSubscriptions(5)
            if time.monotonic() >= end:
                return

    def wait(self, condition, timeout: float, what: str, *processes) -> None:
        """Poll until `condition()`; fail naming `what` (and the processes' logs) otherwise."""
        deadline = time.monotonic() + timeout
        while not condition():
            dead = [p for p in processes if p.process.poll() is not None]
            assert not dead and time.monotonic() < deadline, f"no {what}: " + " ".join(
                p.tail() for p in processes
            )
            self.poll(0.02)


def _frame(data):
    return lcmt_image_array.decode(data).header.utime, None


def _scope(data):
    message = lcmt_scope.decode(data)
    return message.utime, np.array(message.value)


def _command(data):
    message = lcmt_iiwa_command.decode(data)
    return message.utime, np.array(message.joint_position)


DECODERS = {
    CAMERA_CHANNEL: _frame,
    TRUTH_CHANNEL: _scope,
    SHAPE_CHANNEL: _scope,
    "IIWA_COMMAND_LEFT": _command,
    "IIWA_COMMAND_RIGHT": _command,
}


@dataclasses.dataclass
class Process:
    """A `dlo-drake` process, its stdout and stderr in `log`."""

    name: str
    log: Path
    args: tuple

    def __post_init__(self):
        with open(self.log, "w") as stream:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "dlo_drake.cli", *map(str, self.args)],
                cwd=ROOT,
                stdout=stream,
                stderr=subprocess.STDOUT,
                preexec_fn=boost_priority,
            )

    def output(self) -> str:
        return self.log.read_text()

    def tail(self) -> str:
        return f"[{self.name}, exit {self.process.poll()}: {self.output()[-1500:]}]"

    def stop(self, timeout: float = 20.0) -> int:
        """SIGTERM (a clean stop), then SIGKILL if it does not end; the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()


# The VFP settings for the station's rendered frames (README, the camera pipeline's dry run).
RENDERED_VFP = ROOT / "diagrams" / "vfp" / "rendered.yaml"


@dataclasses.dataclass
class Pipeline:
    """The station and camera-shapes, up and publishing shapes, and the bus."""

    bus: Bus
    station: Process
    shapes: Process
    url: str

    def run(self, out: Path, plant_overrides: str = "", controller: str = "") -> Process:
        """The controller on U1, with `STATUS_TIMEOUT_S`, `SHAPE_TIMEOUT_S` and the given
        `!IiwaLcm` fields (YAML flow, e.g. "joint_limit_margin: 0.1") and controller fields
        (e.g. `PAPER_CONTROLLER`)."""
        timeouts = f"status_timeout: {STATUS_TIMEOUT_S}, shape_timeout: {SHAPE_TIMEOUT_S}"
        fields = ", ".join(filter(None, (timeouts, plant_overrides)))
        args = ("run", LCM_FILE, "--scenario", "U1", "--lcm-url", self.url, "--out", out)
        override = f"plant: !IiwaLcm {{{fields}}}" + (
            f", controller: {{{controller}}}" * bool(controller)
        )
        return Process("run", out / "run.log", (*args, "--quiet", "--override", f"{{{override}}}"))


@contextlib.contextmanager
def camera_pipeline(out: Path, offset: int):
    """Start the fake station with its camera, then camera-shapes on its frames; yield once
    shapes arrive and `STILL_SHAPES` of them were heard; SIGTERM both at the end."""
    url = lcm_url(offset)
    bus = Bus(url)
    calibration = out / "camera.yaml"
    station = Process(
        "fake-station",
        out / "station.log",
        (
            "fake-station",
            LCM_FILE,
            "--scenario",
            "U1",
            "--lcm-url",
            url,
            "--camera",
            "--camera-rate",
            CAMERA_RATE,
            "--camera-calibration",
            calibration,
            "--truth-channel",
            TRUTH_CHANNEL,
        ),
    )
    processes = [station]
    try:
        # The calibration is written before the station says it runs.
        bus.wait(lambda: "fake station on" in station.output(), STARTUP_TIMEOUT_S, "start", station)
        shapes = Process(
            "camera-shapes",
            out / "shapes.log",
            (
                "camera-shapes",
                LCM_FILE,
                "--scenario",
                "U1",
                "--lcm-url",
                url,
                "--source",
                f"lcm:{CAMERA_CHANNEL}",
                "--calibration",
                calibration,
                "--clamp-offset",
                CLAMP_OFFSET,
                "--config",
                RENDERED_VFP,
                "--rate",
                CAMERA_RATE,
                "--max-age",
                SHAPE_TIMEOUT_S,
            ),
        )
        processes.append(shapes)
        bus.wait(lambda: "shapes from" in shapes.output(), STARTUP_TIMEOUT_S, "start", shapes)
        bus.wait(lambda: bus.count(CAMERA_CHANNEL), STARTUP_TIMEOUT_S, "frame", station)
        frames_then = bus.count(CAMERA_CHANNEL)
        bus.wait(
            lambda: (
                bus.count(SHAPE_CHANNEL)
                or bus.count(CAMERA_CHANNEL) > frames_then + FRAMES_FOR_A_SHAPE
            ),
            STARTUP_TIMEOUT_S,
            "frames",
            station,
            shapes,
        )
        assert bus.count(SHAPE_CHANNEL), f"no shape of {FRAMES_FOR_A_SHAPE} frames: " + (
            shapes.tail()
        )
        bus.wait(lambda: bus.count(SHAPE_CHANNEL) >= STILL_SHAPES, 10.0, "shapes", shapes)
        yield Pipeline(bus, station, shapes, url)
    finally:
        for process in reversed(processes):
            process.stop()


def still_errors(bus: Bus, since: float, until: float) -> np.ndarray:
    """Per shape heard in [since, until] (arrival s), the distance of each point to the true
    points the station last published, (shapes, N) in m: the cable must lie still then."""
    truth = bus.heard(TRUTH_CHANNEL)[-1][2].reshape(-1, 2)
    shapes = [
        points for arrival, _, points in bus.heard(SHAPE_CHANNEL) if since <= arrival <= until
    ]
    return np.array([np.linalg.norm(points.reshape(-1, 2) - truth, axis=1) for points in shapes])


def frame_to_shape_latency(bus: Bus) -> np.ndarray:
    """For each shape, s from the arrival of the newest frame before it to its own arrival."""
    frames = np.array([arrival for arrival, _, _ in bus.heard(CAMERA_CHANNEL)])
    return np.array(
        [
            arrival - frames[frames < arrival][-1]
            for arrival, _, _ in bus.heard(SHAPE_CHANNEL)
            if np.any(frames < arrival)
        ]
    )


def clean_exit(process: Process, code: int) -> None:
    assert process.stop() == code, process.tail()
    assert "Traceback" not in process.output(), process.tail()


def converging_run(out: Path, offset: int, controller: str = "") -> dict:
    """One U1 run through the camera pipeline, with the given controller fields; its figures
    (see the module docstring)."""
    with camera_pipeline(out, offset) as pipeline:
        bus = pipeline.bus
        before = still_errors(bus, 0.0, time.monotonic())
        run = pipeline.run(out, controller=controller)
        bus.wait(lambda: run.process.poll() is not None, 300.0, "end of the run", run)
        bus.poll(0.5)  # The arms come to rest on the last command.
        rested, count = time.monotonic(), bus.count(SHAPE_CHANNEL)
        bus.wait(lambda: bus.count(SHAPE_CHANNEL) >= count + STILL_SHAPES, 10.0, "shapes")
        after = still_errors(bus, rested, time.monotonic())
        latency = frame_to_shape_latency(bus)
        clean_exit(run, 0)
        clean_exit(pipeline.shapes, 0)
        clean_exit(pipeline.station, 0)
    summary = json.loads((out / "summary.json").read_text())
    station_line = pipeline.station.output()
    pace = float(re.search(r"\(([\d.]+) x real time\)", station_line).group(1))
    camera = re.search(
        r"camera: (\d+) frames .*\(([\d.]+) Hz\).*mean (\d+) ms, max (\d+)", station_line
    )
    shapes_used = summary["lcm_links"][SHAPE_CHANNEL]["used"]
    ages = [metrics["shape_age_s"] for metrics in read_run(out / "run.mcap").metrics]
    return {
        "summary": summary,
        "station_realtime_factor": pace,
        "camera_frames": int(camera.group(1)),
        "camera_rate_hz": float(camera.group(2)),
        "render_mean_ms": int(camera.group(3)),
        "render_max_ms": int(camera.group(4)),
        "shapes_used_per_s": shapes_used / summary["simulated_time_s"],
        "frame_to_shape_ms": np.percentile(latency, [50, 90, 100]) * 1e3,
        "shape_age_s_p50_p90_max": np.percentile(ages, [50, 90, 100]),
        "still_before": before,
        "still_after": after,
    }


@pytest.mark.slow
def test_u1_converges_through_the_station_camera(tmp_path):
    """The controller converges U1 on the camera's shapes alone, using a shape of most frames
    the camera sent (SHAPES_PER_FRAME: one shape goes out per frame, at the rate a loaded
    machine renders them, not at CAMERA_RATE); the shapes of the still cable, before and
    after, lie within the stated tolerance of the station's true points; every process exits
    cleanly."""
    figures = converging_run(tmp_path, 0)
    summary = figures["summary"]
    assert summary["converged"], summary["reason"]
    assert figures["shapes_used_per_s"] > SHAPES_PER_FRAME * figures["camera_rate_hz"]
    for errors in (figures["still_before"], figures["still_after"]):
        assert len(errors) >= STILL_SHAPES
        assert errors.mean() < STILL_MEAN_TOLERANCE and errors.max() < STILL_MAX_TOLERANCE


@pytest.mark.slow
def test_a_dead_camera_process_trips_the_shape_watchdog_and_the_arms_hold(tmp_path):
    """camera-shapes killed mid-run (SIGKILL): the controller exits 3 (after the last shape,
    SHAPE_TIMEOUT_S of watchdog, then the summary and the log: a few seconds on a loaded
    machine), its summary's fault names DLO_POINTS, and every command from the trip on holds
    the joints where they were."""
    with camera_pipeline(tmp_path, 1) as pipeline:
        bus = pipeline.bus
        run = pipeline.run(tmp_path)
        bus.wait(lambda: bus.count("IIWA_COMMAND_LEFT"), STARTUP_TIMEOUT_S, "command", run)
        bus.poll(3.0)
        assert run.process.poll() is None, run.tail()
        pipeline.shapes.process.kill()
        killed = time.monotonic()
        bus.wait(lambda: run.process.poll() is not None, 10.0, "end of the run", run)
        stopped_after = time.monotonic() - killed
        bus.poll(0.3)  # The last commands in flight.
        assert run.process.returncode == 3, run.tail()
        assert SHAPE_CHANNEL in run.output()
        assert stopped_after < SHAPE_TIMEOUT_S + 10.0
        clean_exit(pipeline.station, 0)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "fault" and SHAPE_CHANNEL in summary["reason"]
    trip_utime = (summary["simulated_time_s"] - SHAPE_HELD_S) * 1e6
    for side in ("LEFT", "RIGHT"):
        held = np.array(
            [q for _, utime, q in bus.heard(f"IIWA_COMMAND_{side}") if utime >= trip_utime]
        )
        assert len(held) >= 5, side
        assert np.all(held == held[0]), side


@pytest.mark.slow
def test_every_process_stops_cleanly_on_sigterm(tmp_path):
    """SIGTERM mid-run: the controller exits 130 with its summary written (interrupted), then
    camera-shapes and the station exit 0, with no traceback anywhere."""
    with camera_pipeline(tmp_path, 2) as pipeline:
        bus = pipeline.bus
        run = pipeline.run(tmp_path)
        bus.wait(lambda: bus.count("IIWA_COMMAND_LEFT"), STARTUP_TIMEOUT_S, "command", run)
        bus.poll(1.0)
        clean_exit(run, 130)
        clean_exit(pipeline.shapes, 0)
        clean_exit(pipeline.station, 0)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "interrupted"
    assert "shapes published" in pipeline.shapes.output()
    assert "x real time" in pipeline.station.output()


# The paper's controller: the shape used as it is, no online Jacobian correction.
PAPER_CONTROLLER = "compensate_latency: false, broyden_rate: 0.0"


def printable(figures: dict) -> dict:
    """The figures of a converging run as JSON values (the still cable's errors in mm)."""
    summary = figures["summary"]
    row = {
        "outcome": summary["outcome"],
        "iterations": summary["iterations"],
        "e_mean_mm": round(summary["e_mean_m"] * 1e3, 2),
    }
    for key, value in figures.items():
        if key.startswith("still_"):
            row[f"{key}_mean_max_mm"] = [round(value.mean() * 1e3, 2), round(value.max() * 1e3, 2)]
        elif key != "summary":
            row[key] = np.round(value, 3).tolist() if isinstance(value, np.ndarray) else value
    return row


def paired_runs(pairs: int, loads: int) -> dict:
    """`pairs` converging runs of our controller and of the paper's, in turn, beside `loads`
    busy loops: each run's figures (or why it failed) and the counts."""
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(loads)]
    rows = []
    try:
        for index in range(2 * pairs):
            name, fields = ("ours", "") if index % 2 == 0 else ("paper", PAPER_CONTROLLER)
            with tempfile.TemporaryDirectory() as directory:
                try:
                    row = printable(converging_run(Path(directory), 30 + index, fields))
                except AssertionError as error:
                    row = {"outcome": "test failed", "reason": str(error)[:800]}
            rows.append({"run": index, "controller": name, **row})
            print(json.dumps(rows[-1]), flush=True)
    finally:
        for process in busy:
            process.kill()
    counts = {
        name: {
            "runs": sum(row["controller"] == name for row in rows),
            "converged": sum(
                row["controller"] == name and row["outcome"] == "converged" for row in rows
            ),
            "iterations": [row.get("iterations") for row in rows if row["controller"] == name],
        }
        for name in ("ours", "paper")
    }
    return {"loads": loads, "counts": counts, "runs": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=0, help="pairs of runs, ours and the paper's")
    parser.add_argument("--loads", type=int, default=0, help="busy-looping processes beside them")
    parser.add_argument("--out", type=Path, help="the results JSON (with --pairs)")
    args = parser.parse_args()
    if args.pairs > 0:
        result = paired_runs(args.pairs, args.loads)
        if args.out is not None:
            args.out.write_text(json.dumps(result, indent=1) + "\n")
        print(json.dumps(result["counts"]))
        return
    with tempfile.TemporaryDirectory() as directory:
        print(json.dumps(printable(converging_run(Path(directory), 30)), indent=1))


if __name__ == "__main__":
    main()
