"""Workspace check: every clamp pose the closed loop visits is reachable with the tool vertical.

Runs each scenario of a scenario file (default ``diagrams/mass_spring.yaml``) on the
mass-spring plant, turns every control tick's shape into the two grippers' planar poses
(``gripper_poses_from_points``: ``[x1, y1, phi1, x2, y2, phi2]``, m and rad) and solves, tick by
tick, the inverse kinematics of the two-arm plant of ``models/dual_iiwa_table.dmd.yaml``:

- each tool's ``clamp`` frame at ``X_WC = RigidTransform(RotZ(phi), [x, y, h])``, ``h`` the
  height of the directive's ``dlo_plane`` frame, within 1 mm (per axis) and 1 deg;
- every joint inside its model limits shrunk by 5 % (``|q_j| <= 0.95 q_max_j``);
- each tick seeded from the previous tick's solution, with the cost
  ``|q - q_prev|^2 + w |(q - q_home) / q_max|^2`` (``q_home`` the directive's default joint
  positions, ``w = 0.05``), so the joint path is continuous and the arm's redundancy is resolved
  the same way every time.

It prints, per scenario, the ticks checked, the failures, the smallest joint-limit margin (to the
unshrunk model limits, rad), the largest joint step between ticks (rad) and, with
``--clearance``, the smallest distance between the two arms (tools included) and between an arm
and the table or gantry (m; informative only, not a pass criterion).

Usage::

    .venv/bin/python models/check_workspace.py [--scenarios FILE] [--clearance] [NAME ...]

Exit status 0 when every tick of every scenario has a solution, 1 otherwise. The functions are
also imported by tests/models/test_iiwa_model.py.
"""

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.solvers import SnoptSolver
from pydrake.systems.framework import DiagramBuilder

MODELS_DIR = Path(__file__).resolve().parent
PACKAGE_XML = MODELS_DIR / "package.xml"
DIRECTIVES = MODELS_DIR / "dual_iiwa_table.dmd.yaml"
DEFAULT_SCENARIOS = MODELS_DIR.parent / "diagrams" / "mass_spring.yaml"

ARMS = ("iiwa_left", "iiwa_right")  # gripper 1 (holds c_1), gripper 2 (holds c_N)
TOOLS = ("tool_left", "tool_right")
JOINT_LIMIT_FRACTION = 0.95  # IK keeps |q_j| <= 0.95 q_max_j (a 5 % margin)
POSITION_TOLERANCE = 1e-3  # m, per axis, on the clamp origin
ANGLE_TOLERANCE = math.radians(1.0)  # rad, on the clamp orientation
HOME_WEIGHT = 0.05  # weight of the pull towards the home posture (dimensionless)


def make_parser(plant: MultibodyPlant) -> Parser:
    """A Parser for `plant` whose package map resolves package://dlo_drake_models/."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


def load_plant(directives: Path = DIRECTIVES) -> MultibodyPlant:
    """The finalized continuous-time MultibodyPlant of `directives` (no SceneGraph)."""
    plant = MultibodyPlant(0.0)
    ProcessModelDirectives(LoadModelDirectives(str(directives)), plant, make_parser(plant))
    plant.Finalize()
    return plant


def clamp_frames(plant: MultibodyPlant):
    """The two clamp frames, (tool_left::clamp, tool_right::clamp)."""
    return tuple(plant.GetFrameByName("clamp", plant.GetModelInstanceByName(t)) for t in TOOLS)


def clamp_height(plant: MultibodyPlant) -> float:
    """The DLO plane's height h (m): the z of the directive's `dlo_plane` frame."""
    context = plant.CreateDefaultContext()
    return float(plant.GetFrameByName("dlo_plane").CalcPoseInWorld(context).translation()[2])


def clamp_pose(x: float, y: float, phi: float, height: float) -> RigidTransform:
    """X_WC of a planar gripper pose (x, y, phi) at clamp height `height` (m, m, rad, m)."""
    return RigidTransform(RotationMatrix.MakeZRotation(phi), [x, y, height])


@dataclasses.dataclass(frozen=True)
class IkSolution:
    """One two-arm IK solve.

    Attributes:
        success: the solver met every constraint.
        q: (14,) plant positions (both arms), rad.
        position_error: largest clamp position error, m (max over axes and arms).
        angle_error: largest clamp orientation error, rad.
    """

    success: bool
    q: np.ndarray
    position_error: float
    angle_error: float


class ClampIk:
    """Inverse kinematics of both clamp frames for planar gripper poses, tool vertical.

    Args:
        plant: a finalized plant from the directives (both arms and tools).
        margin: joint limits are shrunk to (1 - margin) of the model's.
        home: (num_positions,) posture the cost pulls towards; default the plant's default
            positions (the directive's default_joint_positions).
    """

    def __init__(self, plant: MultibodyPlant, margin: float = 1 - JOINT_LIMIT_FRACTION, home=None):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.frames = clamp_frames(plant)
        self.height = clamp_height(plant)
        self.model_lower = plant.GetPositionLowerLimits()
        self.model_upper = plant.GetPositionUpperLimits()
        self.lower = (1 - margin) * self.model_lower
        self.upper = (1 - margin) * self.model_upper
        self.home = plant.GetDefaultPositions() if home is None else np.asarray(home, float)
        self._solver = SnoptSolver()

    def targets(self, gripper_poses) -> list[RigidTransform]:
        """X_WC of both clamps for gripper poses [x1, y1, phi1, x2, y2, phi2]."""
        r = np.asarray(gripper_poses, float)
        return [clamp_pose(*r[0:3], self.height), clamp_pose(*r[3:6], self.height)]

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
        n = len(q_seed)
        prog.AddQuadraticErrorCost(np.eye(n), q_seed, q)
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
        min_margin_joint: the plant position index where it occurs.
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
    """Solve every row of `poses` ((T, 6) gripper poses), each seeded from the previous one.

    Args:
        ik: the solver.
        poses: (T, 6) gripper poses [x1, y1, phi1, x2, y2, phi2] (m, rad).
        q_start: seed of the first tick; default the home posture.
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
    """'iiwa_left::iiwa_joint_4' for a plant position index."""
    for joint_index in plant.GetJointIndices():
        joint = plant.get_joint(joint_index)
        if joint.num_positions() and joint.position_start() <= index < (
            joint.position_start() + joint.num_positions()
        ):
            return f"{plant.GetModelInstanceName(joint.model_instance())}::{joint.name()}"
    return str(index)


def scenario_tracks(path: Path = DEFAULT_SCENARIOS, names=None) -> dict:
    """Run scenarios on the mass-spring plant: name -> (T, 6) gripper poses at each tick.

    Also returns, under the same name, the run's settled initial and final shapes' poses:
    ``{name: {"ticks": (T, 6), "settled": (6,), "final": (6,)}}``.
    """
    from dlo_drake.plants.mass_spring import gripper_poses_from_points
    from dlo_drake.scenario import load_scenario, scenario_names
    from dlo_drake.simulation import run

    out = {}
    for name in names or scenario_names(path):
        result = run(load_scenario(path, name), name=name)
        points = result.record.points  # (T, N, 2)
        out[name] = {
            "ticks": np.array([gripper_poses_from_points(p) for p in points]),
            "settled": gripper_poses_from_points(
                np.array(result.summary["settled_initial_points"])
            ),
            "final": gripper_poses_from_points(np.array(result.summary["final_points"])),
        }
    return out


class Clearance:
    """Distances between the arms (tools included), and from the arms to the table and gantry.

    Informative only (the workspace requirement does not include collisions).
    """

    def __init__(self, directives: Path = DIRECTIVES):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        ProcessModelDirectives(
            LoadModelDirectives(str(directives)), self.plant, make_parser(self.plant)
        )
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        inspector = self.scene_graph.model_inspector()
        group = {}
        for side, (arm, tool) in enumerate(zip(ARMS, TOOLS, strict=True)):
            for name in (arm, tool):
                group[self.plant.GetModelInstanceByName(name)] = side
        for name in ("table", "gantry"):
            group[self.plant.GetModelInstanceByName(name)] = "scene"
        self._group_of = {}
        for geometry_id in inspector.GetAllGeometryIds():
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            self._group_of[geometry_id] = group.get(body.model_instance())

    def __call__(self, q) -> tuple[float, float]:
        """(arm-to-arm, arm-to-scene) smallest signed distances at positions `q`, m."""
        self.plant.SetPositions(self.plant_context, q)
        query = self.scene_graph.get_query_output_port().Eval(
            self.scene_graph.GetMyContextFromRoot(self.context)
        )
        arm_arm = arm_scene = math.inf
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=2.0):
            a, b = self._group_of[pair.id_A], self._group_of[pair.id_B]
            if {a, b} == {0, 1}:
                arm_arm = min(arm_arm, pair.distance)
            elif "scene" in (a, b) and a != b:
                arm_scene = min(arm_scene, pair.distance)
        return arm_arm, arm_scene


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="scenarios to check (default: all)")
    parser.add_argument("--scenarios", type=Path, default=DEFAULT_SCENARIOS)
    parser.add_argument("--clearance", action="store_true", help="also report arm distances")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    tracks = scenario_tracks(args.scenarios, args.names or None)
    run_time = time.perf_counter() - start
    plant = load_plant()
    ik = ClampIk(plant)
    clearance = Clearance() if args.clearance else None
    print(f"clamp height h = {ik.height:.3f} m; {len(tracks)} scenarios run in {run_time:.1f} s")
    header = f"{'scenario':9} {'ticks':>5} {'fail':>4} {'margin':>7} {'joint':24} {'step':>6}"
    if clearance:
        header += f" {'arm-arm':>8} {'arm-scene':>9}"
    print(header)
    total = failed = 0
    worst = (math.inf, "", "")
    max_step = pos_err = ang_err = 0.0
    min_arm_arm = min_arm_scene = math.inf
    start = time.perf_counter()
    for name, track in tracks.items():
        check = check_track(ik, track["ticks"])
        total += check.ticks
        failed += len(check.failures)
        joint = position_name(plant, check.min_margin_joint)
        if check.min_margin < worst[0]:
            worst = (check.min_margin, name, joint)
        max_step = max(max_step, check.max_step)
        pos_err, ang_err = max(pos_err, check.position_error), max(ang_err, check.angle_error)
        line = (
            f"{name:9} {check.ticks:5d} {len(check.failures):4d} {check.min_margin:7.3f} "
            f"{joint:24} {check.max_step:6.3f}"
        )
        if clearance:
            distances = np.array([clearance(q) for q in check.q])
            min_arm_arm = min(min_arm_arm, distances[:, 0].min())
            min_arm_scene = min(min_arm_scene, distances[:, 1].min())
            line += f" {distances[:, 0].min():8.3f} {distances[:, 1].min():9.3f}"
        if check.failures:
            line += f"  failed ticks: {check.failures}"
        print(line, flush=True)
    ik_time = time.perf_counter() - start
    print(
        f"total: {total} ticks x 2 clamps, {failed} without a solution; worst joint-limit "
        f"margin {worst[0]:.3f} rad ({worst[2]} in {worst[1]}); largest joint step "
        f"{max_step:.3f} rad; clamp errors <= {pos_err * 1e3:.2f} mm, "
        f"{math.degrees(ang_err):.2f} deg; IK {ik_time:.1f} s"
    )
    if clearance:
        print(
            f"smallest distance arm-arm {min_arm_arm:.3f} m, arm-table/gantry {min_arm_scene:.3f} m"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.path.insert(0, str(MODELS_DIR.parent))
    sys.exit(main())
