"""Tests of the MultibodyPlant cable plant: its statics against the mass-spring model and the
elastica, gravity and friction, its ports, and its failures."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from scipy.special import ellipe, ellipk

from dlo_drake.dlo import DLO1
from dlo_drake.errors import UserError
from dlo_drake.plants.mass_spring import EquilibriumError, MassSpringModel, clamp_points
from dlo_drake.plants.multibody_cable import MultibodyCablePlant, add_multibody_cable
from dlo_drake.plants.multibody_cable_chain import cylinder_mass
from dlo_drake.plants.multibody_cable_config import CableConfigError, MultibodyCable
from dlo_drake.shapes import family_shape

# First symmetric clamped-clamped buckling mode with parameter m (see test_mass_spring.py).
_M = 0.5
_CHORD = DLO1.length * (2 * ellipe(_M) / ellipk(_M) - 1)  # a / L = 2 E(m) / K(m) - 1
_HEIGHT = math.sqrt(_M) * DLO1.length / ellipk(_M)  # h = sqrt(m) L / K(m)
_ARCH_POSES = np.array([0.0, 0.0, 0.0, _CHORD, 0.0, np.pi])


@pytest.fixture(scope="module")
def arch():
    """The mass-spring equilibrium of the buckled rod at N = 10, tangents along the chord."""
    s = np.linspace(0.0, 1.0, DLO1.num_points)
    guess = np.stack([_CHORD * s, 0.05 * DLO1.length * np.sin(np.pi * s) ** 2], axis=1)
    return MassSpringModel(DLO1).equilibrium(_ARCH_POSES, guess)


@pytest.fixture(scope="module")
def u_plant():
    """The default cable laid in the U shape and settled."""
    return MultibodyCablePlant(MultibodyCable(), DLO1, _u_shape(), period=1.0)


def _u_shape():
    return family_shape("U", DLO1.length, DLO1.num_points)


def _mid_height(plant) -> float:
    """The settled chain's centreline height (y) at half its arc length, m."""
    centreline = plant.model.centreline(plant.physics_context)
    xy = centreline[:, :2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    return float(np.interp(0.5 * arc[-1], arc, xy[:, 1]))


def _frictionless(k: int) -> MultibodyCable:
    return MultibodyCable(links_per_segment=k, friction=0.0)


def _run(plant, velocities, state=None):
    """Step the physics through a list of held velocities (one per period) from the settled
    state; returns the last (state, points, poses)."""
    model = plant.model
    context = plant.physics_context
    if state is None:
        state = model.plant.GetPositionsAndVelocities(context)
    desired = model.gripper_poses(context)
    time, points, poses = 10.0, None, None
    for velocity in velocities:
        state, points, poses = plant.step(state, desired, np.asarray(velocity), time)
        desired = desired + np.asarray(velocity)
        time += 1.0
    return state, points, poses


def test_one_link_per_segment_without_friction_is_the_mass_spring_model(arch):
    """With k = 1 and no friction the settled chain is the mass-spring equilibrium (< 0.5 mm):
    the same clamped segments and bending hinges, and shape independent of the stiffness."""
    plant = MultibodyCablePlant(_frictionless(1), DLO1, arch, period=1.0)
    distances = np.linalg.norm(plant.settled_initial_points() - arch, axis=1)
    assert np.max(distances) < 0.5e-3


def test_frictionless_arch_converges_to_the_elastica(arch):
    """The buckled arch's mid-span height approaches sqrt(m) L / K(m) at first order in the link
    length: within 17 %, 5 % and 2.5 % for k = 1, 2, 4 links per segment."""
    errors = []
    for k, tolerance in ((1, 0.17), (2, 0.05), (4, 0.025)):
        plant = MultibodyCablePlant(_frictionless(k), DLO1, arch, period=1.0)
        error = abs(_mid_height(plant) - _HEIGHT) / _HEIGHT
        assert error < tolerance, (k, error)
        errors.append(error)
    assert errors[2] < 0.6 * errors[1] < 0.6 * 0.4 * errors[0]


def test_frictionless_settled_shape_does_not_depend_on_youngs_modulus(arch):
    """Without friction, E +- 30 % moves the settled arch by less than 0.05 mm."""
    shapes = [
        MultibodyCablePlant(
            _frictionless(2),
            dataclasses.replace(DLO1, youngs_modulus=DLO1.youngs_modulus * factor),
            arch,
            period=1.0,
        ).settled_initial_points()
        for factor in (0.7, 1.3)
    ]
    assert np.max(np.linalg.norm(shapes[0] - shapes[1], axis=1)) < 0.05e-3


def test_with_friction_youngs_modulus_changes_the_settled_shape():
    """On the table with friction, the laid U settles where friction balances the bending
    forces, so a cable 30 % stiffer or softer settles elsewhere (by more than 0.05 mm)."""
    shapes = [
        MultibodyCablePlant(
            MultibodyCable(),
            dataclasses.replace(DLO1, youngs_modulus=DLO1.youngs_modulus * factor),
            _u_shape(),
            period=1.0,
        ).settled_initial_points()
        for factor in (0.7, 1.3)
    ]
    assert np.max(np.linalg.norm(shapes[0] - shapes[1], axis=1)) > 0.05e-3


def test_gravity_keeps_the_cable_on_the_table(u_plant):
    """The links rest on the table (centreline within 0.05 mm of z = d/2) and the table carries
    most of the free links' weight (the tools carry the rest through the end links)."""
    model = u_plant.model
    context = u_plant.physics_context
    z = model.centreline(context)[:, 2]
    np.testing.assert_allclose(z, DLO1.diameter / 2, atol=0.05e-3)
    contacts = model.plant.get_contact_results_output_port().Eval(context)
    normal = sum(
        abs(contacts.point_pair_contact_info(i).contact_force()[2])
        for i in range(contacts.num_point_pair_contacts())
    )
    free_length = 2 * model.half_length * len(model.first_halves)
    weight = 9.81 * cylinder_mass(DLO1.diameter, free_length, model.config.density)
    assert 0.7 * weight < normal < 1.0 * weight


def test_friction_leaves_a_hysteresis_after_a_there_and_back_motion(u_plant):
    """Tool 2 moving 60 mm out and back leaves the U more than 0.3 mm off its start with
    friction, and returns it to within 0.05 mm without."""
    motion = [[0, 0, 0, 0.03, 0, 0]] * 2 + [[0, 0, 0, -0.03, 0, 0]] * 2 + [[0] * 6]
    _, points, _ = _run(u_plant, motion)
    assert np.max(np.linalg.norm(points - u_plant.settled_initial_points(), axis=1)) > 0.3e-3
    frictionless = MultibodyCablePlant(_frictionless(2), DLO1, _u_shape(), period=1.0)
    _, points, _ = _run(frictionless, [*motion, [0] * 6])
    distances = np.linalg.norm(points - frictionless.settled_initial_points(), axis=1)
    assert np.max(distances) < 0.05e-3


def test_ports_and_clamp_relation(u_plant):
    """The plant has the mass-spring plant's ports; c_1 and c_N are the tools' clamp points (to
    0.1 mm), c_2 and c_{N-1} near theirs (the cable bends past its clamped end link: within
    0.1 l_s) and the tools follow the held velocity over one period (to 1 mm, 2 mrad)."""
    context = u_plant.CreateDefaultContext()
    assert u_plant.get_input_port().get_name() == "gripper_velocity_command"
    velocity = np.array([0.02, -0.01, 0.05, -0.01, 0.02, -0.03])
    u_plant.get_input_port().FixValue(context, velocity)
    start = u_plant.GetOutputPort("gripper_poses").Eval(context).copy()
    context.SetDiscreteState(u_plant.EvalUniquePeriodicDiscreteUpdate(context))
    points = u_plant.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    poses = u_plant.GetOutputPort("gripper_poses").Eval(context)
    assert points.shape == (DLO1.num_points, 2)
    np.testing.assert_allclose(poses[[0, 1, 3, 4]], (start + velocity)[[0, 1, 3, 4]], atol=1e-3)
    np.testing.assert_allclose(poses[[2, 5]], (start + velocity)[[2, 5]], atol=2e-3)
    clamped = clamp_points(poses, DLO1.segment_length)
    np.testing.assert_allclose(points[[0, -1]], clamped[[0, 3]], atol=0.1e-3)
    np.testing.assert_allclose(points[[1, -2]], clamped[[1, 2]], atol=0.1 * DLO1.segment_length)


def test_pulling_the_cable_apart_fails_the_plant(u_plant):
    """Tools pulled 0.2 m further apart than the cable is long end in EquilibriumError."""
    with pytest.raises(EquilibriumError, match="multibody cable simulation failed"):
        _run(u_plant, [[-0.1, 0, 0, 0.1, 0, 0]] * 3)


def test_an_absurd_time_step_fails_the_plant():
    """A 0.5 s time step (not validated) blows the chain up: EquilibriumError, not a NaN."""
    config = dataclasses.replace(MultibodyCable(), time_step=0.5)
    with pytest.raises(EquilibriumError, match="off its tool|not finite|fell through|failed"):
        MultibodyCablePlant(config, DLO1, _u_shape(), period=1.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("links_per_segment", 0),
        ("links_per_segment", 1.5),
        ("contacts_per_link", 3),
        ("time_step", 0.0),
        ("time_step", 0.2),
        ("friction", -0.1),
        ("density", 0.0),
        ("damping_time", -1.0),
        ("contact_stiffness", float("nan")),
        ("settle_time", 0.0),
        ("max_stretch", -0.01),
    ],
)
def test_bad_fields_are_user_errors_naming_the_field(field, value):
    """add_multibody_cable refuses a non-physical field with a UserError naming it."""
    config = dataclasses.replace(MultibodyCable(), **{field: value})
    with pytest.raises(CableConfigError, match=f"plant.{field}: expected") as raised:
        add_multibody_cable(DiagramBuilder(), config, DLO1, _u_shape(), 1.0)
    assert isinstance(raised.value, UserError)


def test_joint_gains_are_the_bending_stiffness_and_damping(u_plant):
    """Every chain joint's PD gains are (E I / l, tau E I / l); the tools' are stiffer."""
    model = u_plant.model
    plant = model.plant
    kb = DLO1.youngs_modulus * math.pi * DLO1.diameter**4 / 64 / (2 * model.half_length)
    chain = {joint.name() for joint in model.chain_joints}
    assert len(chain) == 2 * len(model.first_halves) + 1
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        gains = actuator.get_controller_gains()
        if actuator.joint().name() in chain:
            assert gains.p == pytest.approx(kb)
            assert gains.d == pytest.approx(model.config.damping_time * kb)
        else:
            assert gains.p > 100 * kb
