"""The named status views name the entries the planner and controller write."""

import numpy as np
from golden import arc
from pydrake.systems.analysis import Simulator

from dlo_drake.control.controller import ShapeController
from dlo_drake.planning.isg_system import IntermediaryShapePlanner
from dlo_drake.status import PlanStatus, SolverStatus, flag, is_set

N, L = 10, 0.7
INITIAL = arc(N, L, 3.0)
DESIRED = arc(N, L, -3.0, start=(0.05, 0.0))


def test_flags_encode_and_decode():
    """flag() gives [1.0] / [0.0] and is_set() reads them back."""
    assert list(flag(True)) == [1.0] and list(flag(False)) == [0.0]
    assert is_set(flag(True)) and not is_set(flag(False))


def test_plan_status_names_the_planner_entries():
    """PlanStatus of the planner's first output: target 1 of K planned shapes, 0 iterations."""
    planner = IntermediaryShapePlanner(
        DESIRED,
        step=0.01,
        method="isg",
        pivot="norm",
        period=1.0,
        intermediary_tolerance=0.005,
        iterations_per_intermediary=20,
        threshold=0.007,
        budget_per_shape=20,
    )
    context = planner.CreateDefaultContext()
    planner.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    planner.ExecuteInitializationEvents(context)
    status = PlanStatus(planner.GetOutputPort("plan_status").Eval(context))
    assert status.kappa == 1
    assert status.num_shapes == len(planner.plan(context).shapes) > 1
    assert status.iterations == 0
    assert not is_set(planner.GetOutputPort("done").Eval(context))


def test_solver_status_names_the_controller_entries():
    """SolverStatus after one tick without a valid shape: held once, nothing solved."""
    controller = ShapeController(
        num_points=N,
        segment_length=L / (N - 1),
        period=0.5,
        max_linear_speed=0.03,
        max_angular_speed=0.08,
    )
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    controller.GetInputPort("dlo_points").FixValue(context, INITIAL.reshape(-1))
    controller.GetInputPort("gripper_poses").FixValue(context, np.zeros(6))
    controller.GetInputPort("target_points").FixValue(context, DESIRED.reshape(-1))
    controller.GetInputPort("done").FixValue(context, flag(False))
    controller.GetInputPort("shape_valid").FixValue(context, flag(False))
    simulator.AdvanceTo(0.25)  # the tick at t = 0
    status = SolverStatus(controller.GetOutputPort("solver_status").Eval(context))
    assert (status.held_ticks, status.failed_solves, status.success) == (1, 0, 0)
