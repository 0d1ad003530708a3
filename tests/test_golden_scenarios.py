"""The 24 named mass-spring scenarios give the summaries recorded before the structure change."""

import json
from pathlib import Path

import numpy as np
import pytest

from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.simulation import run

SCENARIOS = Path(__file__).parents[1] / "diagrams" / "mass_spring.yaml"
GOLDEN = json.loads(
    (Path(__file__).parent / "golden_data" / "mass_spring_summaries.json").read_text()
)


def test_golden_file_covers_every_scenario():
    """The golden file holds exactly the scenarios of diagrams/mass_spring.yaml."""
    assert sorted(GOLDEN) == sorted(scenario_names(SCENARIOS))


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_scenario_summary_is_unchanged(name):
    """Outcome, iterations and plan size match exactly; final and settled points to 1e-12 m."""
    expected = GOLDEN[name]
    summary = run(load_scenario(SCENARIOS, name), name=name).summary.to_dict()
    assert summary["outcome"] == expected["outcome"]
    assert summary["iterations"] == expected["iterations"]
    assert summary["num_shapes"] == expected["num_shapes"]
    for key in ("final_points", "settled_initial_points"):
        np.testing.assert_allclose(summary[key], expected[key], rtol=0, atol=1e-12)
