"""The controller's start-up against the fake station's drake-iiwa-driver emulation, in either
start order (tests/hardware/driver_start_up.py), and what the station prints when a command
comes within its start guard; writes docs/results/lcm_start_order.md.

    .venv/bin/python benchmarks/lcm_start_order.py [--delays 0 1 3]
"""

import argparse
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from drake import lcmt_iiwa_command  # noqa: E402
from hardware.driver_start_up import (  # noqa: E402
    Listener,
    lcm_url,
    processes,
    start_order,
    station_process,
    wait_for,
)


def guard_trip(out: Path) -> tuple[int, str]:
    """A command sent at the first status: the station's exit code and output."""
    url = lcm_url()
    with processes() as started:
        started.append(station_process(url, out / "guard_station.log"))
        listener = Listener(url, ["IIWA_STATUS_LEFT"])
        listener.poll_until(lambda: listener.messages["IIWA_STATUS_LEFT"], 60.0)
        status = listener.messages["IIWA_STATUS_LEFT"][0][1]
        command = lcmt_iiwa_command()
        command.utime, command.num_joints = 1, 7
        command.joint_position = list(status.joint_position_measured)
        listener._bus.Publish("IIWA_COMMAND_LEFT", command.encode())
        code = wait_for(started[0], 20.0)
    return code, (out / "guard_station.log").read_text().strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--delays", type=float, nargs="+", default=[0.0, 1.0, 3.0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cases = [(first, delay, ()) for first in ("controller", "station") for delay in args.delays]
        cases.append(("controller", args.delays[0], ("--sync-measurements", "0")))
        for first, delay, flags in cases:
            out = tmp / f"{first}_{delay:g}_{len(flags)}"
            result = start_order(first, delay, out, flags)
            guard = "GUARD TRIPPED" if "guard time" in result.station_output else "no trip"
            station = "running" if result.station_exit is None else f"exit {result.station_exit}"
            outcome = result.outcome if result.run_exit == 0 else result.reason
            pace = re.search(r"\(([\d.]+) x real time\)", result.station_output)
            rows.append(
                f"| {first} | {' '.join(flags) or 'defaults'} | {delay:g} | "
                f"exit {result.run_exit}, {outcome} | "
                f"{result.iterations} | {result.e_mean_m * 1e3:.2f} | {station}, {guard} | "
                f"{pace.group(1) if pace else '?'} | {os.getloadavg()[0]:.1f} |"
            )
            print(rows[-1], file=sys.stderr)
        code, output = guard_trip(tmp)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    text = "\n".join(
        [
            "# Start order against the emulated drake-iiwa-driver",
            "",
            f"Written by `benchmarks/lcm_start_order.py` on {stamp}. U1 over LCM",
            "(udpm, ttl=0) at four times the paper's pace (controller period 0.25 s), the fake",
            "station emulating kuka_driver.cc (utime -1 for its first statuses, 0.25 s start",
            "guard). The second process starts `delay` s after the first. The machine's other",
            f"work shows in the load average ({os.cpu_count()} CPUs): a station that falls",
            "behind real time stalls its statuses past the controller's 100 ms watchdog.",
            "",
            "| first | station flags | delay (s) | run | iterations | e_mean (mm) | station at the "
            "run's end | station pace (x real time) | load average (1 min) |",
            "|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "A command sent at the station's first status (within its guard): the station exits "
            f"{code} and prints:",
            "",
            "```",
            output,
            "```",
            "",
        ]
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "lcm_start_order.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
