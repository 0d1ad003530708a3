"""Perception faults in the closed loop: the camera loop (diagrams/camera_loop.yaml) with faults
injected into the rendered frames (`shape_source: !Camera {faults: ...}`). Expected: a failed or
missing frame is reported (counted, its reason in the summary) and the controller holds: zero
command on every tick without a valid shape; the run resumes when frames return and converges
where the fault is survivable. Every case checks the MCAP log opens and holds the outcome.
Shared by tests/reliability/test_perception_loop.py and make_table.py."""

import dataclasses
from pathlib import Path

import numpy as np

from dlo_drake.io.mcap_log import read_run
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

CAMERA_LOOP = Path(__file__).parents[2] / "diagrams" / "camera_loop.yaml"
# Faults that never end: a short budget (2 K) is enough to show the hold.
SHORT = "controller: {budget_per_shape: 2}"


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    faults: str  # the FrameFaults mapping
    outcome: str
    held: str  # "none", "some" (and resumed), "all after" the fault's start, or "never" ran
    scenario: str = "U1"
    extra: str = ""  # more override fields


CASES = [
    Case("dropped frames 10 %", "{drop_fraction: 0.1, start_s: 1}", "converged", "some"),
    Case("1 s without frames", "{gaps: [[5, 1]]}", "converged", "some"),
    Case("5 s without frames", "{gaps: [[5, 5]]}", "converged", "some"),
    Case("black frames 10 %", "{black_fraction: 0.1, start_s: 1}", "converged", "some"),
    Case("noise sigma 5", "{noise_sigma: 5}", "converged", "none"),
    Case("noise sigma 10", "{noise_sigma: 10}", "converged", "none"),
    Case("noise sigma 20", "{noise_sigma: 20}", "converged", "none"),
    Case("motion blur 3 px", "{blur_px: 3, blur_deg: 30}", "converged", "none"),
    Case(
        "noise 10 + drops 10 %, OC1",
        "{noise_sigma: 10, drop_fraction: 0.1, start_s: 1}",
        "converged",
        "some",
        "OC1",
    ),
    Case(
        "occluded 10 % from 5 s",
        "{occlusion: 0.1, start_s: 5}",
        "budget_exhausted",
        "all after",
        extra=SHORT,
    ),
    Case(
        "occluded 20 % from 5 s",
        "{occlusion: 0.2, start_s: 5}",
        "budget_exhausted",
        "all after",
        extra=SHORT,
    ),
    Case(
        "occluded 30 % from 5 s",
        "{occlusion: 0.3, start_s: 5}",
        "budget_exhausted",
        "all after",
        extra=SHORT,
    ),
    Case(
        "second marker from 5 s",
        "{second_marker: 1.0, start_s: 5}",
        "budget_exhausted",
        "all after",
        extra=SHORT,
    ),
    Case("no shape in the first frame", "{black_fraction: 1.0}", "shape_source_failed", "never"),
]


def _start_tick(case: Case) -> int:
    """The first control tick the fault can act on (period 1 s)."""
    return 5 if "start_s: 5" in case.faults else 0


def run_case(case: Case, directory: Path) -> dict:
    """Run one case; its row: case, fault, expected, observed, figures, passed."""
    log = directory / f"{case.name.replace(' ', '_').replace('%', 'pc')}.mcap"
    override = "{shape_source: !Camera {faults: %s}%s}" % (
        case.faults,
        f", {case.extra}" if case.extra else "",
    )
    result = run(
        load_scenario(CAMERA_LOOP, case.scenario, override), name=case.scenario, log_path=log
    )
    summary, record = result.summary, result.record
    held_count = np.array([m["held_ticks"] for m in record.metrics])
    # metrics[k] is sampled before tick k's update: held_count[k] > held_count[k - 1] means
    # tick k - 1 held, and commands[k] is what tick k - 1 commanded.
    held_ticks = np.flatnonzero(np.diff(held_count) > 0) + 1
    still = bool(np.all(record.commands[held_ticks] == 0.0))
    if case.held == "never":  # Nothing ran: no tick, no command, the reason says why.
        held_ok = len(record.times) == 0 and "first frame" in summary.reason
    elif case.held == "none":
        held_ok = summary.held_ticks == 0
    elif case.held == "some":
        held_ok = 0 < summary.held_ticks < summary.iterations
    else:  # every tick from the fault on holds, and the grippers never move after it
        after = _start_tick(case) + 1
        poses = record.gripper_poses[after:]
        held_ok = summary.held_ticks >= summary.iterations - after and np.allclose(
            poses, poses[0], atol=1e-12
        )
    counted = case.held == "never" or summary.held_ticks == summary.vfp_failed_frames
    logged = read_run(log).summary
    complete = logged.outcome == summary.outcome and bool(logged.reason)
    passed = bool(summary.outcome == case.outcome and held_ok and still and counted and complete)
    expected = {
        "none": "converged, no frame fails",
        "some": "failed frames reported, held on them, resumed, converged",
        "all after": "reported from the fault on; held (no motion) until the budget ran out",
        "never": "shape_source_failed naming the first frame's error; nothing moves",
    }[case.held]
    return {
        "case": f"{case.name} ({case.scenario})",
        "fault": f"faults: {case.faults}",
        "expected": expected,
        "observed": f"{summary.outcome}: {summary.reason}",
        "figures": f"e_mean {summary.e_mean_m * 1e3:.2f} mm, held "
        f"{summary.held_ticks}/{summary.iterations} ticks, commands on held ticks "
        f"{'zero' if still else 'NOT ZERO'}"
        + (
            f", VFP error {summary.vfp_error_mean_m * 1e3:.2f} mm"
            if summary.vfp_error_mean_m is not None
            else ""
        ),
        "passed": passed,
    }


def perception_loop_rows(directory: Path) -> list[dict]:
    return [run_case(case, directory) for case in CASES]
