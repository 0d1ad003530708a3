import numpy as np
from golden import arc
from pydrake.systems.analysis import Simulator

from dlo_drake.dlo import DLO1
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
