"""`dlo-drake` commands run as processes by the tests that talk over LCM."""

import os
import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# The processes standing in for the robot (the fake station) and its controller PC run ahead of
# the test machine's other work where the OS permits it (root or CAP_SYS_NICE): on a real setup
# they have machines, or real-time priority, of their own. `make stress-test` runs the suite
# beside two busy loops on 2 cores; without the boost, a station that fell behind real time or a
# process not scheduled for 100 ms tripped the loop's watchdogs. Elsewhere they run as usual.
PRIORITY_BOOST = 5


def boost_priority() -> None:
    """A `preexec_fn`: lower the new process's niceness by PRIORITY_BOOST if permitted."""
    try:
        os.nice(-PRIORITY_BOOST)
    except PermissionError:
        pass


def dlo_drake_process(*args, log: Path) -> subprocess.Popen:
    """A `dlo-drake` process in the repository, its stdout and stderr in `log`."""
    with open(log, "w") as stream:
        return subprocess.Popen(
            [sys.executable, "-m", "dlo_drake.cli", *map(str, args)],
            cwd=ROOT,
            stdout=stream,
            stderr=subprocess.STDOUT,
            preexec_fn=boost_priority,
        )


def stop_process(process: subprocess.Popen, timeout: float = 20.0) -> int:
    """SIGTERM (a clean stop), then SIGKILL if it does not end within `timeout` s; the exit
    code."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
    try:
        return process.wait(timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()
