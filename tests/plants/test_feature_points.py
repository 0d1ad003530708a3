from pathlib import Path

import numpy as np
import pytest
from golden import arc
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.plants.feature_points import FeaturePoints
from dlo_drake.scenario import load_scenario
from dlo_drake.shapes import ShapeError, resample_by_arc_length
from dlo_drake.simulation import run
from dlo_drake.task import plant_initial_shape, task_shapes

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"


def test_resample_golden_values_on_a_bent_polyline():
    """Equal fractions of the arc length of an L-shaped polyline (1 m then 1 m up)."""
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(
        resample_by_arc_length(curve, 5), [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]]
    )


def test_resample_keeps_the_points_of_an_equal_chord_shape():
    """A shape with equal segments resampled to its own N is itself; to 3N - 2 its every third
    point is an original one."""
    points = arc(10, 0.7, 2.0)
    np.testing.assert_allclose(resample_by_arc_length(points, 10), points, atol=1e-12)
    np.testing.assert_allclose(resample_by_arc_length(points, 28)[::3], points, atol=1e-12)


def test_resample_refuses_a_degenerate_curve():
    with pytest.raises(ShapeError, match="curve"):
        resample_by_arc_length(np.zeros((1, 2)), 5)


def test_feature_points_system_samples_the_plant_shape():
    """The system outputs the N feature points of the plant's 3N-point shape."""
    fine = arc(30, 0.7, 2.0)
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(fine.reshape(-1)))
    sampler = builder.AddSystem(FeaturePoints(30, 10))
    builder.Connect(source.get_output_port(), sampler.get_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    out = sampler.get_output_port().Eval(sampler.GetMyContextFromRoot(context))
    np.testing.assert_allclose(out.reshape(-1, 2), resample_by_arc_length(fine, 10))


def test_a_plant_with_3n_masses_runs_the_controller_at_n():
    """plant_dlo.num_points 30: the plant settles 30 masses, the controller and the summary see
    10 points, and the plant's initial shape is the same family for its own discretization."""
    scenario = load_scenario(MASS_SPRING, "U1", "{plant_dlo: {num_points: 30}}")
    initial, _ = task_shapes(scenario)
    fine = plant_initial_shape(scenario)
    assert fine.shape == (30, 2)
    np.testing.assert_allclose(resample_by_arc_length(fine, 10), initial, atol=2e-3)
    summary = run(scenario, name="U1").summary
    assert np.array(summary.final_points).shape == (10, 2)
    assert summary.plant_dlo["num_points"] == 30 and summary.converged
