"""The closed loop on the two simulated arms carrying the physical cable
(`!IiwaSim {dlo: multibody}`): the cable welded to the tools in the arms' own MultibodyPlant."""

from pathlib import Path

import numpy as np
import pytest

from dlo_drake import simulation
from dlo_drake.outcome import Outcome
from dlo_drake.scenario import load_scenario

_SCENARIOS = Path(__file__).resolve().parents[2] / "diagrams" / "iiwa_sim.yaml"
# The table top of models/dual_iiwa_table.dmd.yaml (table.sdf, 1.6 m x 1.2 m centred at
# (0.35, 0.1)): [x_min, x_max, y_min, y_max], m.
_TABLE = (-0.45, 1.15, -0.5, 0.7)


@pytest.mark.slow
def test_u1_converges_with_the_arms_carrying_the_physical_cable():
    """U1 (straight to U) converges on the arms carrying the physical cable; the cable never
    fell through the table or left a tool (that would be plant_failed), ends over the table,
    and no arm joint left its limits."""
    scenario = load_scenario(_SCENARIOS, "U1", "{plant: !IiwaSim {dlo: multibody}}")
    summary = simulation.run(scenario, name="U1").summary
    print(
        f"U1 on the arms' multibody cable: {summary.outcome}, {summary.iterations} iterations, "
        f"e_mean {summary.e_mean_m * 1e3:.2f} mm, wall {summary.wall_time_s:.1f} s for "
        f"{summary.simulated_time_s:.1f} s simulated"
    )
    assert summary.outcome == Outcome.CONVERGED, summary.reason
    assert summary.e_mean_m < scenario.threshold()
    points = np.asarray(summary.final_points)
    assert np.all((points[:, 0] > _TABLE[0]) & (points[:, 0] < _TABLE[1]))
    assert np.all((points[:, 1] > _TABLE[2]) & (points[:, 1] < _TABLE[3]))
    assert summary.joint_limit_violations == 0
