"""The closed loop (planner + shape controller) on the MultibodyPlant cable: a U scenario of
diagrams/mass_spring.yaml converges on the physical cable too, chosen by the scenario alone."""

from pathlib import Path

from dlo_drake import simulation
from dlo_drake.outcome import Outcome
from dlo_drake.scenario import load_scenario

_SCENARIOS = Path(__file__).resolve().parents[2] / "diagrams" / "mass_spring.yaml"


def test_u_scenario_converges_on_the_multibody_cable():
    """U2 (a mirrored quarter sine wave to U) reaches e_mean < 0.01 L on the physical cable,
    `plant: !MultibodyCable {}` being the only change."""
    scenario = load_scenario(_SCENARIOS, "U2", "{plant: !MultibodyCable {}}")
    summary = simulation.run(scenario, name="U2").summary
    print(
        f"U2 on MultibodyCable: {summary.outcome}, {summary.iterations} iterations, "
        f"e_mean {summary.e_mean_m * 1e3:.2f} mm"
    )
    assert summary.outcome == Outcome.CONVERGED, summary.reason
    assert summary.e_mean_m < 0.01 * scenario.dlo.length
