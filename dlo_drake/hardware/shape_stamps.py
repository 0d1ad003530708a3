"""What the shape channel's utime means (`plant: !IiwaLcm {shape_stamps: ...}`).

- ``capture`` (the default): when the shape's frame was captured, µs since the Unix epoch on
  the camera computer's system clock, synchronised with this computer's (the same computer, or
  NTP / PTP on the robot network). `dlo-drake camera-shapes` stamps its shapes so. The
  controller then knows how old each shape is and predicts the shape now from it
  (`controller.compensate_latency`), and a shape older than ``shape_timeout``, or stamped ahead
  of this computer's clock by more than `CLOCK_TOLERANCE_S`, is ignored: when no usable shape
  comes, the watchdog holds the arms.
- ``arrival``: the utime only orders the shapes (a publisher on a clock of its own); each shape
  is taken as measured when it arrives, and nothing is predicted.
"""

import time

from dlo_drake.hardware.message_stream import Problem

# How far a capture stamp may lie ahead of this computer's clock, s (clock synchronisation).
CLOCK_TOLERANCE_S = 0.05


def capture_age_problem(utime: int, max_age: float, now: float | None = None) -> Problem | None:
    """Why a shape captured at `utime` (µs since the epoch) cannot be used at `now` (s since the
    epoch; default: this computer's clock): older than `max_age` s, or from the future."""
    age = (time.time() if now is None else now) - utime * 1e-6
    if age > max_age:
        return Problem(
            "stale",
            f"captured {age:.2f} s ago, more than shape_timeout {max_age:g} s (a slow camera "
            "pipeline, or the camera computer's clock is behind this one's)",
        )
    if age < -CLOCK_TOLERANCE_S:
        return Problem(
            "captured in the future",
            f"utime {-age:.2f} s ahead of this computer's clock: synchronise the camera "
            "computer's clock with this one's (NTP, PTP), or set shape_stamps: arrival",
        )
    return None
