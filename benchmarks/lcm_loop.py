"""The LCM loop's timing, measured from outside: a passive listener on the same bus while the
fake station and the controller run as two processes (udpm, ttl=0: nothing leaves the host).

Reports per arm the command rate, the status-to-command latency (time from the latest status of
that arm to each command, p50 and p99), the largest joint step between consecutive commands as a
fraction of the velocity limit x 5 ms, and, after the station is killed, the time from its last
status to the controller's last command and to the controller's exit.

    .venv/bin/python benchmarks/lcm_loop.py [--scenario U1] [--kill-after 10]
"""

import argparse
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_command
from pydrake.lcm import DrakeLcm

ROOT = Path(__file__).parents[1]
VELOCITY_LIMITS = np.array([1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619])
PERIOD = 0.005


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="U1")
    parser.add_argument(
        "--kill-after",
        type=float,
        default=0.0,
        help="kill the station this many s after the first command (0: never)",
    )
    parser.add_argument("--port", type=int, default=7950)
    args = parser.parse_args()
    url = f"udpm://239.255.76.67:{args.port}?ttl=0"
    lcm_file = ROOT / "diagrams" / "iiwa_lcm.yaml"
    command = [sys.executable, "-m", "dlo_drake.cli"]
    station = subprocess.Popen(
        [*command, "fake-station", lcm_file, "--scenario", args.scenario, "--lcm-url", url],
        stderr=subprocess.DEVNULL,
    )
    listener = DrakeLcm(url)
    events = {side: {"status": [], "command": []} for side in ("LEFT", "RIGHT")}
    for side in events:
        listener.Subscribe(
            f"IIWA_STATUS_{side}",
            lambda data, s=side: events[s]["status"].append((time.monotonic(), None)),
        )
        listener.Subscribe(
            f"IIWA_COMMAND_{side}",
            lambda data, s=side: events[s]["command"].append(
                (time.monotonic(), np.array(lcmt_iiwa_command.decode(data).joint_position))
            ),
        )
    stop = threading.Event()
    pump = threading.Thread(
        target=lambda: [listener.HandleSubscriptions(5) for _ in iter(stop.is_set, True)],
        daemon=True,
    )
    pump.start()
    run = subprocess.Popen(
        [
            *command,
            "run",
            lcm_file,
            "--scenario",
            args.scenario,
            "--lcm-url",
            url,
            "--out",
            "/tmp/dlo_drake_lcm_loop",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    killed_at = None
    while run.poll() is None:
        time.sleep(0.05)
        started = events["LEFT"]["command"]
        if (
            args.kill_after
            and killed_at is None
            and started
            and (time.monotonic() - started[0][0] > args.kill_after)
        ):
            station.kill()
            killed_at = time.monotonic()
    exited_at = time.monotonic()
    stop.set()
    station.terminate()
    print(run.stdout.read().strip())
    print("| arm | commands/s | status->command p50 (ms) | p99 (ms) | max joint step / limit |")
    print("|---|---|---|---|---|")
    for side, log in events.items():
        status_times = np.array([t for t, _ in log["status"]])
        commands = log["command"]
        times = np.array([t for t, _ in commands])
        active = times[times < (killed_at or exited_at)]
        rate = (len(active) - 1) / (active[-1] - active[0])
        latest = np.searchsorted(status_times, active) - 1
        latency = (active - status_times[np.maximum(latest, 0)])[latest >= 0]
        steps = np.abs(np.diff([q for _, q in commands], axis=0)) / (VELOCITY_LIMITS * PERIOD)
        print(
            f"| {side} | {rate:.1f} | {np.percentile(latency, 50) * 1e3:.2f} | "
            f"{np.percentile(latency, 99) * 1e3:.2f} | {steps.max():.3f} |"
        )
    if killed_at is not None:
        last_status = max(log["status"][-1][0] for log in events.values())
        last_command = max(log["command"][-1][0] for log in events.values())
        print(
            f"after the station was killed: last status -> last command "
            f"{(last_command - last_status) * 1e3:.0f} ms, -> controller exit "
            f"{(exited_at - last_status) * 1e3:.0f} ms (exit code {run.returncode})"
        )


if __name__ == "__main__":
    main()
