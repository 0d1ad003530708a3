"""Workspace check of the two-arm layout: can both clamps follow a sequence of planar gripper
poses with the tools vertical, within the joint limits, without a jump?

For each pose `[x1, y1, phi1, x2, y2, phi2]` (m, rad) the inverse kinematics of the whole plant
of a directives file (both arms and tools) puts each tool's `clamp` frame at
`X_WC = (RotZ(phi), [x, y, h])` (`h` the height of the directive's `dlo_plane` frame) within
`POSITION_TOLERANCE` per axis and `ANGLE_TOLERANCE`, every joint within the fraction
`arm_rig.POSITION_LIMIT_FRACTION` of its range (the margin the station's IK keeps), with the
cost `|q - q_seed|^2 + w |(q - q_home) / q_max|^2` (`q_home` the directive's default positions,
`w = HOME_WEIGHT`): seeded from the previous pose, the joint path is continuous and the arm's
redundancy is resolved the same way every time.

`dlo_drake.commands.check_workspace` runs it over a scenario file's closed-loop ticks.
"""

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.solvers import SnoptSolver
from pydrake.systems.framework import DiagramBuilder

from dlo_drake.geometry import gripper_transform
from dlo_drake.plants.arm_rig import ARMS, POSITION_LIMIT_FRACTION, load_directives

DIRECTIVES = "package://dlo_drake_models/dual_iiwa_table.dmd.yaml"
POSITION_TOLERANCE = 1e-3  # m, per axis, on the clamp origin
ANGLE_TOLERANCE = math.radians(1.0)  # rad, on the clamp orientation
HOME_WEIGHT = 0.05  # weight of the pull towards the home posture (dimensionless)


def load_plant(directives: str = DIRECTIVES) -> MultibodyPlant:
    """The finalized continuous-time MultibodyPlant of `directives` (path or package:// URL)."""
    plant = MultibodyPlant(0.0)
    load_directives(plant, directives)
    return plant


def clamp_frames(plant: MultibodyPlant):
    """The two clamp frames, gripper 1's (tool_left::clamp) first."""
    return tuple(plant.GetFrameByName("clamp", plant.GetModelInstanceByName(t)) for _, t in ARMS)


def clamp_height(plant: MultibodyPlant) -> float:
    """The DLO plane's height h (m): the z of the directive's `dlo_plane` frame."""
    context = plant.CreateDefaultContext()
    return float(plant.GetFrameByName("dlo_plane").CalcPoseInWorld(context).translation()[2])


def joint_limits(plant: MultibodyPlant) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits (rad) shrunk about their middle to the fraction
    `POSITION_LIMIT_FRACTION` of each joint's range, as the station's IK keeps them."""
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    middle, half = 0.5 * (upper + lower), 0.5 * (upper - lower)
    return middle - POSITION_LIMIT_FRACTION * half, middle + POSITION_LIMIT_FRACTION * half


@dataclasses.dataclass(frozen=True)
class IkSolution:
    """One two-arm IK solve.

    Attributes:
        success: the solver met every constraint.
        q: (num_positions,) plant positions (both arms), rad.
        position_error: largest clamp position error, m (max over axes and arms).
        angle_error: largest clamp orientation error, rad.
    """

    success: bool
    q: np.ndarray
    position_error: float
    angle_error: float


class ClampIk:
    """Inverse kinematics of both clamp frames for planar gripper poses, tools vertical.

    Args:
        plant: a finalized plant from the directives (both arms and tools).
        home: (num_positions,) posture the cost pulls towards, rad; default the plant's default
            positions (the directive's default_joint_positions).
    """

    def __init__(self, plant: MultibodyPlant, home=None):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.frames = clamp_frames(plant)
        self.height = clamp_height(plant)
        self.model_lower = plant.GetPositionLowerLimits()
        self.model_upper = plant.GetPositionUpperLimits()
        self.lower, self.upper = joint_limits(plant)
        self.home = plant.GetDefaultPositions() if home is None else np.asarray(home, float)
        self._solver = SnoptSolver()

    def targets(self, gripper_poses) -> list[RigidTransform]:
        """X_WC of both clamps for gripper poses [x1, y1, phi1, x2, y2, phi2] (m, rad)."""
        r = np.asarray(gripper_poses, float)
        return [gripper_transform(*r[0:3], self.height), gripper_transform(*r[3:6], self.height)]

    def solve(self, gripper_poses, q_seed) -> IkSolution:
        """Solve for `gripper_poses`, seeded from and pulled towards `q_seed` (rad)."""
        q_seed = np.asarray(q_seed, float)
        ik = InverseKinematics(self.plant, self.context, with_joint_limits=False)
        q = ik.q()
        prog = ik.get_mutable_prog()
        world = self.plant.world_frame()
        targets = self.targets(gripper_poses)
        for frame, X_WC in zip(self.frames, targets, strict=True):
            p = X_WC.translation()
            ik.AddPositionConstraint(
                frame, np.zeros(3), world, p - POSITION_TOLERANCE, p + POSITION_TOLERANCE
            )
            ik.AddOrientationConstraint(
                world, X_WC.rotation(), frame, RotationMatrix(), ANGLE_TOLERANCE
            )
        prog.AddBoundingBoxConstraint(self.lower, self.upper, q)
        prog.AddQuadraticErrorCost(np.eye(len(q_seed)), q_seed, q)
        scale = np.diag(1.0 / self.model_upper**2)
        prog.AddQuadraticErrorCost(HOME_WEIGHT * scale, self.home, q)
        prog.SetInitialGuess(q, q_seed)
        result = self._solver.Solve(prog)
        q_sol = result.GetSolution(q)
        position_error, angle_error = self.errors(q_sol, targets)
        return IkSolution(result.is_success(), q_sol, position_error, angle_error)

    def errors(self, q, targets) -> tuple[float, float]:
        """Largest clamp position (m, per axis) and angle (rad) errors of `q` to `targets`."""
        self.plant.SetPositions(self.context, q)
        position_error = angle_error = 0.0
        for frame, X_WC in zip(self.frames, targets, strict=True):
            X = frame.CalcPoseInWorld(self.context)
            position_error = max(
                position_error, float(np.abs(X.translation() - X_WC.translation()).max())
            )
            R_err = X_WC.rotation().inverse().multiply(X.rotation())
            angle_error = max(angle_error, float(R_err.ToAngleAxis().angle()))
        return position_error, angle_error

    def margins(self, q) -> np.ndarray:
        """Per-joint distance to the (unshrunk) model limits, rad."""
        return np.minimum(np.asarray(q) - self.model_lower, self.model_upper - np.asarray(q))


@dataclasses.dataclass
class TrackCheck:
    """The IK of one sequence of gripper poses.

    Attributes:
        ticks: poses checked.
        failures: indices of the ticks without a solution.
        min_margin: smallest joint-limit margin over the solved ticks, rad.
        min_margin_joint: the plant position index where it occurs (-1 if none solved).
        max_step: largest joint change between consecutive solved ticks, rad.
        position_error: largest clamp position error over the solved ticks, m.
        angle_error: largest clamp orientation error over the solved ticks, rad.
        q: (ticks, num_positions) solutions (the seed kept on a failed tick), rad.
    """

    ticks: int
    failures: list[int]
    min_margin: float
    min_margin_joint: int
    max_step: float
    position_error: float
    angle_error: float
    q: np.ndarray


def check_track(ik: ClampIk, poses, q_start=None) -> TrackCheck:
    """Solve every row of `poses`, each seeded from the previous solution.

    Args:
        ik: the solver.
        poses: (T, 6) gripper poses [x1, y1, phi1, x2, y2, phi2] (m, rad).
        q_start: seed of the first tick, rad; default the home posture.
    """
    poses = np.atleast_2d(np.asarray(poses, float))
    seed = ik.home.copy() if q_start is None else np.asarray(q_start, float)
    failures, qs = [], []
    min_margin, min_joint, max_step, pos_err, ang_err = math.inf, -1, 0.0, 0.0, 0.0
    previous = None
    for tick, pose in enumerate(poses):
        solution = ik.solve(pose, seed)
        if not solution.success:
            failures.append(tick)
            qs.append(seed.copy())
            continue
        q = solution.q
        margins = ik.margins(q)
        if margins.min() < min_margin:
            min_margin, min_joint = float(margins.min()), int(margins.argmin())
        if previous is not None:
            max_step = max(max_step, float(np.abs(q - previous).max()))
        pos_err = max(pos_err, solution.position_error)
        ang_err = max(ang_err, solution.angle_error)
        previous = seed = q
        qs.append(q)
    return TrackCheck(
        len(poses), failures, min_margin, min_joint, max_step, pos_err, ang_err, np.array(qs)
    )


def position_name(plant: MultibodyPlant, index: int) -> str:
    """'iiwa_left::iiwa_joint_4' for a plant position index (the index itself if no joint)."""
    for joint_index in plant.GetJointIndices():
        joint = plant.get_joint(joint_index)
        start = joint.position_start()
        if joint.num_positions() and start <= index < start + joint.num_positions():
            return f"{plant.GetModelInstanceName(joint.model_instance())}::{joint.name()}"
    return str(index)


class Clearance:
    """Smallest distances between the two arms (tools included), and from an arm to the table
    or gantry, m. Informative: the workspace requirement does not include collisions.

    Args:
        directives: the layout (path or package:// URL).
    """

    def __init__(self, directives: str = DIRECTIVES):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        load_directives(self.plant, directives)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        inspector = self.scene_graph.model_inspector()
        group = {}
        for side, names in enumerate(ARMS):
            for name in names:
                group[self.plant.GetModelInstanceByName(name)] = side
        for name in ("table", "gantry"):
            if self.plant.HasModelInstanceNamed(name):
                group[self.plant.GetModelInstanceByName(name)] = "scene"
        self._group_of = {}
        for geometry_id in inspector.GetAllGeometryIds():
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            self._group_of[geometry_id] = group.get(body.model_instance())

    def __call__(self, q) -> tuple[float, float]:
        """(arm-to-arm, arm-to-scene) smallest signed distances at positions `q` (rad), m."""
        self.plant.SetPositions(self.plant_context, q)
        query = self.scene_graph.get_query_output_port().Eval(
            self.scene_graph.GetMyContextFromRoot(self.context)
        )
        arm_arm = arm_scene = math.inf
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=2.0):
            a, b = self._group_of[pair.id_A], self._group_of[pair.id_B]
            if {a, b} == {0, 1}:
                arm_arm = min(arm_arm, pair.distance)
            elif "scene" in (a, b) and a != b and None not in (a, b):
                arm_scene = min(arm_scene, pair.distance)
        return arm_arm, arm_scene
