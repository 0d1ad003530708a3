"""The shipped models: the iiwa 14 against docs/method.md, Arms, the tools, the directives and
the two arms' workspace over the scenarios of diagrams/mass_spring.yaml."""

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from dlo_drake.commands.check_workspace import scenario_tracks
from dlo_drake.models import MODELS_DIR, make_parser, resolve_scenario_file
from dlo_drake.plants import workspace_check as cw
from dlo_drake.plants.arm_rig import ARMS, POSITION_LIMIT_FRACTION

DIRECTIVES = MODELS_DIR / "dual_iiwa_table.dmd.yaml"
IIWA_URL = "package://dlo_drake_models/iiwa14/iiwa14.sdf"
TOOL_URLS = {
    "dlo_tool": "package://dlo_drake_models/tools/dlo_tool.sdf",
    "dlo_tool_marked": "package://dlo_drake_models/tools/dlo_tool_marked.sdf",
}


# docs/method.md, Arms, typed in independently of the SDF: joint i's origin in link i-1
# (xyz m, rpy rad), position limit (rad), velocity limit (rad/s), effort limit (N m).
PI = math.pi
JOINTS = [
    ((0, 0, 0.1575), (0, 0, 0), 2.96706, 1.48353, 320),
    ((0, 0, 0.2025), (PI / 2, 0, PI), 2.09440, 1.48353, 320),
    ((0, 0.2045, 0), (PI / 2, 0, PI), 2.96706, 1.74533, 176),
    ((0, 0, 0.2155), (PI / 2, 0, 0), 2.09440, 1.30900, 176),
    ((0, 0.1845, 0), (-PI / 2, PI, 0), 2.96706, 2.26893, 110),
    ((0, 0, 0.2155), (PI / 2, 0, 0), 2.09440, 2.35619, 40),
    ((0, 0.081, 0), (-PI / 2, PI, 0), 3.05433, 2.35619, 40),
]
FLANGE_Z = 0.045
MASSES = [5, 5.76, 6.35, 3.5, 3.5, 3.5, 1.8, 1.2]
COMS = [
    (-0.1, 0, 0.07),
    (0, -0.03, 0.12),
    (0.0003, 0.059, 0.042),
    (0, 0.03, 0.13),
    (0, 0.067, 0.034),
    (0.0001, 0.021, 0.076),
    (0, 0.0006, 0.0004),
    (0, 0, 0.02),
]
INERTIAS = [
    (0.05, 0.06, 0.03),
    (0.033, 0.0333, 0.0123),
    (0.0305, 0.011, 0.0304),
    (0.025, 0.0238, 0.0076),
    (0.017, 0.006, 0.0164),
    (0.01, 0.0087, 0.00449),
    (0.0049, 0.0047, 0.0036),
    (0.001, 0.001, 0.001),
]


def _add_lone_arm(plant: MultibodyPlant, tool: str | None) -> None:
    """Add an iiwa (base welded at the world origin), optionally with a tool on the flange."""
    parser = make_parser(plant)
    parser.AddModels(url=IIWA_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0"))
    if tool is not None:
        (instance,) = parser.AddModels(url=TOOL_URLS[tool])
        plant.WeldFrames(
            plant.GetFrameByName("iiwa_link_ee"), plant.GetFrameByName("tool_body", instance)
        )


def _arm_plant(tool: str | None = None) -> MultibodyPlant:
    """A finalized plant of a lone iiwa, optionally with a tool on the flange."""
    plant = MultibodyPlant(0.0)
    _add_lone_arm(plant, tool)
    plant.Finalize()
    return plant


def _scene(directives: Path | None = None, tool: str | None = None):
    """(diagram, plant, scene_graph) of the directives, or of a lone arm with `tool`."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    if directives is not None:
        ProcessModelDirectives(LoadModelDirectives(str(directives)), plant, make_parser(plant))
    else:
        _add_lone_arm(plant, tool)
    plant.Finalize()
    return builder.Build(), plant, scene_graph


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF/SDFormat fixed-axis roll-pitch-yaw: Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _homogeneous(rotation=None, translation=(0, 0, 0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.eye(3) if rotation is None else rotation
    T[:3, 3] = translation
    return T


def _rz(q: float) -> np.ndarray:
    return _rpy(0, 0, q)


def _reference_fk(q) -> list[np.ndarray]:
    """4x4 poses in the base frame of links 1..7 and the flange, from docs/method.md, Arms."""
    T = np.eye(4)
    poses = []
    for (xyz, rpy, *_), qi in zip(JOINTS, q, strict=True):
        T = T @ _homogeneous(translation=xyz) @ _homogeneous(_rpy(*rpy)) @ _homogeneous(_rz(qi))
        poses.append(T)
    poses.append(T @ _homogeneous(translation=(0, 0, FLANGE_Z)))
    return poses


@pytest.fixture(scope="module")
def arm():
    return _arm_plant()


@pytest.fixture(scope="module")
def station():
    return cw.load_plant()


@pytest.fixture(scope="module")
def tracks():
    """Every scenario of diagrams/mass_spring.yaml run once on the mass-spring plant."""
    return scenario_tracks(resolve_scenario_file("mass_spring.yaml"))


def test_sdf_parses_offline_with_drakes_names(arm):
    """The SDF parses offline through package.xml, with Drake's link and joint names."""
    instance = arm.GetModelInstanceByName("iiwa14")
    bodies = [arm.get_body(i).name() for i in arm.GetBodyIndices(instance)]
    assert bodies == [f"iiwa_link_{i}" for i in range(8)] + ["iiwa_link_ee"]
    revolute = [
        arm.get_joint(i) for i in arm.GetJointIndices(instance) if arm.get_joint(i).num_positions()
    ]
    assert [j.name() for j in revolute] == [f"iiwa_joint_{i}" for i in range(1, 8)]
    for i, joint in enumerate(revolute, start=1):
        assert isinstance(joint, RevoluteJoint)
        assert joint.parent_body().name() == f"iiwa_link_{i - 1}"
        assert joint.child_body().name() == f"iiwa_link_{i}"
        np.testing.assert_allclose(joint.revolute_axis(), [0, 0, 1], rtol=0, atol=1e-15)
    ee = arm.GetJointByName("iiwa_joint_ee")
    assert ee.type_name() == "weld" and ee.parent_body().name() == "iiwa_link_7"
    assert arm.num_positions() == 7


def test_every_model_parses_strictly_offline():
    """Every shipped SDF and the directives parse with strict parsing (warnings are errors)."""
    for url in [
        IIWA_URL,
        *TOOL_URLS.values(),
        "package://dlo_drake_models/table.sdf",
        "package://dlo_drake_models/gantry.sdf",
    ]:
        plant = MultibodyPlant(0.0)
        parser = make_parser(plant)
        parser.SetStrictParsing()
        assert len(parser.AddModels(url=url)) == 1, url
    plant = MultibodyPlant(0.0)
    parser = make_parser(plant)
    parser.SetStrictParsing()
    ProcessModelDirectives(LoadModelDirectives(str(DIRECTIVES)), plant, parser)
    plant.Finalize()


def test_joint_limits_match_reference(arm):
    """Position, velocity and effort limits of the 7 joints match docs/method.md, Arms."""
    for i, (_, _, limit, velocity, effort) in enumerate(JOINTS, start=1):
        joint = arm.GetJointByName(f"iiwa_joint_{i}")
        assert joint.position_lower_limits()[0] == -limit
        assert joint.position_upper_limits()[0] == limit
        assert joint.velocity_lower_limits()[0] == -velocity
        assert joint.velocity_upper_limits()[0] == velocity
        assert arm.GetJointActuatorByName(f"iiwa_joint_{i}").effort_limit() == effort


def test_link_inertia_matches_reference(arm):
    """Masses, centres of mass and diagonal inertias about the COM match the table exactly."""
    for i in range(8):
        body = arm.GetBodyByName(f"iiwa_link_{i}")
        inertia = body.default_spatial_inertia()
        assert body.default_mass() == MASSES[i]
        np.testing.assert_allclose(inertia.get_com(), COMS[i], rtol=0, atol=1e-15)
        about_com = inertia.Shift(inertia.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(about_com, np.diag(INERTIAS[i]), rtol=1e-12, atol=1e-15)
    assert arm.GetBodyByName("iiwa_link_ee").default_mass() == 0


def test_forward_kinematics_matches_independent_chain(arm):
    """Every link frame and the flange equal the numpy chain T(xyz) RPY(rpy) Rz(q), to 1e-9."""
    context = arm.CreateDefaultContext()
    rng = np.random.default_rng(20240601)
    upper = arm.GetPositionUpperLimits()
    names = [f"iiwa_link_{i}" for i in range(1, 8)] + ["iiwa_link_ee"]
    for _ in range(20):
        q = rng.uniform(-upper, upper)
        arm.SetPositions(context, q)
        for name, expected in zip(names, _reference_fk(q), strict=True):
            X = arm.GetFrameByName(name).CalcPoseInWorld(context).GetAsMatrix4()
            np.testing.assert_allclose(X, expected, rtol=0, atol=1e-9, err_msg=name)


def test_no_self_contact_at_zero_configuration():
    """At q = 0 no two geometries of the arm and its tool touch (after Drake's adjacency filter)."""
    diagram, _plant, scene_graph = _scene(tool="dlo_tool")
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert query.ComputePointPairPenetration() == []


@pytest.mark.parametrize("tool", ["dlo_tool", "dlo_tool_marked"])
def test_clamp_frame_convention(tool):
    """The clamp frame is 0.15 m along the flange z, rotated by pi about x (C's z = -flange z)."""
    plant = _arm_plant(tool)
    context = plant.CreateDefaultContext()
    X_EC = plant.GetFrameByName("clamp").CalcPose(context, plant.GetFrameByName("iiwa_link_ee"))
    expected = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0, 0, 0.15])
    np.testing.assert_allclose(X_EC.GetAsMatrix4(), expected.GetAsMatrix4(), rtol=0, atol=1e-12)
    # With the flange pointing straight down, a heading phi gives X_WC = (RotZ(phi), p).
    flange_down = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0.3, 0.2, 0.2])
    phi = 0.7
    X_WE = flange_down @ RigidTransform(RotationMatrix.MakeZRotation(-phi), [0, 0, 0])
    X_WC = X_WE @ X_EC
    np.testing.assert_allclose(
        X_WC.rotation().matrix(), RotationMatrix.MakeZRotation(phi).matrix(), atol=1e-12
    )
    np.testing.assert_allclose(X_WC.translation(), [0.3, 0.2, 0.05], atol=1e-12)


def _diffuse_colours(plant, scene_graph, instance_name: str) -> list[tuple]:
    inspector = scene_graph.model_inspector()
    instance = plant.GetModelInstanceByName(instance_name)
    colours = []
    for body_index in plant.GetBodyIndices(instance):
        frame_id = plant.GetBodyFrameIdOrThrow(body_index)
        for geometry_id in inspector.GetGeometries(frame_id, Role.kIllustration):
            rgba = inspector.GetIllustrationProperties(geometry_id).GetProperty("phong", "diffuse")
            colours.append((rgba.r(), rgba.g(), rgba.b(), rgba.a()))
    return colours


def test_only_the_start_tool_is_red():
    """tool_left (the marked start tool) has a diffuse 1 0 0 1 visual; tool_right has none."""
    _, plant, scene_graph = _scene(DIRECTIVES)
    assert (1.0, 0.0, 0.0, 1.0) in _diffuse_colours(plant, scene_graph, "tool_left")
    assert (1.0, 0.0, 0.0, 1.0) not in _diffuse_colours(plant, scene_graph, "tool_right")


def test_directives_load_both_arms_tools_and_table(station):
    """The directives give one plant with both arms, both tools, clamp frames and the table."""
    for name in ("iiwa_left", "iiwa_right", "tool_left", "tool_right", "table", "gantry"):
        assert station.HasModelInstanceNamed(name)
    assert station.num_positions() == 14
    left, right = cw.clamp_frames(station)
    assert left.scoped_name().get_full() == "tool_left::clamp"
    assert right.scoped_name().get_full() == "tool_right::clamp"
    context = station.CreateDefaultContext()
    top = station.GetBodyByName("table_top").EvalPoseInWorld(context)
    assert top.translation()[2] == 0
    assert cw.clamp_height(station) == pytest.approx(0.05)
    world_welded = {b.index() for b in station.GetBodiesWeldedTo(station.world_body())}
    for arm, tool in ARMS:
        arm_instance = station.GetModelInstanceByName(arm)
        tool_instance = station.GetModelInstanceByName(tool)
        assert station.GetBodyByName("iiwa_link_0", arm_instance).index() in world_welded
        tool_body = station.GetBodyByName("tool_body", tool_instance)
        flange = station.GetBodyByName("iiwa_link_ee", arm_instance)
        assert flange.index() in {b.index() for b in station.GetBodiesWeldedTo(tool_body)}
        X_ET = tool_body.body_frame().CalcPose(context, flange.body_frame())
        assert X_ET.IsNearlyIdentity(1e-12)


def test_default_positions_clamp_the_straight_dlo_ends(station):
    """The default joint positions hold the clamps at U1's ends, tool vertical, without contact."""
    ik = cw.ClampIk(station)
    targets = ik.targets([0.0, 0.0, 0.0, 0.7, 0.0, math.pi])
    position_error, angle_error = ik.errors(station.GetDefaultPositions(), targets)
    assert position_error < 1e-4 and angle_error < math.radians(0.01)
    clearance = cw.Clearance()
    arm_arm, arm_scene = clearance(station.GetDefaultPositions())
    assert arm_arm > 0.05 and arm_scene > 0.03


def test_workspace_settled_initial_and_final_shapes(station, tracks):
    """For every scenario, IK from the home posture reaches both clamps of the settled initial
    and final shapes within 1 mm / 1 deg and the station's joint-limit margin."""
    ik = cw.ClampIk(station)
    for name, track in tracks.items():
        for which in ("settled", "final"):
            solution = ik.solve(track[which], ik.home)
            assert solution.success, f"{name} {which}: {track[which]}"
            assert np.all(np.abs(solution.q) <= ik.upper + 1e-9)
            assert solution.position_error <= cw.POSITION_TOLERANCE + 1e-6
            assert solution.angle_error <= cw.ANGLE_TOLERANCE + 1e-6


@pytest.mark.slow
def test_workspace_every_tick_continuous(station, tracks):
    """Every tick of every scenario has a solution, seeded from the last, with no branch jump."""
    ik = cw.ClampIk(station)
    for name, track in tracks.items():
        check = cw.check_track(ik, track["ticks"])
        assert check.failures == [], f"{name}: ticks {check.failures} unreachable"
        assert check.min_margin >= (1 - POSITION_LIMIT_FRACTION) * 2.0944 - 1e-6, name
        # One control tick moves a clamp at most 3 cm / 0.08 rad: the joints follow smoothly.
        assert check.max_step < 0.3, f"{name}: joint step {check.max_step:.3f} rad"
