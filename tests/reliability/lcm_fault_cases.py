"""LCM link faults between the (fake) arms and the controller, in the real two-process loop,
and what the controller must do. Shared by tests/reliability/test_lcm_faults.py and make_table.py.

    fake station (bus A) ──status, shape──▶ dlo-drake lcm-relay (faults) ──▶ controller (bus B)
    fake station (bus A) ◀────────────── commands, unchanged ────────────── controller (bus B)

The relay (dlo_drake/hardware/link_faults.py) injects each case's faults on the status
channels, over udpm with ttl=0 (every packet stays on this host), a bus per process pair. The
controller (U1) must ride through a transient fault (no watchdog trip for RIDE_SECONDS after its
first command, then SIGTERM; the bad messages ignored) or trip on a sustained one (exit 3, the
commands held, the reason naming the channel and what was wrong). In every case no command the
station received leaves the joint or speed limits, and the log and summary are whole. One
station serves every case; `lcm_fault_rows(tmp_dir)` gives one table row per case.
"""

import contextlib
import dataclasses
import functools
import json
import re
import time
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_command
from lcm_ports import free_udpm_url
from processes import dlo_drake_process, stop_process
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import MultibodyPlant

from dlo_drake.io.mcap_log import read_run
from dlo_drake.plants.arm_rig import arm_models, load_directives
from dlo_drake.scenario import IiwaLcm

ROOT = Path(__file__).parents[2]
LCM_FILE = ROOT / "diagrams" / "iiwa_lcm.yaml"
SIDES = ("LEFT", "RIGHT")  # Gripper 1 is the left arm.
RIDE_SECONDS = 3.0  # A transient fault's run goes on this long after the first command, s.
TRIP_WITHIN = 3.0  # A sustained fault (from 1 s) must stop the run by 1 s + this, s.
STARTUP_TIMEOUT = 60.0  # For the station's first status and the controller's first command, s.
SPEED_FRACTION = 0.9  # JointCommandSafety's bound: joint steps within 90 % of the limits.
STATUS = "[IIWA_STATUS_LEFT, IIWA_STATUS_RIGHT]"  # The channels most faults act on.


@dataclasses.dataclass(frozen=True)
class LcmFaultCase:
    """One case.

    Attributes:
        name: a short identifier.
        fault: the injected fault, for people.
        faults: the relay's --fault mappings.
        trips: True when the watchdog must stop the run, False when the run must ride through.
        reason: what the fault reason must contain (trips only).
        ignored: kinds of problem the controller must report ignoring (message_stream.Problem).
        start_on_command: fault times count from the first command (a fault mid-run) rather
            than from the relay's start (a fault from start-up on).
    """

    name: str
    fault: str
    faults: tuple[str, ...]
    trips: bool = False
    reason: tuple[str, ...] = ()
    ignored: tuple[str, ...] = ()
    start_on_command: bool = False

    @property
    def expected(self) -> str:
        if self.trips:
            return f"watchdog trips: exit 3, hold, reason names {' and '.join(self.reason)}"
        ignored = f", {' and '.join(self.ignored)} ignored" if self.ignored else ""
        return f"rides through: no fault{ignored}"


CASES = [
    LcmFaultCase(
        "status_drop_5",
        "5 % of the status messages dropped",
        (f"{{kind: drop, fraction: 0.05, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_drop_20",
        "20 % of the status messages dropped",
        (f"{{kind: drop, fraction: 0.2, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_delay_50ms",
        "every status 50 ms late",
        (f"{{kind: delay, delay: 0.05, channels: {STATUS}}}",),
    ),
    LcmFaultCase(
        "status_duplicates",
        "20 % of the statuses sent twice, the copy 2 ms later",
        (f"{{kind: duplicate, fraction: 0.2, delay: 0.002, channels: {STATUS}}}",),
        ignored=("duplicate",),
    ),
    LcmFaultCase(
        "status_out_of_order",
        "20 % of the statuses swapped with the next one (sent 2 ms after it)",
        (f"{{kind: reorder, fraction: 0.2, delay: 0.002, channels: {STATUS}}}",),
        ignored=("out of order",),
    ),
    LcmFaultCase(
        "status_corrupted_bytes",
        "10 % of the statuses with 4 random bytes flipped, 5 % truncated",
        (
            f"{{kind: corrupt, fraction: 0.1, num_bytes: 4, channels: {STATUS}}}",
            f"{{kind: truncate, fraction: 0.05, channels: {STATUS}}}",
        ),
        ignored=("does not decode",),
    ),
    LcmFaultCase(
        "num_joints_transient",
        "10 % of the statuses rewritten to 6 joints",
        (f"{{kind: num_joints, num_joints: 6, fraction: 0.1, channels: {STATUS}}}",),
        ignored=("wrong size",),
    ),
    LcmFaultCase(
        "num_joints_sustained",
        "every left status rewritten to 6 joints from 1 s into the run",
        ("{kind: num_joints, num_joints: 6, start: 1.0, channels: [IIWA_STATUS_LEFT]}",),
        trips=True,
        reason=("IIWA_STATUS_LEFT", "num_joints 6, expected 7"),
        start_on_command=True,
    ),
    LcmFaultCase(
        "right_arm_silent",
        "no right status from 1 s into the run",
        ("{kind: drop, start: 1.0, channels: [IIWA_STATUS_RIGHT]}",),
        trips=True,
        reason=("IIWA_STATUS_RIGHT", "nothing arrived since"),
        start_on_command=True,
    ),
]


def lcm_url() -> str:
    """A free loopback LCM URL (its own multicast group) for one case's processes."""
    return free_udpm_url("239.255.76.68")


@contextlib.contextmanager
def fake_station(url: str, log: Path):
    """A fake station (U1) on `url`, once its status is heard."""
    station = dlo_drake_process(
        "fake-station", LCM_FILE, "--scenario", "U1", "--lcm-url", url, log=log
    )
    try:
        heard = []
        bus = DrakeLcm(url)
        bus.Subscribe("IIWA_STATUS_LEFT", heard.append)
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not heard and station.poll() is None and time.monotonic() < deadline:
            bus.HandleSubscriptions(50)
        assert heard, f"the fake station did not start: {log.read_text()[-2000:]}"
        yield url
    finally:
        stop_process(station)


@functools.cache
def joint_limits() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per side: the commands' position bounds (the limits less the margin) and the velocity
    limits, rad and rad/s, from the arms' model."""
    config = IiwaLcm()
    plant = MultibodyPlant(0.0)
    load_directives(plant, config.directives)
    limits = {}
    for side, arm in zip(SIDES, arm_models(plant), strict=True):
        model = arm.controller_plant
        limits[side] = (
            model.GetPositionLowerLimits() + config.joint_limit_margin,
            model.GetPositionUpperLimits() - config.joint_limit_margin,
            model.GetVelocityUpperLimits(),
        )
    return limits


class CommandListener:
    """The commands the station receives, per side: wall time (s), utime (us), positions."""

    def __init__(self, url: str):
        self._bus = DrakeLcm(url)
        self.commands: dict[str, list[tuple[float, int, list[float]]]] = {s: [] for s in SIDES}
        for side in SIDES:  # One subscription per channel: each keeps one pending message.
            self._bus.Subscribe(f"IIWA_COMMAND_{side}", functools.partial(self._on, side))

    def _on(self, side: str, data: bytes) -> None:
        message = lcmt_iiwa_command.decode(data)
        self.commands[side].append((time.time(), message.utime, list(message.joint_position)))

    def poll(self) -> None:
        self._bus.HandleSubscriptions(1)

    def first_at(self) -> float | None:
        times = [rows[0][0] for rows in self.commands.values() if rows]
        return min(times) if times else None


@dataclasses.dataclass
class Observation:
    """What one case's run did."""

    exit_code: int
    output: str  # The controller's stderr and stdout.
    summary: dict | None
    log_samples: int | None  # Samples in run.mcap, None when it does not open.
    log_error: str
    commands: dict[str, list[tuple[float, int, list[float]]]]
    relay: dict  # The relay's stats (link_faults.FaultRelay.stats).
    ran_for: float  # From the first command to the controller's exit, s.


def run_case(case: LcmFaultCase, station_url: str, out: Path, offset: int) -> Observation:
    """Run `case` against the station on `station_url`: relay and controller on a bus of
    their own (a free port; `offset` seeds the relay's faults), the run's files in `out`."""
    out.mkdir(parents=True, exist_ok=True)
    controller_url = lcm_url()
    listener = CommandListener(station_url)
    relay_args = ["--station-url", station_url, "--controller-url", controller_url]
    relay_args += ["--stats", out / "relay.json", "--seed", str(offset)]
    for fault in case.faults:
        relay_args += ["--fault", fault]
    if case.start_on_command:
        relay_args += ["--start-on", "IIWA_COMMAND_LEFT"]
    relay = dlo_drake_process("lcm-relay", *relay_args, log=out / "relay.log")
    run = dlo_drake_process(
        "run",
        LCM_FILE,
        "--scenario",
        "U1",
        "--lcm-url",
        controller_url,
        "--out",
        out,
        "--quiet",
        log=out / "run.log",
    )
    started = time.monotonic()
    first = None
    try:
        limit = 1.0 + TRIP_WITHIN if case.trips else RIDE_SECONDS
        while run.poll() is None:
            listener.poll()
            if first is None and listener.first_at() is not None:
                first = time.monotonic()
            if first is None and time.monotonic() - started > STARTUP_TIMEOUT:
                break
            if first is not None and time.monotonic() - first > limit:
                break
        exit_code = stop_process(run)
        ended = time.monotonic()
        for _ in range(50):  # The last commands in flight.
            listener.poll()
    finally:
        stop_process(run)
        stop_process(relay)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    log_samples, log_error = None, ""
    try:
        log_samples = len(read_run(out / "run.mcap").times)
    except Exception as error:
        log_error = f"{type(error).__name__}: {error}"
    relay_path = out / "relay.json"
    return Observation(
        exit_code=exit_code,
        output=(out / "run.log").read_text(),
        summary=summary,
        log_samples=log_samples,
        log_error=log_error,
        commands=listener.commands,
        relay=json.loads(relay_path.read_text()) if relay_path.is_file() else {},
        ran_for=ended - first if first is not None else 0.0,
    )


def command_figures(observation: Observation) -> dict:
    """Over the commands the station received: how many, the largest joint speed as a
    fraction of its limit (step / utime step / limit), and the largest excursion past the
    position bounds (rad, <= 0 inside)."""
    count, fastest, beyond, backwards = 0, 0.0, -np.inf, 0
    for side, rows in observation.commands.items():
        if not rows:
            continue
        lower, upper, velocity = joint_limits()[side]
        utimes = np.array([row[1] for row in rows], dtype=float)
        q = np.array([row[2] for row in rows])
        count += len(rows)
        beyond = max(beyond, float(np.max(np.maximum(lower - q, q - upper))))
        dt = np.diff(utimes) * 1e-6
        backwards += int(np.sum(dt <= 0))
        forward = dt > 0
        if np.any(forward):
            speed = np.abs(np.diff(q, axis=0))[forward] / dt[forward, None] / velocity
            fastest = max(fastest, float(speed.max()))
    return {
        "commands": count,
        "max_joint_speed_fraction": fastest,
        "max_beyond_limits_rad": beyond,
        "utime_not_increasing": backwards,
    }


def hold_motion(observation: Observation) -> float:
    """The largest joint command motion (rad) over the commands stamped from the trip on (the
    summary's stop time less the run's 50 ms hold): 0 when the arms hold."""
    trip_utime = (observation.summary["simulated_time_s"] - 0.05) * 1e6
    motion = 0.0
    for rows in observation.commands.values():
        held = np.array([row[2] for row in rows if row[1] >= trip_utime])
        if len(held):
            motion = max(motion, float(np.max(held.max(axis=0) - held.min(axis=0))))
    return motion


def ignored_counts(output: str) -> dict[str, str]:
    """Per channel, the controller's latest count of ignored messages (its once-a-second
    report: a lower bound on the whole run)."""
    counts = {}
    for channel, total, kinds in re.findall(
        r"^(\S+): \d+ messages ignored in the last .*?; in all (\d+) ignored \((.*)\)",
        output,
        re.MULTILINE,
    ):
        counts[channel] = f"{total} ({kinds})"
    return counts


def injected_counts(relay: dict) -> dict[str, dict]:
    """Per status channel: what the relay received and injected."""
    return {
        channel: {k: v for k, v in stats.items() if not k.startswith("last_")}
        for channel, stats in relay.get("forward", {}).items()
        if channel.startswith("IIWA_STATUS")
    }


def trip_figures(case: LcmFaultCase, observation: Observation) -> dict:
    """The watchdog's silence at the trip (ms, the diagram's clock, from the reason) and the
    wall time from the last intact status the relay sent on the faulted channel to the last
    command the station received (ms: trip, the run's 50 ms hold, the exit)."""
    reason = (observation.summary or {}).get("reason", "")
    silence = re.search(r"for (\d+) ms \(timeout", reason)
    channel = case.reason[0]
    last_intact = observation.relay.get("forward", {}).get(channel, {}).get("last_intact_at")
    last_command = max((rows[-1][0] for rows in observation.commands.values() if rows), default=0)
    return {
        "watchdog_silence_ms": int(silence.group(1)) if silence else None,
        "last_intact_status_to_last_command_ms": (
            round((last_command - last_intact) * 1e3) if last_intact else None
        ),
    }


def problems(case: LcmFaultCase, observation: Observation) -> list[str]:  # noqa: C901  (one check per expectation)
    """Everything in the observation that differs from the case's expectation."""
    found = []
    summary = observation.summary
    if summary is None:
        return [f"no summary.json (exit {observation.exit_code}): {observation.output[-500:]}"]
    if not summary.get("outcome") or not summary.get("reason"):
        found.append("the summary states no outcome or reason")
    if observation.log_samples is None:
        found.append(f"run.mcap does not open: {observation.log_error}")
    elif observation.log_samples == 0:
        found.append("run.mcap holds no samples")
    figures = command_figures(observation)
    if figures["commands"] == 0:
        found.append("the station received no command")
    if figures["max_joint_speed_fraction"] > SPEED_FRACTION + 1e-9:
        found.append(f"joint speed {figures['max_joint_speed_fraction']:.3f} of the limit")
    if figures["max_beyond_limits_rad"] > 1e-9:
        found.append(f"a command {figures['max_beyond_limits_rad']:.3g} rad past the bounds")
    if figures["utime_not_increasing"]:
        found.append(f"{figures['utime_not_increasing']} commands not newer than the previous")
    if "Traceback" in observation.output:
        found.append("a traceback in the controller's output")
    if case.trips:
        if observation.exit_code != 3 or summary["outcome"] != "fault":
            found.append(f"exit {observation.exit_code}, outcome {summary['outcome']}: no trip")
        missing = [part for part in case.reason if part not in summary["reason"]]
        if missing:
            found.append(f"the reason {summary['reason']!r} lacks {missing}")
        if summary["outcome"] == "fault" and hold_motion(observation) != 0.0:
            found.append(f"after the trip a joint moved {hold_motion(observation):.3g} rad")
    else:
        if observation.exit_code not in (0, 130) or summary["outcome"] == "fault":
            found.append(
                f"exit {observation.exit_code}, outcome {summary['outcome']}: {summary['reason']}"
            )
        elif observation.ran_for < RIDE_SECONDS - 0.5 and summary["outcome"] == "interrupted":
            found.append(f"the run stopped after {observation.ran_for:.1f} s")
        for kind in case.ignored:
            if not re.search(rf"ignored a message on IIWA_STATUS_\w+: {kind} ", observation.output):
                found.append(f"the controller reported no {kind!r} message ignored")
    return found


def row(case: LcmFaultCase, observation: Observation) -> dict:
    """One table row: case, fault, expected, observed, figures, passed."""
    summary = observation.summary or {}
    observed = f"exit {observation.exit_code}, {summary.get('outcome')}: {summary.get('reason')}"
    if not case.trips:
        observed += f" after {observation.ran_for:.1f} s of commands"
    figures = command_figures(observation)
    parts = [
        f"{figures['commands']} commands, max joint speed "
        f"{figures['max_joint_speed_fraction'] * 100:.1f} % of the limit",
        "relay: "
        + "; ".join(
            f"{channel} {', '.join(f'{k} {v}' for k, v in counts.items())}"
            for channel, counts in injected_counts(observation.relay).items()
        ),
    ]
    ignored = ignored_counts(observation.output)
    if ignored:
        parts.append("controller ignored: " + "; ".join(f"{c} {n}" for c, n in ignored.items()))
    if case.trips:
        trip = trip_figures(case, observation)
        parts.append(
            f"watchdog silence at the trip {trip['watchdog_silence_ms']} ms, last intact "
            f"status to last command {trip['last_intact_status_to_last_command_ms']} ms, "
            f"hold motion {hold_motion(observation) * 1e3:.2f} mrad"
            if summary.get("outcome") == "fault"
            else "no trip"
        )
    found = problems(case, observation)
    return {
        "case": case.name,
        "fault": case.fault,
        "expected": case.expected,
        "observed": observed + ("" if not found else f" (problems: {'; '.join(found)})"),
        "figures": "; ".join(parts),
        "passed": not found,
    }


def lcm_fault_rows(tmp_dir: Path) -> list[dict]:
    """Run every case against one fake station; one row (case, fault, expected, observed,
    figures, passed) each."""
    tmp_dir = Path(tmp_dir)
    tmp_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    with fake_station(lcm_url(), tmp_dir / "station.log") as url:
        for offset, case in enumerate(CASES, start=1):
            rows.append(row(case, run_case(case, url, tmp_dir / case.name, offset)))
    return rows
