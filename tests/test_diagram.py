from pathlib import Path

import numpy as np
import pytest

from dlo_drake.diagram import build_diagram
from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.simulation import run
from dlo_drake.task import task_shapes

MASS_SPRING = Path(__file__).parents[1] / "diagrams" / "mass_spring.yaml"
EXPORTED = {
    "dlo_points",
    "gripper_poses",
    "target_points",
    "desired_points",
    "done",
    "plan_status",
    "planned_shapes",
    "gripper_velocity_command",
    "solver_status",
}


def test_diagram_exports_the_named_ports():
    """The closed loop exports the architecture's port names."""
    scenario = load_scenario(MASS_SPRING, "U1")
    loop = build_diagram(scenario, *task_shapes(scenario))
    names = {
        loop.diagram.get_output_port(i).get_name() for i in range(loop.diagram.num_output_ports())
    }
    assert names == EXPORTED


def test_u1_converges_from_yaml():
    """U1 from the shipped file converges below 0.01 L within the 20 K budget, and the final
    shape is the plant's."""
    result = run(load_scenario(MASS_SPRING, "U1"), name="U1")
    summary = result.summary
    assert summary.converged, summary.e_mean_m
    assert summary.iterations <= 20 * summary.num_shapes
    final = np.asarray(summary.final_points)
    np.testing.assert_allclose(
        np.linalg.norm(final - summary.desired_points, axis=1).mean(), summary.e_mean_m
    )
    # One sample per control tick, the first the settled initial shape, the last the final
    # one (the run stops at the tick where it is done).
    record = result.record
    assert len(record.points) == summary.iterations + 1
    np.testing.assert_allclose(record.points[0], summary.settled_initial_points)
    np.testing.assert_allclose(record.points[-1], final)
    assert [m["iteration"] for m in record.metrics] == list(range(summary.iterations + 1))
    assert record.metrics[-1]["e_mean_m"] == summary.e_mean_m


@pytest.mark.slow
@pytest.mark.parametrize("name", scenario_names(MASS_SPRING))
def test_every_shipped_scenario_converges(name):
    """Each shipped scenario (DLO1, N = 10, ISG) converges within the 20 K budget."""
    summary = run(load_scenario(MASS_SPRING, name), name=name).summary
    assert summary.converged, f"{name}: e_mean {summary.e_mean_m * 1e3:.2f} mm"
    assert summary.failed_solves == 0


def test_u1_converges_on_the_simulated_arms():
    """U1 from diagrams/iiwa_sim.yaml converges on the two simulated iiwa arms with the same
    controller and ports, within the joint position and velocity limits."""
    iiwa_sim = MASS_SPRING.with_name("iiwa_sim.yaml")
    scenario = load_scenario(iiwa_sim, "U1")
    loop = build_diagram(scenario, *task_shapes(scenario))
    names = {
        loop.diagram.get_output_port(i).get_name() for i in range(loop.diagram.num_output_ports())
    }
    assert EXPORTED <= names
    summary = run(scenario, name="U1").summary
    assert summary.converged, summary.e_mean_m
    assert summary.joint_limit_violations == 0
    assert 0 < summary.max_joint_speed_fraction <= 1


def test_closed_loop_handles_of_the_mass_spring_loop():
    """The mass-spring loop has no VFP, fault, joint-limit status or LCM links, its true
    points are the loop's, and its simulator settings are the scenario's."""
    from pydrake.systems.analysis import SimulatorConfig

    scenario = load_scenario(MASS_SPRING, "U1")
    loop = build_diagram(scenario, *task_shapes(scenario))
    context = loop.diagram.CreateDefaultContext()
    assert loop.shape_source.vfp is None and not loop.measures_from_frames
    assert not loop.fault(context) and loop.fault_message(context) is None
    assert loop.joint_limit_status(context) is None and loop.lcm_link_counts(context) is None
    np.testing.assert_array_equal(
        loop.true_dlo_points(context).reshape(-1),
        loop.diagram.GetOutputPort("dlo_points").Eval(context),
    )
    assert repr(loop.simulator_config) == repr(SimulatorConfig())


def test_the_builder_does_not_make_the_plant_shape():
    """With a plant_dlo of another N the plant's initial shape is an input, not recomputed."""
    from dlo_drake.task import plant_initial_shape

    scenario = load_scenario(MASS_SPRING, "U1", "{plant_dlo: {num_points: 15}}")
    with pytest.raises(ValueError, match="plant_initial_points"):
        build_diagram(scenario, *task_shapes(scenario))
    loop = build_diagram(
        scenario, *task_shapes(scenario), plant_initial_points=plant_initial_shape(scenario)
    )
    assert loop.settled_initial_points.shape == (10, 2)  # sampled at the controller's N
    assert loop.plant.settled_initial_points().shape == (15, 2)
