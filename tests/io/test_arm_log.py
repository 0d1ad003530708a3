"""The arms in the run log: joints, links for Foxglove's 3D panel, safety events, LCM links."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource, LogVectorOutput

from dlo_drake.diagram import build_diagram
from dlo_drake.hardware.lcm_io import LinkState, ignored_tallies
from dlo_drake.hardware.message_stream import Problem
from dlo_drake.hardware.safety import (
    GripperCommandSafety,
    GripperLimits,
    JointCommandSafety,
    LinkWatchdog,
)
from dlo_drake.io.arm_logger import ArmLogger
from dlo_drake.io.arm_scene import LinkTransformsEncoder, link_transforms, quaternions_wxyz
from dlo_drake.io.mcap_reader import read_run, schema_names
from dlo_drake.io.mcap_schemas import ARM_JOINT_FIELDS, ARM_LOG_PERIOD
from dlo_drake.io.mcap_writer import RunLogWriter
from dlo_drake.io.report import write_report
from dlo_drake.plants.iiwa_station import IiwaStation
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes

ROOT = Path(__file__).parents[2]
IIWA_SIM = ROOT / "diagrams" / "iiwa_sim.yaml"
IIWA_LCM = ROOT / "diagrams" / "iiwa_lcm.yaml"
DIRECTIVES = "package://dlo_drake_models/dual_iiwa_table.dmd.yaml"
DURATION = 2.0  # s of simulated time: two control ticks.
TOOL_CLAMP = np.array([0.0, 0.0, 0.15])  # The clamp frame in tool_body (models/tools/*.sdf).


@dataclasses.dataclass
class ArmRun:
    path: Path
    scenario: object
    diagram: object  # The closed loop's Diagram.
    context: object  # Its context at the end of the run.


@pytest.fixture(scope="module")
def arm_run(tmp_path_factory) -> ArmRun:
    """U1 on the simulated arms for DURATION s, logged."""
    scenario = load_scenario(IIWA_SIM, "U1")
    path = tmp_path_factory.mktemp("arms") / "run.mcap"
    loop = build_diagram(scenario, *task_shapes(scenario), log_path=path)
    simulator = Simulator(loop.diagram)
    loop.set_initial_state(simulator.get_mutable_context())
    simulator.AdvanceTo(DURATION)
    loop.logger.close()
    return ArmRun(path, scenario, loop.diagram, simulator.get_context())


def _messages(path: Path, topic: str) -> list:
    with open(path, "rb") as stream:
        return [
            (message.log_time, message.data)
            for _, _, message in make_reader(stream).iter_messages(topics=[topic])
        ]


def test_the_arm_topics_have_their_schemas_and_rate(arm_run):
    names = schema_names(arm_run.path)
    assert names["/arms/left/joints"] == names["/arms/right/joints"] == "dlo_drake.ArmJoints"
    assert names["/arms/transforms"] == "foxglove.FrameTransforms"
    assert names["/arms/scene"] == "foxglove.SceneUpdate"
    assert names["/safety/events"] == "dlo_drake.SafetyEvent"
    stamps = np.array([stamp for stamp, _ in _messages(arm_run.path, "/arms/left/joints")])
    expected = np.arange(0, round(DURATION / ARM_LOG_PERIOD) + 1) * ARM_LOG_PERIOD
    np.testing.assert_allclose(stamps * 1e-9, expected, atol=1e-9)
    assert 1 / ARM_LOG_PERIOD >= 20
    for _, data in _messages(arm_run.path, "/arms/right/joints"):
        sample = json.loads(data)
        assert set(sample) == {"time_s", *ARM_JOINT_FIELDS}
        assert all(len(sample[field]) == 7 for field in ARM_JOINT_FIELDS)
    assert len(_messages(arm_run.path, "/arms/transforms")) == len(stamps)


def test_the_reader_returns_what_the_station_output(arm_run, tmp_path):
    """Every sample read back is the station's `<arm>.joints` output that a vector log sink
    sampled at the same times, bit for bit (the arms moved by a constant command)."""
    scenario = arm_run.scenario
    initial, _ = task_shapes(scenario)
    station = IiwaStation(scenario.plant, scenario.plant_dlo_params(), initial)
    builder = DiagramBuilder()
    system = builder.AddSystem(station.diagram)
    command = builder.AddSystem(ConstantVectorSource([0.02, 0.01, 0.1, -0.02, 0.0, 0.0]))
    builder.Connect(command.get_output_port(), system.GetInputPort("gripper_velocity_command"))
    writer = RunLogWriter(tmp_path / "station.mcap", num_points=2, scenario_yaml="")
    logger = builder.AddSystem(ArmLogger(writer, scenario.plant.directives, station.arm_names))
    sinks = {}
    for name in station.arm_names:
        port = system.GetOutputPort(f"{name}.joints")
        builder.Connect(port, logger.GetInputPort(f"{name}.joints"))
        sinks[name] = LogVectorOutput(port, builder, ARM_LOG_PERIOD)
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    station.set_initial_state(system.GetMyMutableContextFromRoot(context))
    simulator.AdvanceTo(0.5)
    writer.close()
    record = read_run(tmp_path / "station.mcap")
    assert set(record.arms) == {"iiwa_left", "iiwa_right"}
    for name, sink in sinks.items():
        log, arm = sink.FindLog(context), record.arms[name]
        np.testing.assert_array_equal(arm.times, log.sample_times())
        logged = np.concatenate([getattr(arm, field) for field in ARM_JOINT_FIELDS], axis=1)
        np.testing.assert_array_equal(logged, log.data().T)
        assert np.ptp(arm.position_measured, axis=0).max() > 1e-3  # The arm moved.
        assert np.all(arm.position_lower < arm.position_measured)
        assert np.all(arm.position_measured < arm.position_upper)
        np.testing.assert_allclose(arm.position_upper, [2.96706, 2.0944] * 3 + [3.05433])
        assert np.any(arm.torque_measured != 0) and np.all(np.isfinite(arm.torque_external))


def test_the_links_are_drawn_where_the_arms_hold_the_cable(arm_run):
    """Foxglove's view: every link's frame has a transform from world, the scene's entities are
    locked to those frames, and each tool's clamp (from its transform) is at the gripper pose
    of /dlo/grippers at the same stamp, at the clamp height."""
    ((_, scene_data),) = _messages(arm_run.path, "/arms/scene")
    scene = SceneUpdate.FromString(scene_data)
    entities = {entity.id: entity for entity in scene.entities}
    links = [f"{arm}::iiwa_link_{i}" for arm in ("iiwa_left", "iiwa_right") for i in range(8)]
    assert set(links) | {"tool_left::tool_body", "tool_right::tool_body"} <= set(entities)
    for link in links:
        entity = entities[link]
        assert entity.frame_id == link and entity.frame_locked
        assert len(entity.cylinders) >= 1
    # The model's shapes (models/iiwa14/iiwa14.sdf): link 0's base, link 1's body and shoulder.
    (base,) = entities["iiwa_left::iiwa_link_0"].cylinders
    assert (base.size.x, base.size.y, base.size.z) == pytest.approx((0.2, 0.2, 0.1575))
    assert base.pose.position.z == pytest.approx(0.07875)
    link_1 = entities["iiwa_right::iiwa_link_1"]
    assert link_1.cylinders[0].size.z == pytest.approx(0.18)
    assert link_1.spheres[0].size.x == pytest.approx(0.14)
    assert link_1.spheres[0].pose.position.z == pytest.approx(0.2025)
    (jaw,) = entities["tool_left::tool_body"].cubes
    assert (jaw.size.x, jaw.size.y, jaw.size.z) == pytest.approx((0.04, 0.03, 0.03))
    transforms = {
        stamp: {t.child_frame_id: t for t in FrameTransforms.FromString(data).transforms}
        for stamp, data in _messages(arm_run.path, "/arms/transforms")
    }
    grippers = _messages(arm_run.path, "/dlo/grippers")
    assert len(grippers) == round(DURATION) + 1
    height = arm_run.scenario.plant.clamp_height
    for stamp, data in grippers:
        frames = transforms[stamp]
        assert all(frames[link].parent_frame_id == "world" for link in links)
        for transform in FrameTransforms.FromString(data).transforms:
            tool = {"gripper_1": "tool_left", "gripper_2": "tool_right"}[transform.child_frame_id]
            clamp = _apply(frames[f"{tool}::tool_body"], TOOL_CLAMP)
            gripper = transform.translation
            np.testing.assert_allclose(clamp, [gripper.x, gripper.y, height], atol=2e-3)
    first, last = min(transforms), max(transforms)
    moved = _position(transforms[last]["iiwa_right::iiwa_link_7"]) - _position(
        transforms[first]["iiwa_right::iiwa_link_7"]
    )
    assert np.linalg.norm(moved) > 1e-3


def test_the_scene_holds_the_worlds_fixed_geometry_where_the_plant_has_it(arm_run):
    """The table and the gantry the arms hang from, with no configuration: every visual
    geometry of the simulated plant's bodies welded to the world (but the arms' bases, drawn
    with the arms) is a cube of entity ``<model>::<body>`` in frame world, at its pose in the
    plant's world and of its size; the table is the 1.6 x 1.2 x 0.05 m top of
    models/table.sdf, its surface at z = 0."""
    ((_, scene_data),) = _messages(arm_run.path, "/arms/scene")
    entities = {entity.id: entity for entity in SceneUpdate.FromString(scene_data).entities}
    station = arm_run.diagram.GetSubsystemByName("plant")
    plant = station.GetSubsystemByName("plant")
    scene_graph = station.GetSubsystemByName("scene_graph")
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(arm_run.context)
    )
    arms = {plant.GetModelInstanceByName(name) for name in ("iiwa_left", "iiwa_right")}
    fixed = [
        body
        for body in plant.GetBodiesWeldedTo(plant.world_body())
        if body.model_instance() not in arms
    ]
    drawn = 0
    for body in fixed:
        for geometry in plant.GetVisualGeometriesForBody(body):
            entity = entities[f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"]
            assert entity.frame_id == "world"
            shape = query.inspector().GetShape(geometry)
            assert isinstance(shape, Box), f"{body.name()}: a {type(shape).__name__}"
            X_WG = query.GetPoseInWorld(geometry)
            matches = [
                cube
                for cube in entity.cubes
                if np.allclose(_pose_position(cube.pose), X_WG.translation(), atol=1e-9)
                and np.allclose(
                    (cube.size.x, cube.size.y, cube.size.z),
                    (shape.width(), shape.depth(), shape.height()),
                )
                and abs(_pose_quaternion(cube.pose) @ X_WG.rotation().ToQuaternion().wxyz())
                == pytest.approx(1.0)
            ]
            assert len(matches) == 1, f"{body.name()}: {X_WG.translation()}"
            drawn += 1
    assert drawn == sum(
        len(entity.cubes) for entity in entities.values() if entity.frame_id == "world"
    )
    (table,) = entities["table::table_top"].cubes
    assert _pose_position(table.pose) == pytest.approx([0.35, 0.1, -0.025])
    assert (table.size.x, table.size.y, table.size.z) == pytest.approx((1.6, 1.2, 0.05))
    assert len(entities["gantry::frame"].cubes) == 3  # The beam and its two posts.


def _pose_position(pose) -> np.ndarray:
    return np.array([pose.position.x, pose.position.y, pose.position.z])


def _pose_quaternion(pose) -> np.ndarray:
    q = pose.orientation
    return np.array([q.w, q.x, q.y, q.z])


def _position(transform) -> np.ndarray:
    return np.array([transform.translation.x, transform.translation.y, transform.translation.z])


def _apply(transform, point: np.ndarray) -> np.ndarray:
    """The point (in the child frame) in the parent frame."""
    q = transform.rotation
    w, u = q.w, np.array([q.x, q.y, q.z])
    rotated = point + 2.0 * np.cross(u, np.cross(u, point) + w * point)
    return _position(transform) + rotated


def test_the_report_draws_the_joints(arm_run, tmp_path):
    paths = write_report(read_run(arm_run.path), tmp_path)
    assert tmp_path / "joints.png" in paths
    assert (tmp_path / "joints.png").stat().st_size > 10_000


def test_a_clip_a_hold_and_a_trip_are_logged(tmp_path):
    """A target past the limits is clipped at every update (one event a sample, counting the
    updates), a fault then holds; the watchdog's trip is one event with its reason; the LCM
    links' counts are written once a second."""
    builder = DiagramBuilder()
    period = 0.005
    safety = builder.AddNamedSystem(
        "iiwa_left.joint_safety",
        JointCommandSafety(-np.ones(7), np.ones(7), np.full(7, 2.0), period, margin=0.1),
    )
    desired = builder.AddSystem(ConstantVectorSource([5.0] + [0.0] * 6))  # Joint 1 past.
    builder.Connect(desired.get_output_port(), safety.GetInputPort("position_desired"))
    watchdog = builder.AddNamedSystem("watchdog", LinkWatchdog([("IIWA_STATUS", 0.5)], period))
    received = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(received.get_output_port(), watchdog.GetInputPort("IIWA_STATUS.received_at"))
    text = builder.AddSystem(ConstantValueSource(AbstractValue.Make("nothing arrived since")))
    builder.Connect(text.get_output_port(), watchdog.GetInputPort("IIWA_STATUS.since_used"))
    builder.Connect(watchdog.GetOutputPort("fault"), safety.GetInputPort("fault"))
    path = tmp_path / "events.mcap"
    writer = RunLogWriter(path, num_points=2, scenario_yaml="")
    logger = builder.AddSystem(
        ArmLogger(
            writer,
            DIRECTIVES,
            ["iiwa_left", "iiwa_right"],
            num_safety_sources=2,
            link_channels=("IIWA_STATUS",),
        )
    )
    for index, system in enumerate((safety, watchdog)):
        builder.Connect(
            system.GetOutputPort("safety_events"), logger.GetInputPort(f"safety_events_{index}")
        )
    counts = builder.AddSystem(ConstantVectorSource([40.0, 3.0]))
    builder.Connect(counts.get_output_port(), logger.GetInputPort("IIWA_STATUS.counts"))
    for name in ("iiwa_left", "iiwa_right"):
        joints = builder.AddSystem(ConstantVectorSource(np.zeros(35)))
        builder.Connect(joints.get_output_port(), logger.GetInputPort(f"{name}.joints"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.0)
    writer.close()

    events = read_run(path).safety_events
    clips = [e for e in events if e["kind"] == "clip"]
    holds = [e for e in events if e["kind"] == "hold"]
    (trip,) = [e for e in events if e["kind"] == "watchdog trip"]
    # Updates at 0, 5, ..., 500 ms clip; at 505 ms the watchdog trips (its unrestricted update
    # comes before the discrete ones) and the joint layer holds from then to 995 ms.
    assert sum(e["count"] for e in clips) == clips[-1]["total"] == 101
    assert clips[0]["source"] == "iiwa_left.joint_safety"
    assert clips[0]["values"]["joint"] == 1 and clips[0]["values"]["target_rad"] == 5.0
    assert all(
        e["reason"] == "the target was outside the position limits less the margin" for e in clips
    )
    # The first event, at the first sample after t = 0: the updates before it, the latest's
    # command that many steps of 0.9 x the velocity limit x period from 0.
    steps = round(ARM_LOG_PERIOD / period)
    assert clips[0]["count"] == steps
    assert math.isclose(clips[0]["time_s"], ARM_LOG_PERIOD - period)
    assert clips[0]["values"]["command_rad"] == pytest.approx(steps * 0.9 * 2.0 * period)
    assert clips[-1]["values"]["command_rad"] == pytest.approx(0.9)  # The limit less the margin.
    assert sum(e["count"] for e in holds) == holds[-1]["total"] == 99
    assert trip["source"] == "watchdog" and trip["total"] == 1
    assert math.isclose(trip["time_s"], 0.505)
    assert trip["reason"].startswith("no valid message on IIWA_STATUS for 505 ms")
    assert trip["values"] == {"link": "IIWA_STATUS", "silence_s": pytest.approx(0.505)}
    links = read_run(path).lcm_links
    assert [entry["time_s"] for entry in links] == [0.0, 1.0]
    assert links[0]["links"] == {"IIWA_STATUS": {"used": 40, "ignored": 3}}


def _arm_logger_run(tmp_path, systems, duration: float):
    """Run `systems` ({name: (builder) -> system with a safety_events output}) with an ArmLogger
    reading their events (still arms) for `duration` s; return the log's safety events."""
    builder = DiagramBuilder()
    sources = [add(builder) for add in systems]
    path = tmp_path / "events.mcap"
    writer = RunLogWriter(path, num_points=2, scenario_yaml="")
    logger = builder.AddSystem(
        ArmLogger(writer, DIRECTIVES, ["iiwa_left", "iiwa_right"], num_safety_sources=len(sources))
    )
    for index, system in enumerate(sources):
        builder.Connect(
            system.GetOutputPort("safety_events"), logger.GetInputPort(f"safety_events_{index}")
        )
    for name in ("iiwa_left", "iiwa_right"):
        joints = builder.AddSystem(ConstantVectorSource(np.zeros(35)))
        builder.Connect(joints.get_output_port(), logger.GetInputPort(f"{name}.joints"))
    Simulator(builder.Build()).AdvanceTo(duration)
    writer.close()
    return read_run(path).safety_events


def test_gripper_clips_are_logged_with_their_limit_and_values(tmp_path):
    """A command past the speed limit, with gripper 2 outside the workspace box and commanded
    further out, is clipped at every update of the gripper layer: the log holds, per limit, the
    updates counted and the latest's requested and applied values in SI units."""
    period = 0.005
    limits = GripperLimits(0.03, 0.08, (-0.3, 1.0, -0.8, 0.8), max_gripper_distance=2.0)

    def gripper_safety(builder):
        safety = builder.AddNamedSystem("gripper_safety", GripperCommandSafety(limits, period))
        command = builder.AddSystem(ConstantVectorSource([0.05, 0.0, 0.0, 0.0, 0.02, 0.0]))
        poses = builder.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0, 0.5, 0.85, np.pi]))
        builder.Connect(command.get_output_port(), safety.GetInputPort("gripper_velocity_command"))
        builder.Connect(poses.get_output_port(), safety.GetInputPort("gripper_poses"))
        return safety

    events = _arm_logger_run(tmp_path, [gripper_safety], 1.0)
    assert {event["source"] for event in events} == {"gripper_safety"}
    speed = [e for e in events if e["kind"] == "clip: speed"]
    workspace = [e for e in events if e["kind"] == "clip: workspace"]
    assert len(speed) + len(workspace) == len(events)  # No distance clip, nothing not finite.
    # Updates at 0, 5, ..., 995 ms (the last sample at 1 s writes those since 960 ms).
    for clips in (speed, workspace):
        assert sum(e["count"] for e in clips) == clips[-1]["total"] == 200
        assert clips[0]["count"] == round(ARM_LOG_PERIOD / period)
        assert math.isclose(clips[-1]["time_s"], 0.995)
    assert speed[-1]["reason"] == "a velocity component exceeded its speed limit"
    assert speed[-1]["values"] == {
        "component": "vx1",
        "requested_m_s": 0.05,
        "applied_m_s": 0.03,
        "limit_m_s": 0.03,
    }
    assert workspace[-1]["reason"] == (
        "a clamp point at the workspace box's edge was commanded outwards"
    )
    assert workspace[-1]["values"] == {
        "component": "vy2",
        "position_m": 0.85,
        "bound_m": 0.8,
        "requested_m_s": 0.02,
        "applied_m_s": 0.0,
    }


def test_a_non_finite_gripper_pose_is_logged_even_when_the_command_is_still(tmp_path):
    """A still command with a NaN pose is no motion, as commanded, but the pose is named."""
    limits = GripperLimits(0.03, 0.08, (-0.3, 1.0, -0.8, 0.8), max_gripper_distance=2.0)

    def gripper_safety(builder):
        safety = builder.AddNamedSystem("gripper_safety", GripperCommandSafety(limits, 0.005))
        command = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
        poses = builder.AddSystem(ConstantVectorSource([0.0, np.nan, 0.0, 0.5, 0.0, np.pi]))
        builder.Connect(command.get_output_port(), safety.GetInputPort("gripper_velocity_command"))
        builder.Connect(poses.get_output_port(), safety.GetInputPort("gripper_poses"))
        return safety

    events = _arm_logger_run(tmp_path, [gripper_safety], 2 * ARM_LOG_PERIOD)
    assert {event["kind"] for event in events} == {"clip: not finite"}
    # The updates at 0, 5, ..., 75 ms, before the last sample (at 80 ms, the update then comes
    # after it).
    assert events[-1]["total"] == round(2 * ARM_LOG_PERIOD / 0.005)
    assert events[-1]["values"] == {"pose": "y1"}


def test_the_lcm_arms_log_the_gripper_layer(tmp_path):
    """On `!IiwaLcm`, the run log's ArmLogger reads the gripper layer's events (besides the
    joint layers', the watchdog's and the links'): built, not connected to any arm."""
    scenario = load_scenario(IIWA_LCM, "U1")
    scenario.plant_lcm_bus().lcm_url = "memq://gripper_layer_wiring"
    loop = build_diagram(scenario, *task_shapes(scenario), log_path=tmp_path / "run.mcap")
    loop.logger.close()
    arm_logger = loop.diagram.GetSubsystemByName("arm_logger")
    context = arm_logger.GetMyContextFromRoot(loop.diagram.CreateDefaultContext())
    kinds = {
        (tally.source, tally.kind)
        for i in range(arm_logger.num_input_ports())
        if arm_logger.get_input_port(i).get_name().startswith("safety_events_")
        for tally in arm_logger.get_input_port(i).Eval(context)
    }
    gripper = {
        ("gripper_safety", f"clip: {limit}")
        for limit in ("not finite", "speed", "workspace", "gripper distance")
    }
    joints = {
        (f"iiwa_{side}.joint_safety", kind)
        for side in ("left", "right")
        for kind in ("clip", "hold")
    }
    assert gripper | joints | {("watchdog", "watchdog trip")} <= kinds


def test_ignored_messages_are_tallied_by_kind():
    link = LinkState(
        ignored={"jump": 2, "wrong size": 1}, latest_problem=Problem("jump", "joint 3 moved")
    )
    jump, size = ignored_tallies("IIWA_STATUS", link)
    assert (jump.kind, jump.total, jump.reason) == ("ignored: jump", 2, "jump (joint 3 moved)")
    assert (size.kind, size.total, size.reason) == ("ignored: wrong size", 1, "")
    assert math.isnan(jump.time_s)


def test_quaternions_and_the_transforms_template_match_drakes():
    """The vectorized rotation-to-quaternion equals Drake's (up to sign) for random rotations
    and the half-turns where the trace vanishes; the template-written FrameTransforms parse as
    the message built field by field."""
    rng = np.random.default_rng(3)
    rotations = [RotationMatrix(RollPitchYaw(*rng.uniform(-np.pi, np.pi, 3))) for _ in range(50)]
    rotations += [RotationMatrix.MakeXRotation(np.pi), RotationMatrix.MakeZRotation(np.pi)]
    rotations += [RotationMatrix(RollPitchYaw(np.pi, 0.0, np.pi / 2)), RotationMatrix()]
    ours = quaternions_wxyz(np.array([r.matrix() for r in rotations]))
    drakes = np.array([r.ToQuaternion().wxyz() for r in rotations])
    np.testing.assert_allclose(np.abs(np.sum(ours * drakes, axis=1)), 1.0, atol=1e-12)
    frames = [f"link_{i}" for i in range(len(rotations))]
    poses = np.concatenate([rng.normal(size=(len(rotations), 3)), ours], axis=1)
    poses[0, :3] = 0.0  # Zeros are written explicitly into the template, and still parse.
    encoded = LinkTransformsEncoder(frames).encode(1_234_567_890, poses)
    assert FrameTransforms.FromString(encoded) == FrameTransforms.FromString(
        link_transforms(1_234_567_890, frames, poses)
    )
