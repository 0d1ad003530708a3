"""Random reachable shape-control tasks, made on the plant itself (docs/method.md 8.1).

A task is an initial shape and a desired shape that are both equilibria of the plant, reached
from one another by moving the grippers, so the desired shape is exactly reachable:

1. Start: a named shape of the DLO's length drawn uniformly from `START_FAMILIES` (U, S, L:
   their chords, 0.65 to 0.86 L, leave the grippers room to move both ways), mirrored with
   probability 1/2, rotated about its first point by an angle uniform in
   +-`start_rotation_deg`, its first point at the origin, settled on the plant at its own clamp
   poses.
2. Motion 1 (start -> initial shape) and motion 2 (initial -> desired shape) are random gripper
   motions: each gripper's clamp point moves by (dx, dy), each independently normal with standard
   deviation `displacement_sd` (m), and its heading turns by an angle uniform in
   +-`rotation_max_deg`.
3. A motion is carried out in small steps (poses interpolated linearly, at most `linear_step` m
   and `angular_step` rad per gripper and step), each step's equilibrium warm-started from the
   last, so the quasi-static plant follows its branch as it would under the controller.
4. A motion is rejected, and drawn again from the same state (up to `max_attempts` times), when
   an equilibrium does not converge, the grippers come closer than `min_gripper_distance` L or
   farther than `max_gripper_distance` L or a segment is stretched or compressed by more than
   `max_strain` at any step (the grippers would pull the cable taut or crush it), or the final
   shape intersects itself.

Task `index` of seed `seed` draws from `numpy.random.default_rng([seed, index])`: a task does
not depend on how many are drawn, and the same (seed, index) gives the same task.

The plant enters only through a `Walker`: its settled states, their shapes and gripper poses,
and how a motion moves from one to the next. `QuasiStatic` walks a quasi-static plant given by
its `Equilibria`, a function (gripper poses, warm start) -> shape or None, by steps 3 and 4;
`mass_spring_equilibria` is the mass-spring plant's. A plant whose rest shape depends on the
path (friction: the MultibodyPlant cable, `dlo_drake.studies.cable_targets`) has its own walker
that simulates each motion from the last state. A pure module: no Drake.
"""

import dataclasses
import math
import typing

import numpy as np

from dlo_drake.errors import DloDrakeError
from dlo_drake.shapes import family_shape, is_self_intersecting

# (gripper poses [x1, y1, phi1, x2, y2, phi2] in m and rad, warm start (N, 2) in m) -> the
# equilibrium (N, 2) in m, or None when none is found.
Equilibria = typing.Callable[[np.ndarray, np.ndarray], np.ndarray | None]
# The named shapes a task starts from (dlo_drake.shapes).
START_FAMILIES = ("U", "S", "L")
# |signed area between a shape and its chord| below this fraction of L^2: no concavity.
FLAT_AREA = 0.005
# A motion turning a gripper by at least this is a large rotation, deg.
LARGE_ROTATION_DEG = 60.0
# A rigidly aligned mean distance between initial and desired shape above this fraction of L is
# a large deformation.
LARGE_DEFORMATION = 0.05


class GenerationError(DloDrakeError):
    """No acceptable motion was found within the attempts."""


@dataclasses.dataclass(frozen=True)
class TargetDistribution:
    """The distribution of the random tasks (see the module docstring)."""

    displacement_sd: float = 0.06  # Per gripper, axis and motion: sd of dx, dy, m.
    rotation_max_deg: float = 90.0  # Per gripper and motion: dphi uniform in +-this, deg.
    start_rotation_deg: float = 20.0  # The start's rotation, uniform in +-this, deg.
    min_gripper_distance: float = 0.3  # Reject grippers closer than this x L.
    max_gripper_distance: float = 0.98  # Reject grippers farther than this x L.
    max_strain: float = 0.002  # Reject segment lengths off l_s by more than this fraction.
    linear_step: float = 0.005  # Largest clamp displacement per small step, m.
    angular_step: float = 0.02  # Largest heading change per small step, rad.
    max_attempts: int = 100  # Draws of one motion before GenerationError.


@dataclasses.dataclass(frozen=True)
class Task:
    """A random task: both shapes (N, 2) in m are equilibria of the plant at `*_poses`."""

    index: int
    initial: np.ndarray
    desired: np.ndarray
    initial_poses: np.ndarray  # (6,) m, rad.
    desired_poses: np.ndarray  # (6,) m, rad.
    attempts: int  # Motions drawn (accepted or rejected) for this task.
    # The walker's states of both shapes (for a quasi-static plant, the shapes themselves).
    initial_state: object = None
    desired_state: object = None

    def stats(self, length: float) -> dict:
        """The task's descriptors (`task_stats`) for a DLO of length `length`, m."""
        return task_stats(self, length)


class Walker:
    """A plant as the generator walks it. A state is the plant's (opaque here); `settle`,
    `move` return None for a rejected start or motion."""

    def settle(self, shape: np.ndarray) -> object | None:
        """The state of the plant holding `shape` ((N, 2) m) at its clamp poses, settled."""
        raise NotImplementedError

    def move(
        self, state: object, end: np.ndarray, length: float, distribution: "TargetDistribution"
    ) -> object | None:
        """The state after moving the grippers from `poses(state)` to `end` (6,), or None when
        the motion is rejected (module docstring, step 4)."""
        raise NotImplementedError

    def points(self, state: object) -> np.ndarray:
        """(N, 2) the state's shape, m."""
        raise NotImplementedError

    def poses(self, state: object) -> np.ndarray:
        """(6,) the state's gripper poses, m and rad."""
        raise NotImplementedError


class QuasiStatic(Walker):
    """A quasi-static plant given by its equilibria: a state is its shape (N, 2), and a motion
    follows the equilibrium branch in small steps (`move`)."""

    def __init__(self, equilibria: Equilibria):
        self.equilibria = equilibria

    def settle(self, shape: np.ndarray) -> np.ndarray | None:
        return self.equilibria(clamp_poses(shape), shape)

    def move(self, state, end, length, distribution):
        return move(self.equilibria, state, clamp_poses(state), end, length, distribution)

    def points(self, state: np.ndarray) -> np.ndarray:
        return state

    def poses(self, state: np.ndarray) -> np.ndarray:
        return clamp_poses(state)


def mass_spring_equilibria(params) -> Equilibria:
    """The mass-spring plant's equilibria for a `DloParams` (dlo_drake.plants.mass_spring)."""
    from dlo_drake.plants.mass_spring import MassSpringModel

    model = MassSpringModel(params)

    def equilibria(poses: np.ndarray, guess: np.ndarray) -> np.ndarray | None:
        result = model.solve_equilibrium(poses, guess)
        if not result.converged or not np.all(np.isfinite(result.points)):
            return None
        return result.points

    return equilibria


def clamp_poses(points: np.ndarray) -> np.ndarray:
    """The gripper poses that clamp a shape's ends (the project's convention: each heading
    points from the clamp into the DLO), (6,) in m and rad."""
    d1 = points[1] - points[0]
    d2 = points[-2] - points[-1]
    return np.array([*points[0], math.atan2(d1[1], d1[0]), *points[-1], math.atan2(d2[1], d2[0])])


def signed_chord_area(points: np.ndarray) -> float:
    """The signed area (m^2) between a shape and its chord (shoelace of the closed polygon
    c_1..c_N); its sign is the side the shape bends to."""
    x, y = np.asarray(points, dtype=float).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def concavity(points: np.ndarray, length: float) -> int:
    """+1 or -1: the side the shape bends to; 0 when |signed chord area| < FLAT_AREA L^2."""
    area = signed_chord_area(points)
    return 0 if abs(area) < FLAT_AREA * length**2 else int(math.copysign(1, area))


def aligned_mean_distance(a: np.ndarray, b: np.ndarray) -> float:
    """The mean point distance (m) between two shapes after the best rigid motion of `a` onto
    `b` (Kabsch, rotation without reflection): how much the shape itself changes."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
    u, _, vt = np.linalg.svd(a0.T @ b0)
    sign = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = u @ np.diag([1.0, sign]) @ vt
    return float(np.mean(np.linalg.norm(a0 @ rotation - b0, axis=1)))


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def task_stats(task: Task, length: float) -> dict:
    """The descriptors of a task: per gripper the clamp displacement (m) and heading rotation
    (deg) from the initial to the desired shape, the concavities, whether they are opposite,
    the initial e_mean and the rigidly aligned change of shape (m), and the flags
    `large_rotation`, `large_deformation`, `opposite_concavity` and `hard` (either of the first
    or the last)."""
    start, end = task.initial_poses, task.desired_poses
    displacement = [float(np.hypot(*(end[k : k + 2] - start[k : k + 2]))) for k in (0, 3)]
    rotation = [float(np.degrees(abs(_wrap(end[k] - start[k])))) for k in (2, 5)]
    before, after = concavity(task.initial, length), concavity(task.desired, length)
    deformation = aligned_mean_distance(task.initial, task.desired)
    large_rotation = max(rotation) >= LARGE_ROTATION_DEG
    opposite = before * after < 0
    return {
        "gripper_displacement_m": displacement,
        "gripper_rotation_deg": rotation,
        "initial_concavity": before,
        "desired_concavity": after,
        "opposite_concavity": opposite,
        "initial_e_mean_m": float(np.mean(np.linalg.norm(task.desired - task.initial, axis=1))),
        "deformation_m": deformation,
        "large_rotation": large_rotation,
        "large_deformation": deformation > LARGE_DEFORMATION * length,
        "hard": opposite or large_rotation,
    }


def move(
    equilibria: Equilibria,
    shape: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    length: float,
    distribution: TargetDistribution,
) -> np.ndarray | None:
    """Move the grippers from poses `start` to `end` in small steps, following the branch from
    `shape`; the final equilibrium, or None when the motion is rejected (module docstring)."""
    delta = np.asarray(end, dtype=float) - start
    delta[[2, 5]] = _wrap(delta[[2, 5]])
    linear = max(np.hypot(*delta[0:2]), np.hypot(*delta[3:5])) / distribution.linear_step
    angular = max(abs(delta[2]), abs(delta[5])) / distribution.angular_step
    steps = max(1, math.ceil(max(linear, angular)))
    low = distribution.min_gripper_distance * length
    high = distribution.max_gripper_distance * length
    segment = length / (len(shape) - 1)
    for k in range(1, steps + 1):
        poses = start + delta * (k / steps)
        distance = np.hypot(poses[3] - poses[0], poses[4] - poses[1])
        if not low <= distance <= high:
            return None
        shape = equilibria(poses, shape)
        if shape is None:
            return None
        strain = np.abs(np.linalg.norm(np.diff(shape, axis=0), axis=1) / segment - 1.0)
        if strain.max() > distribution.max_strain:
            return None
    return None if is_self_intersecting(shape) else shape


def _random_motion(
    walker: Walker,
    state: object,
    length: float,
    distribution: TargetDistribution,
    rng: np.random.Generator,
) -> tuple[object, int]:
    """A random accepted motion from the settled `state`: (new state, draws)."""
    start = walker.poses(state)
    rotation = math.radians(distribution.rotation_max_deg)
    for attempt in range(1, distribution.max_attempts + 1):
        step = np.empty(6)
        step[[0, 1, 3, 4]] = rng.normal(0.0, distribution.displacement_sd, size=4)
        step[[2, 5]] = rng.uniform(-rotation, rotation, size=2)
        moved = walker.move(state, start + step, length, distribution)
        if moved is not None:
            return moved, attempt
    raise GenerationError(
        f"no acceptable gripper motion in {distribution.max_attempts} draws; widen "
        "min_gripper_distance / max_gripper_distance or lower displacement_sd"
    )


def random_task(
    index: int,
    seed: int,
    equilibria: Equilibria | Walker,
    length: float,
    num_points: int,
    distribution: TargetDistribution = TargetDistribution(),
) -> Task:
    """Task `index` of seed `seed` on the plant `equilibria` (a quasi-static plant's
    equilibria, or a `Walker`) of a DLO of length `length` (m) with `num_points` points (module
    docstring).

    Raises:
        GenerationError: the start does not settle or no motion is accepted.
    """
    walker = equilibria if isinstance(equilibria, Walker) else QuasiStatic(equilibria)
    rng = np.random.default_rng([seed, index])
    rotation = math.radians(rng.uniform(-1.0, 1.0) * distribution.start_rotation_deg)
    family = START_FAMILIES[int(rng.integers(len(START_FAMILIES)))]
    guess = family_shape(family, length, num_points, rotation=rotation, mirror=rng.random() < 0.5)
    start = walker.settle(guess)
    if start is None:
        raise GenerationError("the start shape does not settle on the plant")
    initial, first = _random_motion(walker, start, length, distribution, rng)
    desired, second = _random_motion(walker, initial, length, distribution, rng)
    return Task(
        index,
        walker.points(initial),
        walker.points(desired),
        walker.poses(initial),
        walker.poses(desired),
        first + second,
        initial,
        desired,
    )
