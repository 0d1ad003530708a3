"""The random-targets generator on the MultibodyPlant cable: its settled shapes and targets."""

import dataclasses
import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from dlo_drake.dlo import DloParams
from dlo_drake.plants.multibody_cable import MultibodyCablePlant
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.plants.multibody_cable_equilibrium import CableSettler, SettleError
from dlo_drake.shapes import family_shape, validate_points
from dlo_drake.studies import random_targets
from dlo_drake.studies import target_generator as generator
from dlo_drake.studies.base import RunMaker
from dlo_drake.studies.cable_targets import SETTLER, CableWalker

DLO1 = DloParams(0.7, 0.007, 126e6, 10)
CONFIG = MultibodyCable()
DISTRIBUTION = generator.TargetDistribution()


@pytest.fixture(scope="module")
def walker():
    return CableWalker(CONFIG, DLO1)


@pytest.fixture(scope="module")
def task(walker):
    return generator.random_task(0, 0, walker, DLO1.length, DLO1.num_points)


def test_a_settled_shape_is_a_fixed_point_of_the_cable(walker):
    """Laid in a U and settled, the cable stays put: held still for another second, no feature
    point moves by more than the settle rule's tolerance in any period (the friction's creep
    decays), so no more than ten tolerances in all; its centreline is the cable's length."""
    settler = walker.settler
    settled = settler.lay(family_shape("U", DLO1.length, DLO1.num_points))
    later = settled
    for _ in range(round(1.0 / settler.period)):
        last, later = later, settler.step(later, np.zeros(6))
        assert np.abs(later.points - last.points).max() <= settler.tolerance
    assert np.abs(later.points - settled.points).max() <= 10 * settler.tolerance
    assert settler.arc_length(settled) == pytest.approx(DLO1.length, rel=1e-4)
    chords = np.linalg.norm(np.diff(settled.points, axis=0), axis=1)
    assert chords.sum() <= DLO1.length * (1 + 1e-4)


def test_settling_that_takes_too_long_is_an_error():
    """A freshly laid S shape is still moving after 0.2 s: SettleError names the time."""
    settler = CableSettler(CONFIG, DLO1, max_settle_time=0.2)
    with pytest.raises(SettleError, match="did not settle in 0.2 s"):
        settler.lay(family_shape("S", DLO1.length, DLO1.num_points))


def test_a_motion_is_rejected_when_the_grippers_leave_the_allowed_distances(walker):
    """A small motion is accepted and ends at rest at the drawn poses; the same motion is
    rejected (None) when the grippers' distance is outside [min, max]_gripper_distance L during
    it, and a motion pulling the cable apart (the plant fails) is rejected too."""
    start = walker.settle(family_shape("U", DLO1.length, DLO1.num_points))
    poses = walker.poses(start)
    small = poses + np.array([0.01, 0.0, 0.05, 0.0, 0.01, 0.0])
    moved = walker.move(start, small, DLO1.length, DISTRIBUTION)
    assert moved is not None and np.allclose(walker.poses(moved), small, atol=1e-12)
    assert np.allclose(moved.points[0], small[0:2], atol=1e-3)
    distance = np.linalg.norm(poses[0:2] - poses[3:5]) / DLO1.length
    for limits in (
        {"min_gripper_distance": distance + 0.02},
        {"max_gripper_distance": distance - 0.02},
    ):
        narrow = dataclasses.replace(DISTRIBUTION, **limits)
        assert walker.move(start, small, DLO1.length, narrow) is None
    apart = poses.copy()
    apart[0:2] += 0.6 * (poses[0:2] - poses[3:5])
    assert walker.move(start, apart, DLO1.length, DISTRIBUTION) is None


def test_the_plant_system_replays_the_generators_motion_to_the_target(walker, task):
    """The target is reachable by the closed loop's plant: `MultibodyCablePlant`, started in the
    generator's initial state and commanded the generator's motion (a held velocity, then
    zero) through its input port, comes to rest in the desired shape: to 0.1 mm, the order of
    the cable's creep at rest under SAP's regularized friction (its steps start at other times
    than the generator's, so the tools' ramp is sampled at other instants)."""
    settler = walker.settler
    periods, velocity = settler.motion_periods(task.initial_poses, task.desired_poses)
    plant = MultibodyCablePlant(CONFIG, DLO1, task.initial, settler.period)
    context = plant.CreateDefaultContext()
    # The plant's discrete states, in their declared order: physics, commanded poses, measured
    # poses, points.
    state = task.initial_state
    for index, value in enumerate(
        (state.physics, state.poses, task.initial_poses, state.points.reshape(-1))
    ):
        context.get_mutable_discrete_state(index).SetFromVector(value)
    command = plant.get_input_port(0).FixValue(context, velocity)
    simulator = Simulator(plant, context)
    simulator.AdvanceTo(periods * settler.period)
    command.GetMutableData().set_value(np.zeros(6))
    points = plant.get_output_port(0).Eval(context).reshape(-1, 2)
    for _ in range(round(SETTLER["max_settle_time"] / settler.period)):
        simulator.AdvanceTo(context.get_time() + settler.period)
        last, points = points, plant.get_output_port(0).Eval(context).reshape(-1, 2)
        if np.abs(points - last).max() <= settler.tolerance:
            break
    assert np.abs(points - task.desired).max() < 1e-4
    # And the target is a different shape from the start, which the loader accepts.
    assert np.abs(task.desired - task.initial).max() > 0.02
    validate_points(task.desired, DLO1.num_points, DLO1.segment_length)


def test_the_study_makes_its_runs_on_the_cable_from_the_generators_tasks(walker, task):
    """`make_runs` on diagrams/multibody.yaml: twelve runs for a task on plant MultibodyCable,
    each with the generated shapes (as the scenario loader projects them)."""
    maker = RunMaker("random-targets", "diagrams/multibody.yaml")
    runs = random_targets.make_runs(maker, count=1, seed=0)
    assert len(runs) == 12
    assert {s.params["plant"] for s in runs} == {"MultibodyCable"}
    assert (
        len({(s.params["stop"], s.params["controller"], s.params["planner"]) for s in runs}) == 12
    )
    override = json.loads(runs[0].override)
    assert np.allclose(override["task"]["desired"]["points"], task.desired)
    assert np.allclose(override["task"]["initial"]["points"], task.initial)
    assert 0 < runs[0].params["reachability_floor_m"] < 0.005
