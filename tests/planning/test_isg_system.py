import numpy as np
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
