"""The LCM loop's timing against the fake station, on loopback udpm (ttl=0, a free port).

Two runs of the scenario, each with the fake station and the controller in processes of their
own and a passive listener (this process) on the same bus:

1. timing: the controller runs in a child process (this script with `--controller`) that
   keeps its interface's `CommandTimingRecorder` (dlo_drake/hardware/command_timing.py): for
   each command, when it went out and the utime of the status it was computed from. Per arm:
   - status age: the listener's arrival of each command minus its arrival of the status
     (matched by utime) behind it, p50 / p99 / max; and the same inside the controller (the
     publish minus when its LCM handler got that status);
   - command period jitter: the intervals between consecutive commands on the wire;
   - gripper step delay: from the first command computed from a nonzero gripper velocity
     after a zero one (a step from rest: in a run, its start) to the first command, and the
     first status, whose joints are more than `--threshold` rad from the measured ones before;
   - the largest joint step between consecutive commands / (velocity limit x 5 ms).
2. stop: `dlo-drake run` against a station killed `--kill-after` s after the first command:
   the time from its last status to the controller's last command and to the controller's exit.

Writes benchmarks/lcm_timing.json and .md (`--out`):

    .venv/bin/python benchmarks/lcm_loop.py [--scenario U1] [--kill-after 5] [--out PATH]
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

ROOT = Path(__file__).resolve().parents[1]
LCM_FILE = ROOT / "diagrams" / "iiwa_lcm.yaml"
VELOCITY_LIMITS = np.array([1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619])
PERIOD = 0.005
SIDES = ("LEFT", "RIGHT")
COMMAND = [sys.executable, "-m", "dlo_drake.cli"]


def free_port() -> int:
    """A UDP port nothing on this host is bound to now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("", 0))
        return probe.getsockname()[1]


class Listener:
    """Every status and command of both arms on the bus, with when it arrived here
    (time.monotonic(), s: the same clock in every process of this host)."""

    def __init__(self, url: str):
        self._lcm = DrakeLcm(url)
        self.status = {side: [] for side in SIDES}  # (arrival, utime, q)
        self.command = {side: [] for side in SIDES}  # (arrival, utime, q)
        for side in SIDES:
            self._lcm.Subscribe(f"IIWA_STATUS_{side}", lambda data, s=side: self._status(s, data))
            self._lcm.Subscribe(f"IIWA_COMMAND_{side}", lambda data, s=side: self._command(s, data))
        self._stop = threading.Event()
        self._pump = threading.Thread(target=self._run, daemon=True)
        self._pump.start()

    def _status(self, side, data):
        now = time.monotonic()
        message = lcmt_iiwa_status.decode(data)
        self.status[side].append((now, message.utime, np.array(message.joint_position_measured)))

    def _command(self, side, data):
        now = time.monotonic()
        message = lcmt_iiwa_command.decode(data)
        self.command[side].append((now, message.utime, np.array(message.joint_position)))

    def _run(self):
        while not self._stop.is_set():
            self._lcm.HandleSubscriptions(5)

    def close(self):
        self._stop.set()
        self._pump.join()

    def arrays(self, kind: str, side: str):
        """(arrival (n,), utime (n,), q (n, 7)) of one channel."""
        rows = getattr(self, kind)[side]
        if not rows:
            return np.zeros(0), np.zeros(0), np.zeros((0, 7))
        return (
            np.array([r[0] for r in rows]),
            np.array([r[1] for r in rows], dtype=np.int64),
            np.array([r[2] for r in rows]),
        )


def stats_ms(values) -> dict:
    """p50, p99, max (and the count) of durations given in s, in ms."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return {"n": 0}
    return {
        "n": int(len(values)),
        "p50_ms": float(np.percentile(values, 50) * 1e3),
        "p99_ms": float(np.percentile(values, 99) * 1e3),
        "max_ms": float(values.max() * 1e3),
    }


def status_ages(samples, columns, listener, side) -> dict:
    """The age of the status behind each command, on the wire and inside the controller."""
    channel = f"IIWA_STATUS_{side}"
    wall = samples[:, columns.index("wall_s")]
    diagram_us = samples[:, columns.index("time_s")] * 1e6
    received = samples[:, columns.index(f"{channel}.received_by_s")]
    utime = samples[:, columns.index(f"{channel}.utime_us")]
    status_at, status_utime, _ = listener.arrays("status", side)
    command_at, command_utime, _ = listener.arrays("command", side)
    status_arrival = dict(zip(status_utime.tolist(), status_at.tolist(), strict=True))
    # A command's utime is its diagram time (IiwaCommandSender), truncated to us.
    command_arrival = dict(zip(command_utime.tolist(), command_at.tolist(), strict=True))
    wire_age, offset = [], []
    for at_us, wall_s, used_us in zip(diagram_us, wall, utime, strict=True):
        sent = next(
            (command_arrival[k] for k in (round(at_us), round(at_us) - 1) if k in command_arrival),
            None,
        )
        if sent is None or not np.isfinite(used_us):
            continue
        offset.append(sent - wall_s)
        if int(used_us) in status_arrival:
            wire_age.append(sent - status_arrival[int(used_us)])
    used = np.unique(utime[np.isfinite(utime)])
    sent = (status_at >= wall[0]) & (status_at <= wall[-1])
    return {
        "commands_recorded": int(len(wall)),
        "commands_matched_on_wire": len(offset),
        "wire": stats_ms(wire_age),
        "in_controller": stats_ms((wall - received)[np.isfinite(received)]),
        "record_to_wire_offset": stats_ms(offset),
        "statuses_on_wire": int(sent.sum()),
        "statuses_behind_commands": int(len(used)),
    }


def jitter(listener, side) -> dict:
    """The intervals between consecutive commands on the wire, ms."""
    command_at, _, q = listener.arrays("command", side)
    intervals = np.diff(command_at)
    steps = np.abs(np.diff(q, axis=0)) / (VELOCITY_LIMITS * PERIOD)
    return {
        "commands": int(len(command_at)),
        "rate_hz": float((len(command_at) - 1) / (command_at[-1] - command_at[0])),
        "interval_p1_ms": float(np.percentile(intervals, 1) * 1e3),
        "interval_p50_ms": float(np.percentile(intervals, 50) * 1e3),
        "interval_p99_ms": float(np.percentile(intervals, 99) * 1e3),
        "interval_max_ms": float(intervals.max() * 1e3),
        "interval_std_ms": float(intervals.std() * 1e3),
        "intervals_over_1.5_periods": int((intervals > 1.5 * PERIOD).sum()),
        "max_joint_step_over_limit": float(steps.max()) if len(steps) else float("nan"),
    }


def gripper_steps(samples, columns, listener, side, gripper, threshold) -> list[dict]:
    """For each step from rest in gripper `gripper`'s commanded velocity (the first command
    computed from a nonzero velocity after a zero one, or the run's first command): the delay
    to the first command on the wire, and to the first status, whose joints are more than
    `threshold` rad from the measured ones of the last status before the step."""
    moving = samples[:, columns.index(f"gripper{gripper}_moving")]
    wall = samples[:, columns.index("wall_s")]
    starts = np.flatnonzero((moving == 1.0) & (np.concatenate([[0.0], moving[:-1]]) == 0.0))
    status_at, _, status_q = listener.arrays("status", side)
    command_at, _, command_q = listener.arrays("command", side)
    out = []
    for row in starts:
        origin = wall[row]
        before = np.flatnonzero(status_at < origin)
        if not len(before):
            continue
        rest = status_q[before[-1]]
        event = {"origin_row": int(row), "origin_wall_s": float(origin)}
        for key, at, q in (
            ("to_command_motion_ms", command_at, command_q),
            ("to_measured_motion_ms", status_at, status_q),
        ):
            moved = np.flatnonzero(
                (at > origin - PERIOD / 2) & (np.abs(q - rest).max(axis=1) > threshold)
            )
            event[key] = float((at[moved[0]] - origin) * 1e3) if len(moved) else None
        out.append(event)
    return out


def start_station(url: str, scenario: str, log_file, listener: Listener) -> subprocess.Popen:
    """The fake station, once both arms' statuses are heard (so that the controller's
    start-up timeout does not count the station's own start-up)."""
    station = subprocess.Popen(
        [*COMMAND, "fake-station", str(LCM_FILE), "--scenario", scenario, "--lcm-url", url],
        stdout=log_file,
        stderr=log_file,
        cwd=ROOT,
    )
    deadline = time.monotonic() + 120.0
    while not all(listener.status[side] for side in SIDES):
        if station.poll() is not None or time.monotonic() > deadline:
            station.kill()
            raise SystemExit(f"lcm_loop: the fake station did not start (see {log_file.name})")
        time.sleep(0.05)
    return station


def timing_run(args, work: Path) -> dict:
    """Run 1 (see the module docstring)."""
    url = f"udpm://239.255.76.67:{free_port()}?ttl=0"
    listener = Listener(url)
    with open(work / "station_timing.log", "w") as station_log:
        station = start_station(url, args.scenario, station_log, listener)
        try:
            child = subprocess.run(
                [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--controller",
                    str(work / "timing.npz"),
                    "--scenario",
                    args.scenario,
                    "--lcm-url",
                    url,
                ],
                capture_output=True,
                text=True,
                timeout=args.timeout,
                cwd=ROOT,
            )
        finally:
            station.terminate()
            station.wait(10)
            listener.close()
    if child.returncode != 0:
        raise SystemExit(f"lcm_loop: the controller failed ({child.returncode}):\n{child.stderr}")
    recorded = np.load(work / "timing.npz")
    samples, columns = recorded["samples"], [str(c) for c in recorded["columns"]]
    summary = json.loads(child.stdout.strip().splitlines()[-1])
    arms = {}
    for gripper, side in enumerate(SIDES, start=1):
        arms[side] = {
            "status_age": status_ages(samples, columns, listener, side),
            "command_period": jitter(listener, side),
            "gripper_steps": gripper_steps(
                samples, columns, listener, side, gripper, args.threshold
            ),
        }
    return {"url": url, "run": summary, "arms": arms}


def stop_run(args, work: Path) -> dict:
    """Run 2 (see the module docstring)."""
    url = f"udpm://239.255.76.67:{free_port()}?ttl=0"
    listener = Listener(url)
    with open(work / "station_stop.log", "w") as station_log:
        station = start_station(url, args.scenario, station_log, listener)
        run = subprocess.Popen(
            [
                *COMMAND,
                "run",
                str(LCM_FILE),
                "--scenario",
                args.scenario,
                "--lcm-url",
                url,
                "--out",
                str(work / "stop_run"),
                "--quiet",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        killed_at = None
        deadline = time.monotonic() + args.timeout
        while run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
            started = listener.command["LEFT"]
            if killed_at is None and started and time.monotonic() - started[0][0] > args.kill_after:
                station.kill()
                killed_at = time.monotonic()
        exited_at = time.monotonic()
        if run.poll() is None:
            run.kill()
        station.kill()
        station.wait(10)
        listener.close()
    stderr = (run.stderr.read().strip().splitlines() or [""])[-1]
    result = {"url": url, "killed_after_s": args.kill_after, "exit_code": run.returncode}
    result["controller_message"] = stderr
    if killed_at is None:  # The run ended (or tripped) before the station was killed.
        result["killed"] = False
        return result
    last_status = max(listener.status[side][-1][0] for side in SIDES)
    last_command = max(listener.command[side][-1][0] for side in SIDES)
    result.update(
        killed=True,
        last_status_to_last_command_ms=(last_command - last_status) * 1e3,
        last_status_to_exit_ms=(exited_at - last_status) * 1e3,
    )
    return result


def controller(args) -> None:
    """`--controller OUT`: run the scenario's controller and save its command timing."""
    sys.path.insert(0, str(ROOT))  # The package beside this script, as `-m dlo_drake.cli`.
    import dlo_drake.diagram.plants as plants
    from dlo_drake.scenario import load_scenario
    from dlo_drake.simulation import run

    made = []

    class Recorded(plants.IiwaLcmInterface):  # Keeps the interface to read its recorder.
        def __init__(self, *positional, **named):
            super().__init__(*positional, **named)
            made.append(self)

    plants.IiwaLcmInterface = Recorded
    scenario = load_scenario(LCM_FILE, args.scenario)
    scenario.plant_lcm_bus().lcm_url = args.lcm_url
    with tempfile.TemporaryDirectory() as out_dir:
        summary = run(scenario, name=args.scenario, out_dir=Path(out_dir)).summary
    recorder = made[0].command_timing
    np.savez(args.controller, samples=recorder.samples(), columns=recorder.columns())
    keys = ("outcome", "iterations", "e_mean_m", "wall_time_s")
    print(json.dumps({key: summary.to_dict()[key] for key in keys}))


def git_head() -> str:
    result = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    )
    return result.stdout.strip()


def markdown(result: dict) -> str:
    meta, timing = result["meta"], result["timing"]
    run = timing["run"]
    lines = [
        "# LCM loop timing against the fake station",
        "",
        f"Written by `benchmarks/lcm_loop.py` on {meta['date']} (git {meta['git_head']}): "
        f"{meta['scenario']} on {timing['url']}, load average (1 min) {meta['load_start']:.1f} "
        f"at the start and {meta['load_end']:.1f} at the end on {meta['cpus']} CPUs. The run: "
        f"{run['outcome']} in {run['iterations']} iterations, e_mean "
        f"{run['e_mean_m'] * 1e3:.2f} mm. Times in ms.",
        "",
        "Age of the status behind each command: on the wire (the listener's arrival of the "
        "command minus that of the status with the utime the controller used) and in the "
        "controller (its publish minus when its LCM handler got the status).",
        "",
        "| arm | commands | wire p50 | p99 | max | controller p50 | p99 | max "
        "| statuses behind commands / sent |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for side, arm in timing["arms"].items():
        age = arm["status_age"]
        wire, inside = age["wire"], age["in_controller"]
        lines.append(
            f"| {side} | {age['commands_matched_on_wire']} | {wire['p50_ms']:.2f} | "
            f"{wire['p99_ms']:.2f} | {wire['max_ms']:.2f} | {inside['p50_ms']:.2f} | "
            f"{inside['p99_ms']:.2f} | {inside['max_ms']:.2f} | "
            f"{age['statuses_behind_commands']} / {age['statuses_on_wire']} |"
        )
    offsets = [arm["status_age"]["record_to_wire_offset"] for arm in timing["arms"].values()]
    lines += [
        "",
        "From the recorder's time of a command to its arrival at the listener: p50 "
        + ", ".join(f"{o['p50_ms']:.2f}" for o in offsets)
        + " ms, p99 "
        + ", ".join(f"{o['p99_ms']:.2f}" for o in offsets)
        + " ms (left, right arm); the commands counted are those heard on the wire.",
    ]
    lines += [
        "",
        "Command period on the wire (intervals between consecutive commands):",
        "",
        "| arm | commands/s | p1 | p50 | p99 | max | std | over 1.5 periods "
        "| max joint step / limit |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for side, arm in timing["arms"].items():
        c = arm["command_period"]
        lines.append(
            f"| {side} | {c['rate_hz']:.1f} | {c['interval_p1_ms']:.2f} | "
            f"{c['interval_p50_ms']:.2f} | {c['interval_p99_ms']:.2f} | "
            f"{c['interval_max_ms']:.2f} | {c['interval_std_ms']:.2f} | "
            f"{c['intervals_over_1.5_periods']} | {c['max_joint_step_over_limit']:.3f} |"
        )
    lines += [
        "",
        "Gripper step from rest: from the first command computed from a nonzero gripper "
        "velocity (after a zero one, or the run's first) to the first command on the wire and to "
        "the first status whose joints are more than "
        f"{meta['threshold_rad']:g} rad from the measured ones before the step (the station's "
        "simulated arms: the delay of the fake station, not of real iiwas):",
        "",
        "| arm | step | to commanded joint motion | to measured joint motion |",
        "|---|---|---|---|",
    ]

    def ms(value):
        return "none" if value is None else f"{value:.1f}"

    for side, arm in timing["arms"].items():
        for index, step in enumerate(arm["gripper_steps"], start=1):
            lines.append(
                f"| {side} | {index} | {ms(step['to_command_motion_ms'])} | "
                f"{ms(step['to_measured_motion_ms'])} |"
            )
    stop = result.get("stop")
    if stop and stop["killed"]:
        lines += [
            "",
            f"Station killed {stop['killed_after_s']:g} s after the first command: its last "
            f"status -> the controller's last command {stop['last_status_to_last_command_ms']:.0f}"
            f" ms, -> the controller's exit {stop['last_status_to_exit_ms']:.0f} ms (exit code "
            f"{stop['exit_code']}: {stop['controller_message']}).",
        ]
    elif stop:
        lines += [
            "",
            f"The stop run ended before the station was killed ({stop['killed_after_s']:g} s "
            f"after the first command): exit code {stop['exit_code']}, "
            f"{stop['controller_message'] or 'no message'}.",
        ]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="U1")
    parser.add_argument(
        "--kill-after",
        type=float,
        default=5.0,
        help="run 2 kills the station this many s after the first command (0: no run 2)",
    )
    parser.add_argument("--threshold", type=float, default=1e-4, help="measured joint motion, rad")
    parser.add_argument("--timeout", type=float, default=240.0, help="per run, s")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "lcm_timing.json")
    parser.add_argument("--controller", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--lcm-url", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.controller is not None:
        controller(args)
        return
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as directory:
        work = Path(directory)
        result = {"timing": timing_run(args, work)}
        if args.kill_after > 0:
            result["stop"] = stop_run(args, work)
    result["meta"] = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "git_head": git_head(),
        "scenario": args.scenario,
        "threshold_rad": args.threshold,
        "period_s": PERIOD,
        "load_start": load_start,
        "load_end": os.getloadavg()[0],
        "cpus": os.cpu_count(),
    }
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    args.out.with_suffix(".md").write_text(markdown(result))
    print(markdown(result))


if __name__ == "__main__":
    main()
