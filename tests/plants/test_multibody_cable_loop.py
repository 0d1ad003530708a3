"""The closed loop (planner + shape controller) on the MultibodyPlant cable: a U scenario of
diagrams/mass_spring.yaml converges on the physical cable too.

Until the scenario's plant registry knows `!MultibodyCable`, the test swaps the cable in for
the mass-spring plant where the diagram builder adds its plant (`dlo_drake.diagram._add_plant`),
so the run, its outcome and summary are the product's own.
"""

from pathlib import Path

import pytest

from dlo_drake import diagram, simulation
from dlo_drake.plants.multibody_cable import add_multibody_cable
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.scenario import load_scenario

_SCENARIOS = Path(__file__).resolve().parents[2] / "diagrams" / "mass_spring.yaml"


@pytest.fixture
def cable_plant(monkeypatch):
    """The diagram builder adds the MultibodyPlant cable as its plant."""

    def add_cable(builder, scenario, initial_points):
        plant, settled = add_multibody_cable(
            builder,
            MultibodyCable(),
            scenario.dlo_params(),
            initial_points,
            scenario.controller.period,
        )
        return plant, None, settled

    monkeypatch.setattr(diagram, "_add_plant", add_cable)


def test_u_scenario_converges_on_the_multibody_cable(cable_plant):
    """U2 (a mirrored quarter sine wave to U) reaches e_mean < 0.01 L on the physical cable."""
    scenario = load_scenario(_SCENARIOS, "U2")
    summary = simulation.run(scenario, name="U2").summary
    # A dict, or (from issue 14's run contract on) a RunSummary.
    summary = summary if isinstance(summary, dict) else summary.to_dict()
    print(
        f"U2 on MultibodyCable: {summary['outcome']}, {summary['iterations']} iterations, "
        f"e_mean {summary['e_mean_m'] * 1e3:.2f} mm"
    )
    assert summary["outcome"] == "converged", summary["reason"]
    assert summary["e_mean_m"] < 0.01 * scenario.dlo.length
