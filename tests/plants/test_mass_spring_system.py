import numpy as np
from golden import arc
from pydrake.systems.analysis import Simulator

from dlo_drake.dlo import DLO1
from dlo_drake.plants.gripper_slip import Slip, clamp_poses
from dlo_drake.plants.mass_spring import clamp_points, gripper_poses_from_points
from dlo_drake.plants.mass_spring_system import MassSpringPlant

INITIAL = arc(10, DLO1.length, 2.0)


def test_default_state_is_the_settled_initial_shape():
    """The outputs start at the initial clamp poses and the equilibrium settled from the
    initial shape."""
    poses = gripper_poses_from_points(INITIAL)
    plant = MassSpringPlant(DLO1, INITIAL, poses, period=1.0)
    context = plant.CreateDefaultContext()
    np.testing.assert_array_equal(plant.GetOutputPort("gripper_poses").Eval(context), poses)
    points = plant.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(points, plant.model.equilibrium(poses, INITIAL))
    np.testing.assert_allclose(points, plant.settled_initial_points())


def test_integrates_the_command_half_a_period_after_each_tick():
    """At t = dt/2 the poses move by v dt and the points settle to the new clamps."""
    poses = gripper_poses_from_points(INITIAL)
    plant = MassSpringPlant(DLO1, INITIAL, poses, period=1.0)
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    velocity = np.array([0.01, -0.02, 0.05, -0.01, 0.0, -0.03])
    plant.GetInputPort("gripper_velocity_command").FixValue(context, velocity)
    simulator.AdvanceTo(0.4)
    np.testing.assert_array_equal(plant.GetOutputPort("gripper_poses").Eval(context), poses)
    simulator.AdvanceTo(0.6)
    moved = plant.GetOutputPort("gripper_poses").Eval(context)
    np.testing.assert_allclose(moved, poses + velocity)
    points = plant.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(points[[0, 1, -2, -1]], clamp_points(moved, DLO1.segment_length))


def test_a_slip_turns_the_dlo_end_in_the_tool_from_its_time_on():
    """Before the slip the DLO leaves gripper 2 along its heading; from the slip's time on it
    leaves it 5 deg off (counter-clockwise), while the gripper's pose output does not move."""
    poses = gripper_poses_from_points(INITIAL)
    angle = np.deg2rad(5.0)
    plant = MassSpringPlant(DLO1, INITIAL, poses, period=1.0, slips=(Slip(2.0, 2, angle),))
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.GetInputPort("gripper_velocity_command").FixValue(context, np.zeros(6))

    def end_heading() -> float:
        points = plant.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
        return np.arctan2(*(points[-2] - points[-1])[::-1])

    simulator.AdvanceTo(1.9)  # updates at 0.5 and 1.5: before the slip
    assert abs(end_heading() - poses[5]) < 1e-9
    simulator.AdvanceTo(2.6)  # the update at 2.5
    assert abs(end_heading() - (poses[5] + angle)) < 1e-9
    np.testing.assert_array_equal(plant.GetOutputPort("gripper_poses").Eval(context), poses)


def test_clamp_poses_add_the_slips_that_have_happened():
    """Golden values: each slip adds its angle to its gripper's heading once its time came."""
    slips = (Slip(1.0, 1, 0.1), Slip(3.0, 2, -0.2), Slip(3.0, 1, 0.05))
    poses = np.arange(6.0)
    np.testing.assert_array_equal(clamp_poses(poses, slips, 0.5), poses)
    np.testing.assert_allclose(clamp_poses(poses, slips, 1.0), [0, 1, 2.1, 3, 4, 5])
    np.testing.assert_allclose(clamp_poses(poses, slips, 3.0), [0, 1, 2.15, 3, 4, 4.8])
