import dataclasses
import json
import math
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pool, message_factory
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from mcap.reader import make_reader
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from dlo_drake.diagram import build_diagram
from dlo_drake.io.mcap_log import (
    COMMAND_TOPIC,
    GRIPPERS_TOPIC,
    METRICS_TOPIC,
    PLAN_TOPIC,
    SCENE_TOPIC,
    McapLogger,
    RunLogWriter,
    read_run,
    schema_names,
)
from dlo_drake.io.run_summary import RunSummary
from dlo_drake.metrics import iteration_metrics
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes

ROOT = Path(__file__).parents[2]
MASS_SPRING = ROOT / "diagrams" / "mass_spring.yaml"
SINKS = (
    "dlo_points",
    "target_points",
    "gripper_poses",
    "gripper_velocity_command",
    "plan_status",
    "solver_status",
)


@dataclasses.dataclass
class LoggedLoop:
    """The closed loop of a scenario with a McapLogger and vector sinks on its exports."""

    scenario: object
    loop: object
    logger: McapLogger
    simulator: Simulator
    sinks: dict

    @property
    def context(self):
        return self.simulator.get_context()

    def history(self, name: str) -> np.ndarray:
        """(T, size) the sink's samples of the exported port `name`."""
        return self.sinks[name].FindLog(self.context).data().T

    def times(self) -> np.ndarray:
        return self.sinks["dlo_points"].FindLog(self.context).sample_times()

    def iterations(self) -> int:
        planner_context = self.loop.planner.GetMyContextFromRoot(self.context)
        return self.loop.planner.plan(planner_context).progress.total_iterations

    def run_until_done(self) -> None:
        """As dlo_drake.simulation.run: stop when the planner says done."""
        done = self.loop.planner.GetOutputPort("done")
        planner_context = self.loop.planner.GetMyContextFromRoot(self.context)

        def monitor(_):
            if done.Eval(planner_context)[0] > 0.5:
                return EventStatus.ReachedTermination(self.loop.planner, "done")
            return EventStatus.Succeeded()

        self.simulator.set_monitor(monitor)
        self.simulator.AdvanceTo(1000 * self.scenario.controller.period)


def logged_loop(path, name="U1", **logger_options) -> LoggedLoop:
    """Wrap build_diagram's closed loop with a McapLogger (and sinks to compare it with)."""
    scenario = load_scenario(MASS_SPRING, name)
    loop = build_diagram(scenario, *task_shapes(scenario))
    period = scenario.controller.period
    builder = DiagramBuilder()
    closed_loop = builder.AddSystem(loop.diagram)
    logger = builder.AddSystem(
        McapLogger(
            path,
            num_points=scenario.dlo.num_points,
            period=period,
            scenario_yaml=yaml_dump_typed(scenario),
            **logger_options,
        )
    )
    for port in (*McapLogger.VECTOR_INPUTS, "planned_shapes"):
        builder.Connect(closed_loop.GetOutputPort(port), logger.GetInputPort(port))
    sinks = {
        port: LogVectorOutput(closed_loop.GetOutputPort(port), builder, period) for port in SINKS
    }
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    return LoggedLoop(scenario, loop, logger, simulator, sinks)


def summary_fields(**fields) -> dict:
    """A complete run summary's fields (`RunSummary.to_dict()`), with `fields` changed."""
    points = [[0.0, 0.0]] * 10
    return {
        "scenario": "U1",
        "method": "isg",
        "outcome": "converged",
        "reason": "e_mean below the threshold",
        "interrupted": False,
        "converged": True,
        "iterations": 0,
        "iteration_budget": 540,
        "num_shapes": 27,
        "e_mean_m": 0.0,
        "e_std_m": 0.0,
        "threshold_m": 0.007,
        "wall_time_s": 0.1,
        "simulated_time_s": 26.0,
        "failed_solves": 0,
        "held_ticks": 0,
        "num_points": 10,
        "dlo_length_m": 0.7,
        "plant_dlo": {"length": 0.7, "diameter": 0.007, "youngs_modulus": 126e6, "num_points": 10},
        "step_m": 0.01,
        "initial_points": points,
        "settled_initial_points": points,
        "desired_points": points,
        "final_points": points,
        "realtime_factor": 260.0,
    } | fields


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """U1 run to done, its final sample, summary and close written."""
    path = tmp_path_factory.mktemp("log") / "u1.mcap"
    run = logged_loop(path, chunk_bytes=4096)
    run.run_until_done()
    run.final_written = run.logger.write_final(run.context)
    run.summary = summary_fields(iterations=run.iterations(), e_mean_m=np.float64(1.5))
    run.logger.write_summary(run.summary)
    run.logger.close()
    run.path = path
    return run


def messages(path, topic):
    with open(path, "rb") as stream:
        return [
            message
            for _, channel, message in make_reader(stream, validate_crcs=True).iter_messages()
            if channel.topic == topic
        ]


def test_schema_names_are_foxgloves_and_ours(finished_run):
    """The channels carry foxglove.SceneUpdate / FrameTransforms (protobuf) and two JSON
    schemas, as the mcap reader reads them back."""
    assert schema_names(finished_run.path) == {
        SCENE_TOPIC: "foxglove.SceneUpdate",
        PLAN_TOPIC: "foxglove.SceneUpdate",
        GRIPPERS_TOPIC: "foxglove.FrameTransforms",
        METRICS_TOPIC: "dlo_drake.IterationMetrics",
        COMMAND_TOPIC: "dlo_drake.GripperCommand",
    }
    with open(finished_run.path, "rb") as stream:
        summary = make_reader(stream, validate_crcs=True).get_summary()
    encodings = {
        channel.topic: (summary.schemas[channel.schema_id].encoding, channel.message_encoding)
        for channel in summary.channels.values()
    }
    assert encodings == {
        SCENE_TOPIC: ("protobuf", "protobuf"),
        PLAN_TOPIC: ("protobuf", "protobuf"),
        GRIPPERS_TOPIC: ("protobuf", "protobuf"),
        METRICS_TOPIC: ("jsonschema", "json"),
        COMMAND_TOPIC: ("jsonschema", "json"),
    }


def test_messages_decode_with_the_schemas_in_the_file(finished_run):
    """A reader that knows only the file's FileDescriptorSets decodes the scene and transforms
    to the logged sample: points at z = 0 in world, persistent entities, stamps = log time."""
    classes = {}
    decoded = {}
    with open(finished_run.path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(topics=[SCENE_TOPIC, GRIPPERS_TOPIC]):
            if schema.id not in classes:
                pool = descriptor_pool.DescriptorPool()
                for file in FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(file)
                descriptor = pool.FindMessageTypeByName(schema.name)
                classes[schema.id] = message_factory.GetMessageClass(descriptor)
            decoded.setdefault(channel.topic, []).append(
                (message.log_time, classes[schema.id].FromString(message.data))
            )
    assert summary.statistics.message_count > 0
    points = finished_run.history("dlo_points").reshape(len(finished_run.times()), -1, 2)
    targets = finished_run.history("target_points").reshape(points.shape)
    poses = finished_run.history("gripper_poses")
    for k, (log_time, scene) in enumerate(decoded[SCENE_TOPIC]):
        entities = {entity.id: entity for entity in scene.entities}
        assert set(entities) == {"dlo", "target", "grippers"}
        for entity in entities.values():
            assert entity.frame_id == "world"
            assert entity.timestamp.seconds * 10**9 + entity.timestamp.nanos == log_time
            assert entity.lifetime.seconds == entity.lifetime.nanos == 0
        line = [(p.x, p.y, p.z) for p in entities["dlo"].lines[0].points]
        spheres = [
            (s.pose.position.x, s.pose.position.y, s.pose.position.z)
            for s in entities["dlo"].spheres
        ]
        np.testing.assert_array_equal(np.array(line)[:, :2], points[k])
        np.testing.assert_array_equal(np.array(spheres), np.array(line))
        np.testing.assert_array_equal(np.array(line)[:, 2], 0.0)
        target = [(p.x, p.y) for p in entities["target"].lines[0].points]
        np.testing.assert_array_equal(target, targets[k])
        for arrow, pose in zip(
            entities["grippers"].arrows, (poses[k, :3], poses[k, 3:]), strict=True
        ):
            assert (arrow.pose.position.x, arrow.pose.position.y) == tuple(pose[:2])
            heading = 2 * math.atan2(arrow.pose.orientation.z, arrow.pose.orientation.w)
            assert math.remainder(heading - pose[2], 2 * math.pi) == pytest.approx(0, abs=1e-12)
    for k, (log_time, transforms) in enumerate(decoded[GRIPPERS_TOPIC]):
        assert [(t.parent_frame_id, t.child_frame_id) for t in transforms.transforms] == [
            ("world", "gripper_1"),
            ("world", "gripper_2"),
        ]
        for transform, pose in zip(
            transforms.transforms, (poses[k, :3], poses[k, 3:]), strict=True
        ):
            assert transform.timestamp.seconds * 10**9 + transform.timestamp.nanos == log_time
            assert (transform.translation.x, transform.translation.y, transform.translation.z) == (
                pose[0],
                pose[1],
                0.0,
            )
            assert transform.rotation.x == transform.rotation.y == 0.0
            assert transform.rotation.z == pytest.approx(math.sin(pose[2] / 2), abs=1e-15)
            assert transform.rotation.w == pytest.approx(math.cos(pose[2] / 2), abs=1e-15)
    assert len(decoded[SCENE_TOPIC]) == len(decoded[GRIPPERS_TOPIC]) == len(points)


def test_the_plan_is_logged_once_with_every_shape(finished_run):
    """/dlo/plan holds the desired shape and the K planned shapes, written once (the plan does
    not change in a run)."""
    (message,) = messages(finished_run.path, PLAN_TOPIC)
    entities = {entity.id: entity for entity in SceneUpdate.FromString(message.data).entities}
    planner_context = finished_run.loop.planner.GetMyContextFromRoot(finished_run.context)
    shapes = finished_run.loop.planner.plan(planner_context).shapes
    planned = [[(p.x, p.y) for p in line.points] for line in entities["intermediary"].lines]
    np.testing.assert_array_equal(planned, shapes)
    desired = [(p.x, p.y) for p in entities["desired"].lines[0].points]
    np.testing.assert_array_equal(desired, finished_run.loop.desired_points)
    assert message.log_time == 0


def test_a_tick_sample_is_what_the_controller_solved_with(tmp_path):
    """The sample at tick k holds exactly the points, poses and target the controller's solve at
    tick k used (a publish at t runs before the updates at t), the first at t = 0."""
    run = logged_loop(tmp_path / "ticks.mcap")
    period = run.scenario.controller.period
    controller_context = run.loop.controller.GetMyContextFromRoot(run.simulator.get_context())
    used = []
    for k in range(4):
        run.simulator.AdvanceTo((k + 0.25) * period)
        memory = controller_context.get_abstract_state(0).get_value()
        used.append((memory.points, memory.poses, memory.target))
    run.logger.close()
    record = read_run(tmp_path / "ticks.mcap")
    np.testing.assert_array_equal(record.times, np.arange(4) * period)
    for k, (points, poses, target) in enumerate(used):
        np.testing.assert_array_equal(record.points[k].reshape(-1), points)
        np.testing.assert_array_equal(record.gripper_poses[k], poses)
        np.testing.assert_array_equal(record.targets[k].reshape(-1), target)
        assert record.metrics[k]["iteration"] == k


def test_one_metrics_message_per_iteration_plus_the_initial_sample(finished_run):
    """A run that counted I iterations logs I + 1 metrics messages, with iterations 0..I; its
    final sample (stopped at a tick) is not written twice."""
    iterations = finished_run.iterations()
    metrics = [json.loads(m.data) for m in messages(finished_run.path, METRICS_TOPIC)]
    assert iterations > 10
    assert not finished_run.final_written
    assert [sample["iteration"] for sample in metrics] == list(range(iterations + 1))
    for topic in (SCENE_TOPIC, GRIPPERS_TOPIC, COMMAND_TOPIC):
        assert len(messages(finished_run.path, topic)) == iterations + 1


def test_write_final_logs_a_stop_between_ticks(tmp_path):
    """Stopped half a period after tick 3 (as a plant failure would), write_final adds the
    sample with iteration 4 stamped 3.5 periods, so the count is still iterations + 1."""
    run = logged_loop(tmp_path / "mid.mcap")
    period = run.scenario.controller.period
    run.simulator.AdvanceTo(3.5 * period)
    with run.logger:
        assert run.logger.write_final(run.context)
        assert not run.logger.write_final(run.context)
    record = read_run(tmp_path / "mid.mcap")
    assert run.iterations() == 4
    assert [sample["iteration"] for sample in record.metrics] == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(record.times, np.array([0, 1, 2, 3, 3.5]) * period)
    command = run.loop.controller.GetOutputPort("gripper_velocity_command")
    np.testing.assert_array_equal(
        record.commands[-1],
        command.Eval(run.loop.controller.GetMyContextFromRoot(run.context)),
    )


def test_read_run_round_trips_the_in_memory_history(finished_run):
    """read_run's times, points, targets, poses, commands and metrics equal the sinks' samples
    of the same ports at the same ticks (to 1e-12), and its shapes the plan's."""
    record = read_run(finished_run.path)
    times = finished_run.times()
    count = len(times)
    np.testing.assert_allclose(record.times, times, rtol=0, atol=1e-12)
    expected = {
        "points": finished_run.history("dlo_points").reshape(count, -1, 2),
        "targets": finished_run.history("target_points").reshape(count, -1, 2),
        "gripper_poses": finished_run.history("gripper_poses"),
        "commands": finished_run.history("gripper_velocity_command"),
    }
    for field, value in expected.items():
        np.testing.assert_allclose(getattr(record, field), value, rtol=0, atol=1e-12, err_msg=field)
    desired = finished_run.loop.desired_points
    np.testing.assert_allclose(record.desired, desired, rtol=0, atol=1e-12)
    planner_context = finished_run.loop.planner.GetMyContextFromRoot(finished_run.context)
    np.testing.assert_allclose(
        record.planned_shapes, finished_run.loop.planner.plan(planner_context).shapes, atol=1e-12
    )
    statuses = finished_run.history("plan_status")
    solver = finished_run.history("solver_status")
    assert record.metrics == [
        iteration_metrics(t, c, target, desired, status, solve)
        for t, c, target, status, solve in zip(
            times, expected["points"], expected["targets"], statuses, solver, strict=True
        )
    ]


def test_scenario_and_summary_round_trip(finished_run):
    """The scenario is both the attachment scenario.yaml (application/yaml) and the metadata
    scenario {"yaml": ...}, and the summary metadata reads back as the summary written."""
    scenario_yaml = yaml_dump_typed(finished_run.scenario)
    record = read_run(finished_run.path)
    assert record.scenario_yaml == scenario_yaml
    assert record.summary == RunSummary.from_dict({**finished_run.summary, "e_mean_m": 1.5})
    with open(finished_run.path, "rb") as stream:
        reader = make_reader(stream)
        (attachment,) = reader.iter_attachments()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert (attachment.name, attachment.media_type) == ("scenario.yaml", "application/yaml")
    assert attachment.data.decode() == scenario_yaml
    assert metadata["scenario"] == {"yaml": scenario_yaml}
    assert json.loads(metadata["summary"]["json"])["iterations"] == finished_run.iterations()
    assert metadata["dlo_drake"]["num_points"] == str(finished_run.scenario.dlo.num_points)


def test_truncated_copies_read_every_whole_chunk(finished_run, tmp_path):
    """A copy cut anywhere reads without error: exactly the samples of its whole chunks, equal
    to the full log's first samples; cut inside chunk i, the samples before it."""
    full = read_run(finished_run.path)
    with open(finished_run.path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda chunk: chunk.chunk_start_offset)
    (index,) = (index for index in summary.metadata_indexes if index.name == "summary")
    assert index.offset > chunks[-1].chunk_start_offset  # Written after the last sample.
    assert len(chunks) > 3
    data = finished_run.path.read_bytes()
    stamps = np.round(full.times * 1e9).astype(int)
    cuts = []
    for before, chunk in zip([None, *chunks[:-1]], chunks, strict=True):
        end = chunk.chunk_start_offset + chunk.chunk_length
        cuts.append((end, int(np.sum(stamps <= chunk.message_end_time))))
        in_earlier = 0 if before is None else int(np.sum(stamps <= before.message_end_time))
        cuts.append((end - 1, in_earlier))
    cuts += [(round(fraction * len(data)), None) for fraction in (0.0, 0.01, 0.5, 0.97)]
    last = -1
    for size, expected in sorted(cuts):
        cut = tmp_path / "cut.mcap"
        cut.write_bytes(data[: max(size, 8)])
        record = read_run(cut)
        count = len(record.times)
        if expected is not None:
            assert count == expected, size
        assert count >= last
        last = count
        assert (record.summary is not None) == (size >= index.offset + index.length)
        # The scenario is written before any sample: a cut with samples has it.
        assert record.scenario_yaml == (full.scenario_yaml if count else record.scenario_yaml)
        np.testing.assert_array_equal(record.times, full.times[:count])
        assert record.metrics == full.metrics[:count]
        if count:  # (A cut before the dlo_drake metadata does not know N.)
            np.testing.assert_array_equal(record.points, full.points[:count])
            np.testing.assert_array_equal(record.gripper_poses, full.gripper_poses[:count])
            np.testing.assert_array_equal(record.planned_shapes, full.planned_shapes)


def _child(path: str) -> None:
    """The SIGKILL test's child: log U1 flushing every sample, say when 11 samples are on disk,
    then keep simulating (the run holds still once done) until killed."""
    run = logged_loop(path, flush_interval_s=0.0)
    run.simulator.AdvanceTo(10 * run.scenario.controller.period)
    print("flushed", flush=True)
    t = 10.0
    while True:
        t += 1.0
        run.simulator.AdvanceTo(t * run.scenario.controller.period)
        time.sleep(0.01)


def test_a_killed_run_leaves_a_readable_log(tmp_path):
    """A logging process killed with SIGKILL leaves a log that read_run reads without error up
    to its last flushed sample, equal to the same run in this process."""
    path = tmp_path / "killed.mcap"
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        f"import test_mcap_log; test_mcap_log._child({str(path)!r})"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, cwd=ROOT, text=True
    )
    try:
        assert child.stdout.readline().strip() == "flushed"
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == -signal.SIGKILL
    copy = tmp_path / "copy.mcap"
    shutil.copy(path, copy)
    record = read_run(copy)
    assert len(record.times) >= 11
    reference = logged_loop(tmp_path / "reference.mcap")
    reference.simulator.AdvanceTo(record.times[-1])
    reference.logger.close()
    expected = read_run(tmp_path / "reference.mcap")
    np.testing.assert_array_equal(record.times, expected.times)
    np.testing.assert_array_equal(record.points, expected.points)
    for ours, theirs in zip(record.metrics, expected.metrics, strict=True):
        assert ours.pop("ocp_solve_time_s") >= 0  # Wall time: differs between runs.
        theirs.pop("ocp_solve_time_s")
        assert ours == theirs


def test_logger_is_a_closing_context_manager(tmp_path):
    """close() is idempotent, `with` closes the file (footer written), and writing after close
    raises."""
    with logged_loop(tmp_path / "ctx.mcap").logger as logger:
        pass
    logger.close()
    assert (tmp_path / "ctx.mcap").read_bytes().endswith(b"\x89MCAP0\r\n")
    with pytest.raises(ValueError, match="closed"):
        logger.write_summary({})


def test_an_empty_log_reads_as_empty_arrays(tmp_path):
    """A log closed before its first sample reads as zero samples of N points, with its
    scenario and no summary."""
    with RunLogWriter(tmp_path / "empty.mcap", num_points=7, scenario_yaml="a: 1\n"):
        pass
    record = read_run(tmp_path / "empty.mcap")
    assert record.points.shape == (0, 7, 2)
    assert record.gripper_poses.shape == (0, 6)
    assert record.planned_shapes.shape == (0, 7, 2)
    assert (record.scenario_yaml, record.summary, record.metrics) == ("a: 1\n", None, [])


def test_non_finite_numbers_are_json_null(tmp_path):
    """A NaN solve time is logged as null, so that every JSON message parses strictly."""
    shape = np.zeros((3, 2))
    shape[:, 0] = [0.0, 0.1, 0.2]
    with RunLogWriter(tmp_path / "nan.mcap", num_points=3, scenario_yaml="") as writer:
        writer.write_sample(
            0.0,
            points=shape,
            target=shape,
            desired=shape,
            planned_shapes=shape[np.newaxis],
            gripper_poses=np.zeros(6),
            command=np.full(6, np.inf),
            plan_status=np.array([1.0, 1.0, 0.0]),
            solver_status=np.array([np.nan, 0.0, 1.0, 0.0, 0.0]),
        )

    def strict(constant):
        raise ValueError(constant)

    with open(tmp_path / "nan.mcap", "rb") as stream:
        reader = make_reader(stream)
        for _, _, message in reader.iter_messages(topics=[METRICS_TOPIC, COMMAND_TOPIC]):
            json.loads(message.data, parse_constant=strict)
    record = read_run(tmp_path / "nan.mcap")
    assert record.metrics[0]["ocp_solve_time_s"] is None
    assert record.commands.shape == (1, 6)


# Run in a fresh interpreter in which pydrake cannot be imported: prints the log read back by the
# reader as JSON, after checking that pydrake is really out of reach.
_READ_WITHOUT_PYDRAKE = """
import importlib.abc, json, sys

class NoPydrake(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "pydrake" or name.startswith("pydrake."):
            raise ImportError(f"pydrake is blocked in this test: {name}")
        return None

sys.meta_path.insert(0, NoPydrake())
try:
    import dlo_drake.io.mcap_log  # Imports McapLogger, a Drake system: must fail here.
    raise SystemExit("the blocker let pydrake through")
except ImportError:
    pass
from dlo_drake.io.mcap_reader import read_run, schema_names

record = read_run(sys.argv[1])
assert not [name for name in sys.modules if name.startswith("pydrake")]
print(json.dumps({
    "times": record.times.tolist(),
    "points": record.points.tolist(),
    "commands": record.commands.tolist(),
    "planned_shapes": record.planned_shapes.tolist(),
    "metrics": record.metrics,
    "summary": record.summary.to_dict(),
    "scenario_yaml": record.scenario_yaml,
    "schemas": schema_names(sys.argv[1]),
}))
"""


def test_the_reader_needs_no_pydrake(finished_run):
    """In an interpreter where importing pydrake raises, dlo_drake.io.mcap_reader reads the log
    to the same samples, shapes, metrics, summary and schemas as read_run here."""
    result = subprocess.run(
        [sys.executable, "-c", _READ_WITHOUT_PYDRAKE, str(finished_run.path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    read = json.loads(result.stdout)
    record = read_run(finished_run.path)
    np.testing.assert_array_equal(read["times"], record.times)
    np.testing.assert_array_equal(read["points"], record.points)
    np.testing.assert_array_equal(read["commands"], record.commands)
    np.testing.assert_array_equal(read["planned_shapes"], record.planned_shapes)
    assert read["metrics"] == record.metrics
    assert read["summary"] == record.summary.to_dict()
    assert read["scenario_yaml"] == record.scenario_yaml
    assert read["schemas"] == schema_names(finished_run.path)
