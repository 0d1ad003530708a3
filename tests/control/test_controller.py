import numpy as np
import pytest
from golden import arc
from pydrake.systems.analysis import Simulator

from dlo_drake.control.controller import ShapeController

N, L = 10, 0.7
POINTS = arc(N, L, 2.0)
TARGET = POINTS + np.array([0.05, -0.02])


def poses_of(points):
    d1, d2 = points[1] - points[0], points[-2] - points[-1]
    return np.array([*points[0], np.arctan2(d1[1], d1[0]), *points[-1], np.arctan2(d2[1], d2[0])])


def run_controller(
    done: float,
    broyden_rate=0.0,
    shape_valid: float | None = None,
    target=TARGET,
    cost="sum_of_norms",
    solver="clarabel",
):
    controller = ShapeController(
        num_points=N,
        segment_length=L / (N - 1),
        period=0.5,
        max_linear_speed=0.03,
        max_angular_speed=0.08,
        broyden_rate=broyden_rate,
        cost=cost,
        solver=solver,
    )
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    controller.GetInputPort("dlo_points").FixValue(context, POINTS.reshape(-1))
    controller.GetInputPort("gripper_poses").FixValue(context, poses_of(POINTS))
    controller.GetInputPort("target_points").FixValue(context, target.reshape(-1))
    controller.GetInputPort("done").FixValue(context, [done])
    if shape_valid is not None:
        controller.GetInputPort("shape_valid").FixValue(context, [shape_valid])
    simulator.AdvanceTo(0.25)  # the solve at t = 0
    return controller, context


def test_command_is_bounded_and_heads_for_the_target():
    """The held command respects the speed limits and moves both grippers towards a target
    that is a pure translation."""
    controller, context = run_controller(done=0.0)
    command = controller.GetOutputPort("gripper_velocity_command").Eval(context)
    limits = np.array([0.03, 0.03, 0.08] * 2)
    assert np.all(np.abs(command) <= limits)
    direction = np.array([0.05, -0.02]) / np.linalg.norm([0.05, -0.02])
    assert command[:2] @ direction > 0.02 and command[3:5] @ direction > 0.02
    status = controller.GetOutputPort("solver_status").Eval(context)
    assert status[1] == 1.0 and status[2] == 0.0


def test_holds_still_without_a_valid_shape_and_counts_it():
    """With shape_valid 0 nothing is solved on the stale points: zero command, one held tick
    per period, no solve recorded; a valid shape moves again."""
    controller, context = run_controller(done=0.0, shape_valid=0.0)
    command = controller.GetOutputPort("gripper_velocity_command")
    np.testing.assert_array_equal(command.Eval(context), np.zeros(6))
    status = controller.GetOutputPort("solver_status").Eval(context)
    np.testing.assert_array_equal(status, [0.0, 0.0, 0.0, 1.0, 0.0])
    controller.GetInputPort("shape_valid").FixValue(context, [1.0])
    simulator = Simulator(controller, context)
    simulator.AdvanceTo(0.75)  # the solve at t = 0.5
    assert np.abs(command.Eval(context)).max() > 0.02
    status = controller.GetOutputPort("solver_status").Eval(context)
    assert status[1] == 1.0 and status[3] == 1.0


def test_holds_still_when_done():
    """When done the command is zero."""
    controller, context = run_controller(done=1.0)
    np.testing.assert_array_equal(
        controller.GetOutputPort("gripper_velocity_command").Eval(context), np.zeros(6)
    )


@pytest.mark.parametrize(
    "cost, solver",
    [("sum_of_norms", "clarabel"), ("sum_of_norms", "scs"), ("squared", "osqp")],
)
def test_a_failed_solve_commands_zero_and_counts_it(cost, solver):
    """A NaN in target_points makes the real solver fail: the command leaving the controller
    is exactly zero (the grippers hold), the status says failure and counts it, and the next
    solve on a valid target moves again."""
    corrupt = TARGET.copy()
    corrupt[4, 1] = np.nan
    controller, context = run_controller(done=0.0, target=corrupt, cost=cost, solver=solver)
    command = controller.GetOutputPort("gripper_velocity_command")
    np.testing.assert_array_equal(command.Eval(context), np.zeros(6))
    status = controller.GetOutputPort("solver_status").Eval(context)
    np.testing.assert_array_equal(status[1:4], [0.0, 1.0, 0.0])
    controller.GetInputPort("target_points").FixValue(context, TARGET.reshape(-1))
    Simulator(controller, context).AdvanceTo(0.75)  # the solve at t = 0.5
    assert np.abs(command.Eval(context)).max() > 0.02
    status = controller.GetOutputPort("solver_status").Eval(context)
    np.testing.assert_array_equal(status[1:4], [1.0, 1.0, 0.0])
