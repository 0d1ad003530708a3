import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from dlo_drake.dlo import DLO1
from dlo_drake.geometry import gripper_transform
from dlo_drake.plants.clamp_pose_sensor import planar_pose
from dlo_drake.plants.iiwa_station import FRONT_CAMERA, IiwaStation, StationError
from dlo_drake.plants.joint_limit_monitor import limit_status
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.plants.planar_command import PlanarCommandIntegrator
from dlo_drake.scenario import IiwaSim
from dlo_drake.shapes import family_shape

STRAIGHT = family_shape("I", DLO1.length, DLO1.num_points)


def test_planar_pose_inverts_gripper_transform():
    """planar_pose reads back (x, y, phi) of a clamp frame posed by gripper_transform, and
    ignores a tilt of the tool about its heading."""
    for planar in ((0.1, -0.2, 0.3), (0.5, 0.4, -2.9), (0.0, 0.0, np.pi)):
        X = gripper_transform(*planar, 0.05)
        np.testing.assert_allclose(planar_pose(X), planar, atol=1e-12)
        tilted = X @ RigidTransform(RotationMatrix.MakeXRotation(0.2), [0, 0, 0])
        np.testing.assert_allclose(planar_pose(tilted), planar, atol=1e-12)


def test_command_integrator_advances_by_v_dt():
    """The desired poses move by v dt per period and the clamp targets follow them."""
    start = np.array([0.0, 0.0, 0.0, 0.7, 0.0, np.pi])
    system = PlanarCommandIntegrator(start, 0.05, 0.005)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    velocity = np.array([0.01, -0.02, 0.05, 0.0, 0.03, -0.08])
    system.GetInputPort("gripper_velocity_command").FixValue(context, velocity)
    simulator.AdvanceTo(0.0999)  # updates at t = 0, 0.005, ..., 0.095: 20 of them
    poses = system.GetOutputPort("desired_gripper_poses").Eval(context)
    np.testing.assert_allclose(poses, start + 20 * 0.005 * velocity, atol=1e-12)
    X = system.GetOutputPort("X_WC_desired_right").Eval(context)
    np.testing.assert_allclose(planar_pose(X), poses[3:], atol=1e-12)
    assert X.translation()[2] == 0.05


def test_limit_status():
    """A sample outside the position limits counts, and the speed fraction is max |v|/limit."""
    lower, upper, speed = -np.ones(3), np.ones(3), np.array([1.0, 2.0, 4.0])
    assert limit_status(np.zeros(3), np.array([0.5, -1.0, 1.0]), lower, upper, speed) == (
        False,
        0.5,
    )
    assert limit_status(np.array([0, 1.01, 0]), np.zeros(3), lower, upper, speed)[0]


@pytest.fixture(scope="module")
def station():
    return IiwaStation(IiwaSim(), DLO1, STRAIGHT)


def test_arms_start_at_the_initial_clamp_poses(station):
    """Both clamps start at the initial shape's clamp poses (IK to 0.1 mm, 1 mrad) and the
    DLO starts settled between them."""
    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context)
    measured = station.diagram.GetOutputPort("gripper_poses").Eval(context)
    expected = gripper_poses_from_points(STRAIGHT)
    np.testing.assert_allclose(measured[[0, 1, 3, 4]], expected[[0, 1, 3, 4]], atol=2e-4)
    heading_error = np.angle(np.exp(1j * (measured[[2, 5]] - expected[[2, 5]])))
    np.testing.assert_allclose(heading_error, 0.0, atol=2e-3)
    points = station.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(points, station.settled_initial_points)


def test_arms_hold_still_without_a_command_and_follow_one(station):
    """With zero command the clamps do not move (no start-up jump); a constant planar velocity
    moves the measured clamp poses by v t within a few mm, inside the joint limits."""
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    station.set_initial_state(context)
    command = station.diagram.GetInputPort("gripper_velocity_command")
    command.FixValue(context, np.zeros(6))
    start = station.diagram.GetOutputPort("gripper_poses").Eval(context).copy()
    simulator.AdvanceTo(0.5)
    still = station.diagram.GetOutputPort("gripper_poses").Eval(context)
    np.testing.assert_allclose(still, start, atol=5e-4)
    velocity = np.array([0.02, 0.02, 0.05, -0.02, 0.01, -0.05])
    command.FixValue(context, velocity)
    simulator.AdvanceTo(2.5)
    moved = station.diagram.GetOutputPort("gripper_poses").Eval(context)
    np.testing.assert_allclose(moved, still + 2.0 * velocity, atol=3e-3)
    violations, fastest, samples = station.diagram.GetOutputPort("joint_limit_status").Eval(context)
    assert violations == 0 and 0 < fastest < 1 and samples > 400


def test_unreachable_initial_pose_is_a_clear_error():
    """An initial shape out of the arms' reach raises StationError naming the arm."""
    far = STRAIGHT + np.array([3.0, 0.0])
    with pytest.raises(StationError, match="iiwa_left.*out of its reach"):
        IiwaStation(IiwaSim(), DLO1, far)


def test_missing_directives_file_is_a_clear_error():
    """A directives path that does not exist raises StationError naming plant.directives."""
    with pytest.raises(StationError, match="plant.directives"):
        IiwaStation(IiwaSim(directives="/nonexistent/arms.dmd.yaml"), DLO1, STRAIGHT)


def test_station_with_a_camera_renders_its_scene():
    """With a camera the station exports `color_image` (the camera's size, RGBA) beside the
    same DLO and gripper ports, and the camera's calibration is on the DLO plane."""
    station = IiwaStation(IiwaSim(), DLO1, STRAIGHT, camera=FRONT_CAMERA)
    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context)
    image = station.diagram.GetOutputPort("color_image").Eval(context)
    assert (image.width(), image.height()) == (FRONT_CAMERA.width, FRONT_CAMERA.height_px)
    points = station.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(points, station.settled_initial_points)
    pixels = station.camera_calibration().to_pixels(points)
    expected = FRONT_CAMERA.calibration(IiwaSim().clamp_height).to_pixels(points)
    np.testing.assert_allclose(pixels, expected)
