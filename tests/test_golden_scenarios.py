"""The 24 named mass-spring scenarios behave as recorded: a refactoring that changes no maths
leaves them as they were.

Compared: the outcome and the plan's size exactly; the settled initial shape and the points the
controller saw at its first FIRST_TICKS ticks to POINTS_ATOL_M. Not compared: the iteration
count and the final points. In a few scenarios (M3, M5, OC2) the rounding of the CPU's BLAS
kernels, 1e-16 m, grows over a hundred ticks to millimetres and changes the number of
iterations (measured on one machine with OpenBLAS's Haswell and SkylakeX kernels: M3 127 and
118, M5 368 and 296), while the first 15 ticks of every scenario agree to 1.2e-10 m.

Regenerate (only after a change meant to alter the behaviour, said in its commit):
`.venv/bin/python tests/test_golden_scenarios.py --write`.
"""

import functools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.simulation import run

SCENARIOS = Path(__file__).parents[1] / "diagrams" / "mass_spring.yaml"
GOLDEN_FILE = Path(__file__).parent / "golden_data" / "mass_spring_behaviour.json"
FIRST_TICKS = 12  # The ticks whose points are compared.
POINTS_ATOL_M = 1e-9


def behaviour(name: str) -> dict:
    """What is compared of scenario `name`'s run."""
    result = run(load_scenario(SCENARIOS, name), name=name)
    summary = result.summary.to_dict()
    points = result.record.points[:FIRST_TICKS]
    return {
        "outcome": summary["outcome"],
        "num_shapes": summary["num_shapes"],
        "settled_initial_points": summary["settled_initial_points"],
        "first_points": points.reshape(len(points), -1).tolist(),
    }


@functools.cache
def golden() -> dict:
    return json.loads(GOLDEN_FILE.read_text())


def test_golden_file_covers_every_scenario():
    """The golden file holds exactly the scenarios of diagrams/mass_spring.yaml."""
    assert sorted(golden()) == sorted(scenario_names(SCENARIOS))


@pytest.mark.parametrize("name", sorted(scenario_names(SCENARIOS)))
def test_scenario_behaves_as_recorded(name):
    """Outcome and plan size exactly; the settled shape and the first ticks' points to 1e-9 m."""
    expected, actual = golden()[name], behaviour(name)
    assert actual["outcome"] == expected["outcome"]
    assert actual["num_shapes"] == expected["num_shapes"]
    assert len(expected["first_points"]) == FIRST_TICKS
    for key in ("settled_initial_points", "first_points"):
        np.testing.assert_allclose(actual[key], expected[key], rtol=0, atol=POINTS_ATOL_M)


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    GOLDEN_FILE.write_text(
        json.dumps({name: behaviour(name) for name in scenario_names(SCENARIOS)}, indent=1) + "\n"
    )
