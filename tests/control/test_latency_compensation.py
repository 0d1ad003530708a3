"""The controller's latency compensation: the poses a late shape was measured at, and a loop that
converges on shapes a control period late only with it."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.control.controller import HISTORY_PERIOD_S, HISTORY_S, ShapeController
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run
from dlo_drake.status import SolverStatus
from dlo_drake.studies.base import DEFAULT_SCENARIO_FILE

N = 4


class MovingPoses(LeafSystem):
    """Gripper poses [t, 0, 0, 1 + 2 t, 0, 0] (m, rad) at time t."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort(
            "poses",
            6,
            lambda context, out: out.SetFromVector(
                [context.get_time(), 0, 0, 1 + 2 * context.get_time(), 0, 0]
            ),
        )


def controller_after(seconds: float):
    builder = DiagramBuilder()
    controller = builder.AddSystem(
        ShapeController(
            num_points=N, segment_length=0.1, period=1.0, max_linear_speed=0.03,
            max_angular_speed=0.08, compensate_latency=True,
        )
    )  # fmt: skip
    line = np.column_stack([np.linspace(0, 0.3, N), np.zeros(N)]).reshape(-1)
    for name, value in (("dlo_points", line), ("target_points", line), ("done", [0.0])):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), controller.GetInputPort(name))
    time_source = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(time_source.get_output_port(), controller.GetInputPort("shape_time"))
    poses = builder.AddSystem(MovingPoses())
    builder.Connect(poses.get_output_port(), controller.GetInputPort("gripper_poses"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(seconds)
    return controller, controller.GetMyContextFromRoot(simulator.get_context())


def test_the_poses_of_a_past_time_are_those_recorded_last_before_it():
    controller, context = controller_after(2.0)
    for time in (0.0, 0.5, 1.234, 1.99):
        recorded = np.floor(time / HISTORY_PERIOD_S + 1e-9) * HISTORY_PERIOD_S
        np.testing.assert_allclose(
            controller.poses_at(context, time), [recorded, 0, 0, 1 + 2 * recorded, 0, 0]
        )
    # After the last record: the poses now (t = 2 s).
    np.testing.assert_allclose(controller.poses_at(context, 2.5), [2, 0, 0, 5, 0, 0])


def test_the_status_gives_the_age_of_the_shape_solved_from():
    """Shapes measured at t = 0; the last solve at t = 2 s (period 1 s): 2 s old."""
    controller, context = controller_after(2.5)
    status = SolverStatus(controller.GetOutputPort("solver_status").Eval(context))
    assert status.shape_age_s == 2.0


def test_a_time_older_than_the_history_gets_its_oldest_record():
    controller, context = controller_after(HISTORY_S + 1.0)
    oldest = controller.poses_at(context, -10.0)
    # The history holds HISTORY_S s of records: the oldest is from about 1 s.
    assert oldest[0] == pytest.approx(1.0, abs=HISTORY_PERIOD_S + 1e-9)


@pytest.mark.parametrize("scenario", ["S1", "M1"])
def test_shapes_a_period_late_converge_only_with_the_compensation(scenario):
    late = "{shape_source: !GroundTruth {latency: 1.0}}"
    compensated = run(load_scenario(DEFAULT_SCENARIO_FILE, scenario, late), name=scenario)
    plain = run(
        load_scenario(
            DEFAULT_SCENARIO_FILE,
            scenario,
            "{shape_source: !GroundTruth {latency: 1.0}, controller: {compensate_latency: false}}",
        ),
        name=scenario,
    )
    assert compensated.summary.converged
    assert not plain.summary.converged
