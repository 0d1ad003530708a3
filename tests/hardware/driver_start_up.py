"""The controller against the fake station's drake-iiwa-driver emulation, two processes over
udpm with ttl=0 (every packet stays on this host): start orders, the start guard, a torque stop,
the one-driver layout. Shared by tests/hardware/test_driver_start_up.py and
benchmarks/lcm_start_order.py (the start-order table)."""

import contextlib
import dataclasses
import functools
import json
import subprocess
import time
from pathlib import Path

from drake import lcmt_iiwa_command, lcmt_iiwa_status
from lcm_ports import free_udpm_url
from processes import dlo_drake_process, stop_process
from pydrake.lcm import DrakeLcm

ROOT = Path(__file__).parents[2]
LCM_FILE = ROOT / "diagrams" / "iiwa_lcm.yaml"
# U1 at four times the paper's pace (the same step per iteration): about 7 s of commands.
FAST = "controller: {period: 0.25, max_linear_speed: 0.12, max_angular_speed: 0.32}"
# The watchdogs of these start-order runs (the defaults 0.1 / 0.5 s trip on a loaded machine
# when a process is not scheduled for that long; the statuses' stays the shorter).
LOADED_WATCHDOGS = "status_timeout: 0.4, shape_timeout: 1.0"
WAIT = 90.0  # Bound on any one process's life in these runs, s.


def lcm_url() -> str:
    """A free loopback LCM URL for one test's processes."""
    return free_udpm_url()


@contextlib.contextmanager
def processes():
    """A list to add processes to; every one is stopped on exit."""
    started: list[subprocess.Popen] = []
    try:
        yield started
    finally:
        for process in started:
            stop_process(process)


def station_process(url: str, log: Path, *flags) -> subprocess.Popen:
    return dlo_drake_process(
        "fake-station", LCM_FILE, "--scenario", "U1", "--lcm-url", url, *flags, log=log
    )


def run_process(url: str, out: Path, plant: str = "", *extra) -> subprocess.Popen:
    """The controller on U1 (FAST), waiting up to 60 s for the arms, with LOADED_WATCHDOGS;
    `plant` adds IiwaLcm fields, e.g. "driver_num_robots: 2"."""
    fields = ", ".join(field for field in ("startup_timeout: 60", LOADED_WATCHDOGS, plant) if field)
    return dlo_drake_process(
        "run",
        LCM_FILE,
        "--scenario",
        "U1",
        "--lcm-url",
        url,
        "--out",
        out,
        "--quiet",
        "--override",
        f"{{plant: !IiwaLcm {{{fields}}}, {FAST}}}",
        *extra,
        log=out.parent / f"{out.name}.log",
    )


def wait_for(process: subprocess.Popen, timeout: float = WAIT) -> int:
    """The exit code, or the SIGTERM'd one when `process` runs past `timeout` s."""
    try:
        return process.wait(timeout)
    except subprocess.TimeoutExpired:
        return stop_process(process)


class Listener:
    """Statuses and commands on the bus: per channel, (wall time, message)."""

    def __init__(self, url: str, channels: list[str]):
        self._bus = DrakeLcm(url)
        self.messages: dict[str, list] = {channel: [] for channel in channels}
        for channel in channels:
            kind = lcmt_iiwa_status if "STATUS" in channel else lcmt_iiwa_command
            self._bus.Subscribe(channel, functools.partial(self._on, channel, kind))

    def _on(self, channel: str, kind, data: bytes) -> None:
        self.messages[channel].append((time.monotonic(), kind.decode(data)))

    def poll_until(self, condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self._bus.HandleSubscriptions(5)
        return condition()


@dataclasses.dataclass
class StartOrder:
    """One start-order run: which process first, how long before the other, the outcome."""

    first: str  # "controller" or "station"
    delay: float  # s between the two starts
    run_exit: int
    station_exit: int | None  # None: still running when the run ended (no guard trip)
    outcome: str
    reason: str
    iterations: int
    e_mean_m: float
    station_output: str


def start_order(
    first: str, delay: float, out: Path, station_flags: tuple[str, ...] = ()
) -> StartOrder:
    """Start the controller or the station (with `station_flags`) first, the other `delay` s
    later; U1 to its end."""
    out.mkdir(parents=True, exist_ok=True)
    url = lcm_url()
    with processes() as started:
        if first == "controller":
            started.append(run_process(url, out / "run"))
            time.sleep(delay)  # The start order itself is what this measures.
            started.append(station_process(url, out / "station.log", *station_flags))
            run, station = started
        else:
            started.append(station_process(url, out / "station.log", *station_flags))
            time.sleep(delay)
            started.append(run_process(url, out / "run"))
            station, run = started
        run_exit = wait_for(run)
        station_exit = station.poll()
    summary_path = out / "run" / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    return StartOrder(
        first,
        delay,
        run_exit,
        station_exit,
        summary.get("outcome", "no summary"),
        summary.get("reason", ""),
        summary.get("iterations", 0),
        summary.get("e_mean_m", float("nan")),
        (out / "station.log").read_text(),
    )
