import numpy as np
import pytest
from golden import arc
from pydrake.systems.analysis import Simulator

from dlo_drake.planning.isg import generate_intermediary_shapes
from dlo_drake.planning.isg_system import IntermediaryShapePlanner

N, L = 10, 0.7
INITIAL = arc(N, L, 3.0)
DESIRED = arc(N, L, -3.0, start=(0.05, 0.0))


def make_planner(method="isg"):
    return IntermediaryShapePlanner(
        DESIRED,
        step=0.01,
        method=method,
        pivot="norm",
        period=1.0,
        intermediary_tolerance=0.005,
        iterations_per_intermediary=20,
        threshold=0.007,
        budget_per_shape=20,
    )


def test_plans_from_the_measured_points_at_initialization():
    """At initialization the plan is ISG from the dlo_points input, and the first target is
    the first intermediary shape."""
    planner = make_planner()
    context = planner.CreateDefaultContext()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    planner.ExecuteInitializationEvents(context)
    expected = generate_intermediary_shapes(INITIAL, DESIRED, 0.01)
    np.testing.assert_array_equal(planner.plan(context).shapes, expected)
    np.testing.assert_array_equal(planner.GetOutputPort("planned_shapes").Eval(context), expected)
    np.testing.assert_array_equal(
        planner.GetOutputPort("target_points").Eval(context), expected[0].reshape(-1)
    )
    np.testing.assert_array_equal(
        planner.GetOutputPort("desired_points").Eval(context), DESIRED.reshape(-1)
    )
    K = len(expected)
    np.testing.assert_array_equal(planner.GetOutputPort("plan_status").Eval(context), [1, K, 0])
    assert planner.GetOutputPort("done").Eval(context)[0] == 0.0
    assert planner.plan(context).settings.iteration_budget == 20 * K


def test_counts_iterations_and_advances_after_the_cap():
    """With the points never moving, each target is left after 20 iterations."""
    planner = make_planner()
    simulator = Simulator(planner)
    context = simulator.get_mutable_context()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    simulator.Initialize()
    simulator.AdvanceTo(20.5)  # ticks at t = 0, 1, ..., 20
    status = planner.GetOutputPort("plan_status").Eval(context)
    # 21 iterations: 20 on the first target, then one more on the second.
    np.testing.assert_array_equal(status[[0, 2]], [2, 21])


def test_done_when_the_points_reach_the_desired_shape():
    """With the points at the desired shape, done holds on the final target."""
    planner = make_planner(method="none")
    context = planner.CreateDefaultContext()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    planner.ExecuteInitializationEvents(context)
    assert planner.GetOutputPort("done").Eval(context)[0] == 0.0
    planner.GetInputPort("dlo_points").FixValue(context, DESIRED.reshape(-1))
    assert planner.GetOutputPort("done").Eval(context)[0] == 1.0


def test_retarget_plans_from_the_measured_points_and_starts_afresh():
    """retarget plans ISG from the points measured then to the new desired shape, serves its
    first shape, and restarts the scheme: target 1, no iterations, a budget of 20 K."""
    planner = make_planner()
    simulator = Simulator(planner)
    context = simulator.get_mutable_context()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    simulator.Initialize()
    simulator.AdvanceTo(30.0)  # On the second target, 30 iterations counted.
    assert planner.GetOutputPort("plan_status").Eval(context)[2] == 30
    measured = arc(N, L, 1.0, start=(0.02, 0.01))
    planner.GetInputPort("dlo_points").FixValue(context, measured.reshape(-1))
    new_desired = arc(N, L, -1.5, start=(0.08, -0.02))
    planner.retarget(context, new_desired)
    expected = generate_intermediary_shapes(measured, new_desired, 0.01)
    K = len(expected)
    assert K > 3
    np.testing.assert_array_equal(planner.plan(context).shapes, expected)
    np.testing.assert_array_equal(planner.GetOutputPort("planned_shapes").Eval(context), expected)
    np.testing.assert_array_equal(
        planner.GetOutputPort("desired_points").Eval(context), new_desired.reshape(-1)
    )
    np.testing.assert_array_equal(
        planner.GetOutputPort("target_points").Eval(context), expected[0].reshape(-1)
    )
    np.testing.assert_array_equal(planner.GetOutputPort("plan_status").Eval(context), [1, K, 0])
    assert planner.plan(context).settings.iteration_budget == 20 * K
    simulator.AdvanceTo(40.5)  # The ticks at t = 30, ..., 40 count on the new plan.
    np.testing.assert_array_equal(planner.GetOutputPort("plan_status").Eval(context), [1, K, 11])


def test_retarget_after_done_resumes_counting():
    """A planner done with its desired shape (no more iterations counted) counts again once
    retargeted, and is done again when the points reach the new desired shape."""
    planner = make_planner(method="none")
    simulator = Simulator(planner)
    context = simulator.get_mutable_context()
    planner.GetInputPort("dlo_points").FixValue(context, DESIRED.reshape(-1))
    simulator.Initialize()
    simulator.AdvanceTo(5.5)
    assert planner.GetOutputPort("done").Eval(context)[0] == 1.0
    assert planner.GetOutputPort("plan_status").Eval(context)[2] == 0
    planner.retarget(context, INITIAL)
    assert planner.GetOutputPort("done").Eval(context)[0] == 0.0
    simulator.AdvanceTo(8.5)  # Ticks at t = 6, 7, 8.
    assert planner.GetOutputPort("plan_status").Eval(context)[2] == 3
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    assert planner.GetOutputPort("done").Eval(context)[0] == 1.0


@pytest.mark.parametrize(
    "desired, expected",
    [
        (np.zeros((N - 1, 2)), r"must be 10 \[x, y\] points, got an array of shape \(9, 2\)$"),
        (np.full((N, 2), np.nan), "the desired shape has non-finite coordinates$"),
    ],
)
def test_retarget_rejects_a_desired_shape_of_another_size_or_not_finite(desired, expected):
    """retarget says what the desired shape must be, and leaves the plan as it was."""
    planner = make_planner()
    context = planner.CreateDefaultContext()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    planner.ExecuteInitializationEvents(context)
    before = planner.plan(context)
    with pytest.raises(ValueError, match=expected):
        planner.retarget(context, desired)
    assert planner.plan(context) is before
