"""Model mismatch and gripper slip: the plant's DLO is not the one the controller assumes, or a
DLO end turns in its tool mid-run. Each case runs the closed loop on the mass-spring plant with
an MCAP log and checks the outcome the summary states, and that the log opens and holds it.

A case counts only if its fault changes what the plant does: the shape the controller sees at
the first tick of the fault (t = 0 for a model error, the first tick after a slip) must lie
more than `MIN_EFFECT` from the same tick of the run without the fault (until then both runs
are the same). Young's modulus is not a case here: with no gravity or contact, E scales every
stiffness of the quasi-static model alike and the equilibrium does not depend on it.
Shared by tests/reliability/test_model_mismatch.py and make_table.py."""

import dataclasses
import functools
from pathlib import Path

import numpy as np

from dlo_drake.io.mcap_log import read_run
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"
DLO2 = "{length: 0.5, diameter: 0.004, youngs_modulus: 100.0e6}"


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    fault: str
    override: str
    outcome: str  # the outcome expected in the summary
    why: str  # what is expected, in words
    scenario: str = "OC1"
    fault_time: float = 0.0  # When the fault starts, s.


MIN_EFFECT = 0.001  # A fault must move the shape by more than this, m.


UNREACHABLE = "budget_exhausted: a cable of another length cannot take the desired shape"
CASES = [
    Case(
        "length -30 %",
        "plant_dlo.length 0.49 m",
        "{plant_dlo: {length: 0.49}}",
        "budget_exhausted",
        UNREACHABLE,
    ),
    Case(
        "length +30 %",
        "plant_dlo.length 0.91 m",
        "{plant_dlo: {length: 0.91}}",
        "budget_exhausted",
        UNREACHABLE,
    ),
    Case(
        "segments -30 %",
        "plant_dlo.num_points 7",
        "{plant_dlo: {num_points: 7}}",
        "converged",
        "converged",
    ),
    Case(
        "segments +30 %",
        "plant_dlo.num_points 13",
        "{plant_dlo: {num_points: 13}}",
        "converged",
        "converged",
    ),
    Case(
        "plant 3x N",
        "plant_dlo.num_points 30",
        "{plant_dlo: {num_points: 30}}",
        "converged",
        "converged",
    ),
    Case(
        "DLO2 in the plant",
        "plant_dlo DLO2 (0.5 m, 4 mm, 100 MPa)",
        "{plant_dlo: %s}" % DLO2,
        "budget_exhausted",
        UNREACHABLE,
    ),
    Case(
        "slip at gripper 1",
        "+5 deg at t = 20 s",
        "{gripper_slips: [{time: 20, gripper: 1, angle_deg: 5}]}",
        "converged",
        "converged",
        fault_time=20.0,
    ),
    Case(
        "slip at gripper 2",
        "-5 deg at t = 20 s",
        "{gripper_slips: [{time: 20, gripper: 2, angle_deg: -5}]}",
        "converged",
        "converged",
        fault_time=20.0,
    ),
    Case(
        "slip at gripper 1",
        "+5 deg at t = 10 s",
        "{gripper_slips: [{time: 10, gripper: 1, angle_deg: 5}]}",
        "converged",
        "converged",
        "U1",
        fault_time=10.0,
    ),
]


def run_case(case: Case, directory: Path) -> dict:
    """Run one case; its row: case, fault, expected, observed, figures, passed."""
    log = directory / f"{case.scenario}_{case.name.replace(' ', '_').replace('%', 'pc')}.mcap"
    scenario = load_scenario(MASS_SPRING, case.scenario, case.override)
    result = run(scenario, name=case.scenario, log_path=log)
    summary = result.summary
    logged = read_run(log).summary
    complete = logged.outcome == summary.outcome and bool(logged.reason)
    effect = fault_effect(case, result.record)
    passed = summary.outcome == case.outcome and complete and effect > MIN_EFFECT
    return {
        "case": f"{case.name} ({case.scenario})",
        "fault": case.fault,
        "expected": case.why,
        "observed": f"{summary.outcome}: {summary.reason}"
        + ("" if complete else "; the log's summary does not match"),
        "figures": f"e_mean {summary.e_mean_m * 1e3:.2f} mm, "
        f"{summary.iterations}/{summary.iteration_budget} iterations; the fault moves the "
        f"shape by {effect * 1e3:.2f} mm",
        "passed": passed,
    }


@functools.cache
def _unfaulted(scenario: str):
    """The record of the scenario's run without any fault."""
    return run(load_scenario(MASS_SPRING, scenario), name=scenario).record


def fault_effect(case: Case, record) -> float:
    """The largest distance, m, between the shape of the faulted run and of the unfaulted one
    at the first tick at or after the fault's start."""
    clean = _unfaulted(case.scenario)
    tick = int(np.searchsorted(record.times, case.fault_time + 1e-9 * (case.fault_time > 0)))
    return float(np.max(np.linalg.norm(record.points[tick] - clean.points[tick], axis=1)))


def mismatch_rows(directory: Path) -> list[dict]:
    return [run_case(case, directory) for case in CASES]
