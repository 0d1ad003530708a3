"""Stopping a running simulation cleanly on SIGINT / SIGTERM.

Raising KeyboardInterrupt from a signal handler can land anywhere, including inside pybind11's
argument conversion, which turns it into a TypeError. So the command line's handler only asks:
`request()` marks a stop, and the simulation's monitor ends the run at its next step. With no
simulation running (or on a second signal) the handler raises KeyboardInterrupt as usual.
"""

import contextlib
import threading

_running = threading.Event()
_requested = threading.Event()


def request() -> bool:
    """Ask the running simulation to stop; False if none runs or a stop was already asked."""
    if not _running.is_set() or _requested.is_set():
        return False
    _requested.set()
    return True


def requested() -> bool:
    """Whether a stop was asked since the current simulation started."""
    return _requested.is_set()


@contextlib.contextmanager
def running():
    """Mark a simulation as running for the block (stop requests then reach it)."""
    _requested.clear()
    _running.set()
    try:
        yield
    finally:
        _running.clear()
