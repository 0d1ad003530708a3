"""`dlo-drake` commands run as processes by the tests that talk over LCM."""

import signal
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def dlo_drake_process(*args, log: Path) -> subprocess.Popen:
    """A `dlo-drake` process in the repository, its stdout and stderr in `log`."""
    with open(log, "w") as stream:
        return subprocess.Popen(
            [sys.executable, "-m", "dlo_drake.cli", *map(str, args)],
            cwd=ROOT,
            stdout=stream,
            stderr=subprocess.STDOUT,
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
