"""The run log: one MCAP file per closed-loop run, for Foxglove and for reports and replays.

`McapLogger` is a Drake system that samples the loop at every control tick and writes, stamped
with simulation time (log_time = publish_time = sim time in ns, and the same in the messages'
own timestamps), one message per sample on each topic but ``/dlo/plan``:

- ``/dlo/scene``, ``foxglove.SceneUpdate`` (protobuf), in frame ``world`` (points at z = 0):
  entity ``dlo`` (a thick line strip through the current points and a small sphere at each),
  ``target`` (line) and ``grippers`` (one arrow per gripper: tail at the clamp point, pointing
  along the heading phi).
- ``/dlo/plan``, ``foxglove.SceneUpdate``: entities ``desired`` (line) and ``intermediary`` (one
  thin line per planned shape, the last being the desired one), written with the first sample
  and again only when the shapes change. They are on a topic of their own because Foxglove
  draws, after a seek, the last message of each topic: sent only on change within
  ``/dlo/scene`` they would vanish on seeking, and sent with every tick they would cost
  K N points of encoding and compression per sample.
  All entities have lifetime 0 (they stay until replaced by the entity of the same id).
- ``/dlo/grippers``, ``foxglove.FrameTransforms`` (protobuf): ``world`` -> ``gripper_1`` and
  ``world`` -> ``gripper_2``, translation (x, y, 0), rotation about z by phi.
- ``/dlo/metrics``, JSON (schema ``dlo_drake.IterationMetrics``, jsonschema):
  `dlo_drake.metrics.iteration_metrics` of the tick: {time_s, iteration, kappa, K, e_mean_m,
  e_std_m (both w.r.t. the desired shape), e_target_m (mean distance to the current target),
  ocp_solve_time_s, solver_success, failed_solves}.
- ``/dlo/command``, JSON (schema ``dlo_drake.GripperCommand``): {time_s,
  gripper_velocity_command (6, m/s and rad/s), gripper_poses (6, m and rad: phi as the plant
  holds it, unwrapped, where the transforms' quaternions only know it modulo 2 pi)}.

The file also holds the resolved scenario (attachment ``scenario.yaml``, media type
application/yaml, and metadata ``scenario`` {"yaml": text}), metadata ``dlo_drake``
{format, num_points, frame_id, period_s} and, when the run's code calls `write_summary` before
`close`, metadata ``summary`` {"json": the summary as JSON text} (MCAP metadata values are
strings).

Samples and iterations. A publish at tick t_k = k * period runs before the tick's updates (Drake
handles a step's publish events at its end, and the controller's and planner's periodic updates
at the start of the next step; the plant updates half a period later), so sample k holds exactly
what the controller solves with at t_k: the points and gripper poses, the target the planner
serves, the plan status [kappa, K, iterations] with iterations = the number of iterations
counted before t_k (k until the run is done), and the command and solver status of the previous
tick's solve (the command that moved the DLO to these points). "One metrics message per
iteration" means one per sample: sample k carries ``iteration`` k, the first (t = 0) carries 0.
`write_final` adds one last sample at the time the simulation stopped, unless that is the time of
the last tick sample (stopping at a tick, as the done monitor and the horizon do, leaves the
state that sample already holds). So a run that counted I iterations logs I + 1 samples and I + 1
metrics messages (iterations 0..I), also when it stopped mid-period (a plant failure half a
period after tick I - 1 is logged by `write_final` as the sample with iteration I).

Crash safety. Messages go into zstd-compressed chunks. The writer cuts and flushes a chunk (to
the OS, enough for a killed process; no fsync) only between samples: at the first sample, then
once ``chunk_bytes`` of messages are pending or ``flush_interval_s`` of wall time has passed. So
a file cut anywhere (a SIGKILLed process, a full disk, a copy of a growing log) holds every
sample up to its last complete chunk, whole, and `read_run` reads those without the footer or
summary section. Unflushed samples (at most ``chunk_bytes`` or ``flush_interval_s`` worth) are
lost; so is what the OS had not written when the machine loses power.

Library. The `mcap` package's `Writer` and reader, with Foxglove's generated protobuf classes
(`foxglove-schemas-protobuf`, on `protobuf`), rather than the foxglove-sdk. Both give what crash
safety needs (chunk size off, a `flush()` that cuts the chunk and flushes the file on our call).
The deciding points: the `mcap` package is pure Python and both writes and reads (the reader
is needed anyway, and reads a cut file record by record with CRC checks), where the SDK is a
19 MB native wheel that also carries servers we must not run and would still need `mcap` and
`protobuf` beside it; its faster writer saved only about 15-20 us of a ~150 us sample here
(four Python `add_message` calls and the chunk's message index cost ~35 us; the rest is the
same in both: port evaluation, the metrics, JSON, the scene's numbers). The schemas are
Foxglove's own descriptors (each schema record is its FileDescriptorSet). Per sample, the scene
and transforms are not rebuilt message by message: their serialized layout is fixed, so the
changing doubles are written into a template in place (see `_StampedElements`): ~10 us, where
setting the fields of reused protobuf messages took ~20 us and building them ~50 us.
"""

import contextlib
import dataclasses
import io
import json
import math
import signal
import struct
import sys
import threading
import time
import typing
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.descriptor_pb2 import FileDescriptorSet
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.io.run_record import RunRecord
from dlo_drake.io.run_summary import RunSummary
from dlo_drake.metrics import iteration_metrics

if typing.TYPE_CHECKING:
    from dlo_drake.perception.calibration import PlaneCalibration

__all__ = [
    "ANNOTATIONS_TOPIC",
    "CAMERA_TOPIC",
    "COMMAND_TOPIC",
    "GRIPPERS_TOPIC",
    "METRICS_TOPIC",
    "PLAN_TOPIC",
    "SCENE_TOPIC",
    "McapLogger",
    "RunLogWriter",
    "read_run",
    "schema_names",
]

SCENE_TOPIC = "/dlo/scene"
PLAN_TOPIC = "/dlo/plan"
CAMERA_TOPIC = "/camera/color"  # foxglove.CompressedImage (JPEG), when a camera feeds the loop
# foxglove.ImageAnnotations on the camera frames: the VFP's points and the true shape, px.
ANNOTATIONS_TOPIC = "/camera/annotations"
GRIPPERS_TOPIC = "/dlo/grippers"
METRICS_TOPIC = "/dlo/metrics"
COMMAND_TOPIC = "/dlo/command"
FORMAT = "dlo_drake.mcap_log/1"

_MAGIC = b"\x89MCAP0\r\n"
_SAMPLE_TOPICS = (SCENE_TOPIC, GRIPPERS_TOPIC, METRICS_TOPIC, COMMAND_TOPIC)
_NUMBER = {"type": "number"}
_METRICS_SCHEMA = {
    "title": "dlo_drake.IterationMetrics",
    "description": "The metrics of one control tick (SI units), see dlo_drake.metrics.",
    "type": "object",
    "properties": {
        "time_s": _NUMBER,
        "iteration": {"type": "integer"},
        "kappa": {"type": "integer"},
        "K": {"type": "integer"},
        "e_mean_m": _NUMBER,
        "e_std_m": _NUMBER,
        "e_target_m": _NUMBER,
        "ocp_solve_time_s": _NUMBER,
        "solver_success": {"type": "boolean"},
        "failed_solves": {"type": "integer"},
    },
}
_SIX = {"type": "array", "items": _NUMBER, "minItems": 6, "maxItems": 6}
_COMMAND_SCHEMA = {
    "title": "dlo_drake.GripperCommand",
    "description": "The gripper velocity command in force at a tick [vx1, vy1, wphi1, vx2, vy2, "
    "wphi2] (m/s, rad/s) and the gripper poses [x1, y1, phi1, x2, y2, phi2] (m, rad).",
    "type": "object",
    "properties": {
        "time_s": _NUMBER,
        "gripper_velocity_command": _SIX,
        "gripper_poses": _SIX,
    },
}

# Colours (r, g, b, a) and sizes of the scene; line thicknesses in screen pixels.
_DLO_COLOR = (0.10, 0.35, 0.90, 1.0)
_TARGET_COLOR = (1.00, 0.55, 0.00, 1.0)
_DESIRED_COLOR = (0.10, 0.70, 0.20, 1.0)
_INTERMEDIARY_COLOR = (0.55, 0.55, 0.60, 0.6)
_GRIPPER_COLORS = ((0.85, 0.10, 0.10, 1.0), (0.60, 0.10, 0.75, 1.0))
_POINT_DIAMETER = 0.012  # m
_ARROW = {"shaft_length": 0.04, "shaft_diameter": 0.006, "head_length": 0.015}


def _file_descriptor_set(file: FileDescriptor) -> bytes:
    """The FileDescriptorSet of `file` and its transitive imports, imports first (the schema
    data of a protobuf channel in MCAP)."""
    result = FileDescriptorSet()
    seen: set[str] = set()

    def add(descriptor: FileDescriptor) -> None:
        seen.add(descriptor.name)
        for dependency in descriptor.dependencies:
            if dependency.name not in seen:
                add(dependency)
        descriptor.CopyToProto(result.file.add())

    add(file)
    return result.SerializeToString()


def _set_color(color: Color, rgba: tuple[float, float, float, float]) -> None:
    color.r, color.g, color.b, color.a = rgba


def _set_time(stamp: Timestamp, time_ns: int) -> None:
    stamp.seconds, stamp.nanos = divmod(time_ns, 1_000_000_000)


def _line(entity, points: np.ndarray, thickness_px: float, rgba) -> None:
    line = entity.lines.add(type=LinePrimitive.LINE_STRIP, thickness=thickness_px)
    line.scale_invariant = True
    line.pose.orientation.w = 1.0
    _set_color(line.color, rgba)
    for x, y in points.tolist():
        line.points.add(x=x, y=y)


_JSON = json.JSONEncoder(separators=(",", ":"), allow_nan=False)


def _json_bytes(value: dict) -> bytes:
    """Compact JSON; NaN or infinity (not JSON) become null."""
    try:
        return _JSON.encode(value).encode()
    except ValueError:

        def finite(item):
            if isinstance(item, float) and not math.isfinite(item):
                return None
            if isinstance(item, list):
                return [finite(element) for element in item]
            return item

        return json.dumps({key: finite(item) for key, item in value.items()}).encode()


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _varint(value: int) -> bytes:
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _length_delimited_tag(number: int) -> bytes:
    return _varint(number << 3 | 2)


class _Sentinels:
    """Distinct placeholder doubles, in the order they are handed out."""

    def __init__(self):
        self.values: list[float] = []

    def __call__(self) -> float:
        self.values.append(1.0e6 + 0.5 * len(self.values))
        return self.values[-1]


class _StampedElements:
    """Serializes the repeated field `field` of a message whose elements (scene entities, frame
    transforms) keep their layout from tick to tick: only some doubles and the timestamp change.

    The elements are built once with the protobuf API, each changing double set to a distinct
    sentinel, and serialized without their timestamp. Each tick the sentinels' 8 bytes are
    overwritten with the values (doubles are fixed-width: no length changes), and each element
    gets the tick's ``timestamp`` field appended (fields may come in any order) and its length
    prefix. The result parses as the message built field by field, at a few microseconds.
    """

    def __init__(self, field, elements: list, sentinels: list[float]):
        self._tag = _length_delimited_tag(field.number)
        self._stamp_tag = _length_delimited_tag(
            field.message_type.fields_by_name["timestamp"].number
        )
        bodies = [element.SerializeToString() for element in elements]
        blob = b"".join(bodies)
        offsets = []
        for sentinel in sentinels:
            pattern = struct.pack("<d", sentinel)
            if blob.count(pattern) != 1:
                raise AssertionError(f"sentinel {sentinel} is not unique in the template")
            offsets.append(blob.index(pattern))
        self._blob = np.frombuffer(blob, dtype=np.uint8).copy()
        self._index = (np.asarray(offsets)[:, np.newaxis] + np.arange(8)).reshape(-1)
        ends = np.cumsum([len(body) for body in bodies]).tolist()
        self._bounds = list(zip([0] + ends[:-1], ends, strict=True))
        self._prefixes: dict[int, list[bytes]] = {}

    def encode(self, stamp: bytes, values: np.ndarray) -> bytes:
        """The message's bytes with `values` (in sentinel order) and the serialized Timestamp
        `stamp`."""
        blob = self._blob.copy()
        blob[self._index] = np.asarray(values, dtype="<f8").view(np.uint8)
        view = memoryview(blob)
        field = self._stamp_tag + _varint(len(stamp)) + stamp
        prefixes = self._prefixes.get(len(field))
        if prefixes is None:
            prefixes = [
                self._tag + _varint(end - start + len(field)) for start, end in self._bounds
            ]
            self._prefixes[len(field)] = prefixes
        parts = []
        for prefix, (start, end) in zip(prefixes, self._bounds, strict=True):
            parts += (prefix, view[start:end], field)
        return b"".join(parts)


def _timestamp(time_ns: int) -> bytes:
    """The serialized google.protobuf.Timestamp of `time_ns`."""
    seconds, nanos = divmod(time_ns, 1_000_000_000)
    return Timestamp(seconds=seconds, nanos=nanos).SerializeToString()


class _SceneEncoder:
    """Serializes the ``/dlo/scene``, ``/dlo/plan`` and ``/dlo/grippers`` messages."""

    def __init__(self, num_points: int, frame_id: str):
        self._frame_id = frame_id
        self._plan_key: tuple | None = None
        sentinel = _Sentinels()
        placeholder = np.array([[sentinel(), sentinel()] for _ in range(num_points)])
        dlo = SceneEntity(id="dlo", frame_id=frame_id)
        _line(dlo, placeholder, 4.0, _DLO_COLOR)
        for _ in range(num_points):
            sphere = dlo.spheres.add()
            sphere.pose.position.x = sentinel()
            sphere.pose.position.y = sentinel()
            sphere.pose.orientation.w = 1.0
            sphere.size.x = sphere.size.y = sphere.size.z = _POINT_DIAMETER
            _set_color(sphere.color, _DLO_COLOR)
        target = SceneEntity(id="target", frame_id=frame_id)
        _line(
            target,
            np.array([[sentinel(), sentinel()] for _ in range(num_points)]),
            2.0,
            _TARGET_COLOR,
        )
        grippers = SceneEntity(id="grippers", frame_id=frame_id)
        for rgba in _GRIPPER_COLORS:
            arrow = grippers.arrows.add(head_diameter=2 * _ARROW["shaft_diameter"], **_ARROW)
            arrow.pose.position.x = sentinel()
            arrow.pose.position.y = sentinel()
            arrow.pose.orientation.z = sentinel()
            arrow.pose.orientation.w = sentinel()
            _set_color(arrow.color, rgba)
        self._scene = _StampedElements(
            SceneUpdate.DESCRIPTOR.fields_by_name["entities"],
            [dlo, target, grippers],
            sentinel.values,
        )
        sentinel = _Sentinels()
        transforms = []
        for index in (1, 2):
            transform = FrameTransform(parent_frame_id=frame_id, child_frame_id=f"gripper_{index}")
            transform.translation.x = sentinel()
            transform.translation.y = sentinel()
            transform.rotation.z = sentinel()
            transform.rotation.w = sentinel()
            transforms.append(transform)
        self._transforms = _StampedElements(
            FrameTransforms.DESCRIPTOR.fields_by_name["transforms"], transforms, sentinel.values
        )

    def plan(self, time_ns: int, desired: np.ndarray, planned: np.ndarray) -> bytes | None:
        """The ``/dlo/plan`` SceneUpdate (``desired`` and ``intermediary``), or None when the
        shapes are those of the last one."""
        key = (desired.shape, desired.tobytes(), planned.shape, planned.tobytes())
        if key == self._plan_key:
            return None
        self._plan_key = key
        plan = SceneUpdate()
        entity = plan.entities.add(id="desired", frame_id=self._frame_id)
        _set_time(entity.timestamp, time_ns)
        _line(entity, desired, 2.0, _DESIRED_COLOR)
        entity = plan.entities.add(id="intermediary", frame_id=self._frame_id)
        _set_time(entity.timestamp, time_ns)
        for shape in planned:
            _line(entity, shape, 1.0, _INTERMEDIARY_COLOR)
        return plan.SerializeToString()

    def scene_and_transforms(
        self, time_ns: int, points: np.ndarray, target: np.ndarray, poses: np.ndarray
    ) -> tuple[bytes, bytes]:
        """The ``/dlo/scene`` SceneUpdate and ``/dlo/grippers`` FrameTransforms of one tick:
        points and target (N, 2) in m, poses (6,) in m and rad."""
        x1, y1, phi1, x2, y2, phi2 = poses.tolist()
        grippers = [x1, y1, math.sin(0.5 * phi1), math.cos(0.5 * phi1)]
        grippers += [x2, y2, math.sin(0.5 * phi2), math.cos(0.5 * phi2)]
        flat = points.reshape(-1)
        stamp = _timestamp(time_ns)
        scene = self._scene.encode(
            stamp, np.concatenate((flat, flat, target.reshape(-1), grippers))
        )
        return scene, self._transforms.encode(stamp, grippers)


@contextlib.contextmanager
def _signals_deferred():
    """Block SIGINT and SIGTERM for the block (on the main thread), delivering them after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    deferred = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, deferred)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class RunLogWriter:
    """Writes a run log (see the module docstring); the file is written as it goes.

    Usable as a context manager (closes on exit). `McapLogger` drives it from a Diagram; it can
    also be fed directly (hardware runs, tests).

    Args:
        path: the .mcap file to create (overwritten).
        num_points: N.
        scenario_yaml: the resolved scenario, as YAML text.
        frame_id: the frame of the points and the parent of the gripper frames.
        period: the control period in s, recorded in the ``dlo_drake`` metadata (0 if unknown).
        chunk_bytes: cut a chunk once this many bytes of messages are pending.
        flush_interval_s: cut a chunk once this much wall time has passed since the last cut.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        num_points: int,
        scenario_yaml: str,
        frame_id: str = "world",
        period: float = 0.0,
        chunk_bytes: int = 256 * 1024,
        flush_interval_s: float = 1.0,
    ):
        self._path = Path(path)
        self._num_points = num_points
        self._chunk_bytes = chunk_bytes
        self._flush_interval_s = flush_interval_s
        self._encoder = _SceneEncoder(num_points, frame_id)
        self._stream = open(self._path, "wb")  # Closed by close().
        self._closed = False
        # Chunks are cut by flush() only, between samples: the size limit never triggers.
        self._writer = Writer(
            self._stream, chunk_size=sys.maxsize, compression=CompressionType.ZSTD
        )
        self._writer.start()
        self._channels = {}
        protobuf_schemas = {}
        for topic, message in (
            (SCENE_TOPIC, SceneUpdate),
            (PLAN_TOPIC, SceneUpdate),
            (GRIPPERS_TOPIC, FrameTransforms),
        ):
            descriptor = message.DESCRIPTOR
            if descriptor.full_name not in protobuf_schemas:
                protobuf_schemas[descriptor.full_name] = self._writer.register_schema(
                    descriptor.full_name, "protobuf", _file_descriptor_set(descriptor.file)
                )
            schema = protobuf_schemas[descriptor.full_name]
            self._channels[topic] = self._writer.register_channel(topic, "protobuf", schema)
        for topic, schema_json in (
            (METRICS_TOPIC, _METRICS_SCHEMA),
            (COMMAND_TOPIC, _COMMAND_SCHEMA),
        ):
            schema = self._writer.register_schema(
                schema_json["title"], "jsonschema", json.dumps(schema_json).encode()
            )
            self._channels[topic] = self._writer.register_channel(topic, "json", schema)
        self._writer.add_attachment(
            create_time=time.time_ns(),
            log_time=0,
            name="scenario.yaml",
            media_type="application/yaml",
            data=scenario_yaml.encode(),
        )
        self._writer.add_metadata("scenario", {"yaml": scenario_yaml})
        self._writer.add_metadata(
            "dlo_drake",
            {
                "format": FORMAT,
                "num_points": str(num_points),
                "frame_id": frame_id,
                "period_s": repr(float(period)),
            },
        )
        self._writer.flush()
        self._pending_bytes = 0
        self._last_flush = -math.inf  # The first sample is flushed at once.
        self._last_time_ns: int | None = None
        self._sequence = 0

    @property
    def path(self) -> Path:
        """The log file."""
        return self._path

    @property
    def closed(self) -> bool:
        """Whether `close` has run."""
        return self._closed

    @property
    def last_time_ns(self) -> int | None:
        """The stamp of the last sample written, ns (None before the first)."""
        return self._last_time_ns

    def write_sample(
        self,
        time_s: float,
        *,
        points: np.ndarray,
        target: np.ndarray,
        desired: np.ndarray,
        planned_shapes: np.ndarray,
        gripper_poses: np.ndarray,
        command: np.ndarray,
        plan_status: np.ndarray,
        solver_status: np.ndarray,
    ) -> None:
        """Write one sample on every topic, stamped `time_s` (s).

        Args:
            points, target, desired: the shapes, (N, 2) or flat (2N,), m.
            planned_shapes: (K, N, 2), m.
            gripper_poses: (6,) [x1, y1, phi1, x2, y2, phi2], m and rad.
            command: (6,) the gripper velocity command, m/s and rad/s.
            plan_status: [kappa (1-based), K, iterations].
            solver_status: [last solve time s, success 1/0, failed solves, held ticks].
        """
        if self._closed:
            raise ValueError(f"{self._path}: the run log is closed")
        time_ns = round(time_s * 1e9)
        points = np.reshape(points, (-1, 2))
        target = np.reshape(target, (-1, 2))
        desired = np.reshape(desired, (-1, 2))
        poses = np.asarray(gripper_poses, dtype=float).reshape(6)
        plan = self._encoder.plan(time_ns, desired, np.asarray(planned_shapes, dtype=float))
        scene, transforms = self._encoder.scene_and_transforms(time_ns, points, target, poses)
        metrics = iteration_metrics(time_s, points, target, desired, plan_status, solver_status)
        command_message = {
            "time_s": float(time_s),
            "gripper_velocity_command": np.asarray(command, dtype=float).tolist(),
            "gripper_poses": poses.tolist(),
        }
        messages = (
            (SCENE_TOPIC, scene),
            (GRIPPERS_TOPIC, transforms),
            (COMMAND_TOPIC, _json_bytes(command_message)),
            (METRICS_TOPIC, _json_bytes(metrics)),
        )
        # A sample is written whole or not at all: a Ctrl-C or SIGTERM (which the CLI turns
        # into KeyboardInterrupt) waits until its messages are in.
        with _signals_deferred():
            if plan is not None:
                self._add(PLAN_TOPIC, time_ns, plan)
            for topic, data in messages:
                self._add(topic, time_ns, data)
            self._last_time_ns = time_ns
        self._sequence += 1
        if (
            self._pending_bytes >= self._chunk_bytes
            or time.perf_counter() - self._last_flush >= self._flush_interval_s
        ):
            self.flush()

    def write_image(self, time_s: float, image_bgr: np.ndarray, frame_id: str = "camera") -> None:
        """Write a camera frame (H x W x 3 BGR, uint8) on ``/camera/color`` as a JPEG
        foxglove.CompressedImage stamped `time_s` (s)."""
        import cv2

        self._register_once(CAMERA_TOPIC, CompressedImage.DESCRIPTOR)
        time_ns = round(time_s * 1e9)
        message = CompressedImage(frame_id=frame_id, format="jpeg")
        message.timestamp.FromNanoseconds(time_ns)
        message.data = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
        with _signals_deferred():
            self._add(CAMERA_TOPIC, time_ns, message.SerializeToString())

    def write_image_annotations(
        self,
        time_s: float,
        estimate_px: np.ndarray,
        true_px: np.ndarray | None = None,
        shape_valid: bool = True,
    ) -> None:
        """Write the VFP's points (N x 2, px, (u, v)) over the camera frame on
        ``/camera/annotations`` as foxglove.ImageAnnotations stamped `time_s` (s): the points
        and their polyline in orange (grey when the frame gave no shape and the loop holds the
        last one), and the true shape, when known, as a green polyline."""
        self._register_once(ANNOTATIONS_TOPIC, ImageAnnotations.DESCRIPTOR)
        time_ns = round(time_s * 1e9)
        message = ImageAnnotations()
        colour = (1.0, 0.55, 0.0, 1.0) if shape_valid else (0.6, 0.6, 0.6, 1.0)
        layers = [(estimate_px, PointsAnnotation.LINE_STRIP, colour, 1.5)]
        layers.append((estimate_px, PointsAnnotation.POINTS, colour, 7.0))
        if true_px is not None:
            layers.insert(0, (true_px, PointsAnnotation.LINE_STRIP, (0.1, 0.8, 0.2, 1.0), 1.5))
        for points, kind, rgba, thickness in layers:
            annotation = message.points.add(type=kind, thickness=thickness)
            _set_time(annotation.timestamp, time_ns)
            _set_color(annotation.outline_color, rgba)
            _set_color(annotation.fill_color, rgba)
            for u, v in np.asarray(points, dtype=float).reshape(-1, 2):
                annotation.points.add(x=u, y=v)
        with _signals_deferred():
            self._add(ANNOTATIONS_TOPIC, time_ns, message.SerializeToString())

    def _register_once(self, topic: str, descriptor) -> None:
        """A protobuf channel for `topic`, registered with its schema on first use."""
        if topic not in self._channels:
            schema = self._writer.register_schema(
                descriptor.full_name, "protobuf", _file_descriptor_set(descriptor.file)
            )
            self._channels[topic] = self._writer.register_channel(topic, "protobuf", schema)

    def _add(self, topic: str, time_ns: int, data: bytes) -> None:
        self._writer.add_message(
            self._channels[topic], time_ns, data, time_ns, sequence=self._sequence
        )
        self._pending_bytes += len(data)

    def flush(self) -> None:
        """Cut the open chunk and hand everything written so far to the OS."""
        if self._closed:
            return
        with _signals_deferred():  # A chunk is written whole or not at all.
            self._writer.flush()
        self._pending_bytes = 0
        self._last_flush = time.perf_counter()

    def write_summary(self, summary: Mapping) -> None:
        """Add the run's summary as metadata ``summary`` {"json": JSON text} (and flush)."""
        if self._closed:
            raise ValueError(f"{self._path}: the run log is closed")
        text = json.dumps(dict(summary), default=_json_default)
        self.flush()  # The samples before the summary, so a cut file without it has them all.
        with _signals_deferred():
            self._writer.add_metadata("summary", {"json": text})
        self.flush()

    def close(self) -> None:
        """Write the summary section and footer and close the file; idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            with _signals_deferred():
                self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


class McapLogger(LeafSystem):
    """Logs the closed loop to an MCAP file, one sample per control tick (see the module
    docstring for the topics and the sampling rule).

    .. pydrake_system::

        name: McapLogger
        input_ports:
        - dlo_points
        - target_points
        - desired_points
        - gripper_poses
        - gripper_velocity_command
        - plan_status
        - solver_status
        - planned_shapes

    Ports: ``dlo_points``, ``target_points``, ``desired_points`` [x1, y1, ...] in m (2N);
    ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m and rad; ``gripper_velocity_command``
    (6) in m/s and rad/s; ``plan_status`` [kappa (1-based), K, total iterations];
    ``solver_status`` [last solve time s, success 1/0, failed solves, held ticks];
    ``planned_shapes`` (abstract) the (K, N, 2) np.ndarray of planned shapes in m.

    A periodic publish every ``period`` s from t = 0 writes a sample; `write_final` writes the
    state the simulation stopped in; `write_summary` then `close` finish the file (or use the
    logger as a context manager). The file is created by the constructor: one logger, one run.

    Args:
        path: the .mcap file to create (overwritten).
        num_points: N.
        period: the control period in s (the sampling period).
        scenario_yaml: the resolved scenario, as YAML text.
        frame_id: the frame of the points and the parent of the gripper frames.
        chunk_bytes, flush_interval_s: the chunk cutting policy, see RunLogWriter.
        camera: the calibration of the camera that feeds the loop: also log its input
            ``color_image`` (ImageRgba8U) on ``/camera/color`` each sample, and annotate it with
            ``dlo_points`` (the VFP's estimate; grey when input ``shape_valid`` is 0) and input
            ``true_dlo_points`` (2N, m) projected into the image.
    """

    VECTOR_INPUTS = (
        "dlo_points",
        "target_points",
        "desired_points",
        "gripper_poses",
        "gripper_velocity_command",
        "plan_status",
        "solver_status",
    )

    def __init__(
        self,
        path: str | Path,
        *,
        num_points: int,
        period: float,
        scenario_yaml: str,
        frame_id: str = "world",
        chunk_bytes: int = 256 * 1024,
        flush_interval_s: float = 1.0,
        camera: "PlaneCalibration | None" = None,
    ):
        super().__init__()
        sizes = (2 * num_points,) * 3 + (6, 6, 3, 4)
        self._vector_ports = [
            self.DeclareVectorInputPort(name, size)
            for name, size in zip(self.VECTOR_INPUTS, sizes, strict=True)
        ]
        self._shapes_port = self.DeclareAbstractInputPort(
            "planned_shapes", AbstractValue.Make(np.zeros((1, num_points, 2)))
        )
        self._camera = camera
        if camera is not None:
            self._image_port = self.DeclareAbstractInputPort(
                "color_image", AbstractValue.Make(ImageRgba8U())
            )
            self._true_points_port = self.DeclareVectorInputPort("true_dlo_points", 2 * num_points)
            self._shape_valid_port = self.DeclareVectorInputPort("shape_valid", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self._log = RunLogWriter(
            path,
            num_points=num_points,
            scenario_yaml=scenario_yaml,
            frame_id=frame_id,
            period=period,
            chunk_bytes=chunk_bytes,
            flush_interval_s=flush_interval_s,
        )

    @property
    def path(self) -> Path:
        """The log file."""
        return self._log.path

    def write_final(self, context) -> bool:
        """Log the state in `context` (the logger's or its root's) stamped with its time, unless
        that time is the last sample's. Returns whether a sample was written."""
        my_context = self._my_context(context)
        if self._log.last_time_ns == round(my_context.get_time() * 1e9):
            return False
        self._publish(my_context)
        return True

    def write_summary(self, summary: Mapping) -> None:
        """Add the run summary as metadata ``summary`` {"json": JSON text}; call before close."""
        self._log.write_summary(summary)

    def flush(self) -> None:
        """Cut the open chunk and hand it to the OS."""
        self._log.flush()

    def close(self) -> None:
        """Finish and close the file; idempotent."""
        self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def _my_context(self, context):
        try:
            self.ValidateContext(context)
            return context
        except RuntimeError:
            return self.GetMyContextFromRoot(context)

    def _publish(self, context):
        points, target, desired, poses, command, plan_status, solver_status = (
            port.Eval(context) for port in self._vector_ports
        )
        self._log.write_sample(
            context.get_time(),
            points=points,
            target=target,
            desired=desired,
            planned_shapes=self._shapes_port.Eval(context),
            gripper_poses=poses,
            command=command,
            plan_status=plan_status,
            solver_status=solver_status,
        )
        if self._camera is not None:
            image = self._image_port.Eval(context)
            if image.width() > 0 and image.height() > 0:  # An empty image: no frame arrived.
                bgr = np.ascontiguousarray(image.data[:, :, 2::-1])
                self._log.write_image(context.get_time(), bgr)
            to_pixels = self._camera.to_pixels
            self._log.write_image_annotations(
                context.get_time(),
                to_pixels(points.reshape(-1, 2)),
                to_pixels(self._true_points_port.Eval(context).reshape(-1, 2)),
                shape_valid=self._shape_valid_port.Eval(context)[0] > 0.5,
            )


@dataclasses.dataclass
class _Records:
    """The records read from a log, in file order."""

    schemas: dict[int, Schema] = dataclasses.field(default_factory=dict)
    channels: dict[int, Channel] = dataclasses.field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)
    attachments: dict[str, Attachment] = dataclasses.field(default_factory=dict)
    complete: bool = False  # Whether the file ends with its footer.


def _complete_length(stream: typing.BinaryIO) -> tuple[int, bool]:
    """The length of the longest prefix of the file made of whole records, and whether the
    file is complete (ends with the footer and the closing magic). Reads only record headers."""
    magic = stream.read(len(_MAGIC))
    if magic != _MAGIC:
        raise InvalidMagic(magic)
    size = stream.seek(0, io.SEEK_END)
    position = len(_MAGIC)
    while position + 9 <= size:
        stream.seek(position)
        opcode, length = struct.unpack("<BQ", stream.read(9))
        end = position + 9 + length
        if end > size:
            break
        position = end
        if opcode == Opcode.FOOTER:
            stream.seek(position)
            return position, stream.read() == _MAGIC
    return position, False


class _Prefix(io.RawIOBase):
    """The first `length` bytes of a binary stream, as a stream."""

    def __init__(self, stream: typing.BinaryIO, length: int):
        self._stream, self._left = stream, length

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        data = self._stream.read(min(len(buffer), self._left))
        buffer[: len(data)] = data
        self._left -= len(data)
        return len(data)


def _read_records(
    path: str | Path, on_message: typing.Callable[[str, Message], None] | None = None
) -> _Records:
    """Every record of the log but the messages, which go to `on_message(topic, message)` in
    file order as they are read (none is kept: a long log is read in constant memory); of a
    truncated log, the records up to its last whole record (whole chunks, CRC-checked)."""
    with open(path, "rb") as stream:
        length, complete = _complete_length(stream)
        stream.seek(0)
        records = _Records(complete=complete)
        source = stream if complete else io.BufferedReader(_Prefix(stream, length))
        reader = StreamReader(source, validate_crcs=True)
        topics: dict[int, str] = {}
        try:
            for record in reader.records:
                if isinstance(record, Message):
                    if on_message is not None:
                        on_message(topics.get(record.channel_id, ""), record)
                elif isinstance(record, Schema):
                    records.schemas[record.id] = record
                elif isinstance(record, Channel):
                    records.channels[record.id] = record
                    topics[record.id] = record.topic
                elif isinstance(record, Metadata):
                    records.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    records.attachments[record.name] = record
        except EndOfFile:
            if complete:
                raise
    return records


@dataclasses.dataclass(frozen=True)
class AnnotatedFrame:
    """A logged camera frame and the annotations stamped with it."""

    time_s: float
    image_bgr: np.ndarray  # H x W x 3, uint8.
    # (kind, rgba, (M, 2) points in px): kind is foxglove's PointsAnnotation type name.
    annotations: list[tuple[str, tuple[float, float, float, float], np.ndarray]]


def last_camera_frame(path: str | Path) -> AnnotatedFrame | None:
    """The last frame on ``/camera/color`` with its ``/camera/annotations`` (None if the log
    has no camera frames)."""
    import cv2

    frames, annotations = {}, {}  # The last frame and the annotations of the last frames.

    def keep(topic: str, message: Message) -> None:
        if topic == CAMERA_TOPIC:
            frames.clear()
            frames[message.log_time] = message.data
        elif topic == ANNOTATIONS_TOPIC:
            annotations[message.log_time] = message.data
            for stamp in [s for s in annotations if s < message.log_time]:
                del annotations[stamp]

    _read_records(path, keep)
    if not frames:
        return None
    stamp = max(frames)
    image = cv2.imdecode(
        np.frombuffer(CompressedImage.FromString(frames[stamp]).data, np.uint8), cv2.IMREAD_COLOR
    )
    layers = []
    if stamp in annotations:
        for item in ImageAnnotations.FromString(annotations[stamp]).points:
            colour = item.outline_color
            layers.append(
                (
                    PointsAnnotation.Type.Name(item.type),
                    (colour.r, colour.g, colour.b, colour.a),
                    np.array([[point.x, point.y] for point in item.points]),
                )
            )
    return AnnotatedFrame(stamp * 1e-9, image, layers)


def schema_names(path: str | Path) -> dict[str, str]:
    """{topic: schema name} of a log's channels (e.g. "/dlo/scene": "foxglove.SceneUpdate")."""
    records = _read_records(path)
    return {
        channel.topic: records.schemas[channel.schema_id].name if channel.schema_id else ""
        for channel in records.channels.values()
    }


def _line_points(line) -> np.ndarray:
    return np.array([(point.x, point.y) for point in line.points], dtype=float).reshape(-1, 2)


def _decode_sample(sample: dict[str, bytes]) -> tuple:
    """(points, target, gripper poses, command, metrics) of one sample's messages by topic."""
    scene = SceneUpdate.FromString(sample[SCENE_TOPIC])
    entities = {entity.id: entity for entity in scene.entities}
    command = json.loads(sample[COMMAND_TOPIC])
    return (
        _line_points(entities["dlo"].lines[0]),
        _line_points(entities["target"].lines[0]),
        command["gripper_poses"],
        command["gripper_velocity_command"],
        json.loads(sample[METRICS_TOPIC]),
    )


def read_run(path: str | Path) -> RunRecord:
    """Read a run log back into arrays.

    A log cut short (a killed process, a copy of a growing file) is read up to its last whole
    chunk. Samples are the ticks with a message on every topic (a publish interrupted part way
    is dropped). ``times`` and the metrics are the JSON's exact numbers; points, targets and
    shapes the scene's doubles; poses and commands the command topic's numbers.
    """
    pending: dict[int, dict[str, bytes]] = {}  # Stamps whose sample is not whole yet.
    samples: dict[int, tuple] = {}  # Stamp -> (points, target, poses, command, metrics).
    last_plan = []

    def take(topic: str, message: Message) -> None:
        if topic == PLAN_TOPIC:
            last_plan[:] = [message.data]
        elif topic in _SAMPLE_TOPICS:
            sample = pending.setdefault(message.log_time, {})
            sample[topic] = message.data  # The last one at a time wins.
            if len(sample) == len(_SAMPLE_TOPICS):
                samples[message.log_time] = _decode_sample(pending.pop(message.log_time))

    records = _read_records(path, take)
    stamps = sorted(samples)
    info = records.metadata.get("dlo_drake", {})
    num_points = int(info.get("num_points", 0))
    points, targets, poses, commands, metrics = (
        [samples[stamp][k] for stamp in stamps] for k in range(5)
    )
    if last_plan:
        scene = SceneUpdate.FromString(last_plan[0])
        entities = {entity.id: entity for entity in scene.entities}
        desired = _line_points(entities["desired"].lines[0])
        planned = np.array([_line_points(line) for line in entities["intermediary"].lines])
        planned = planned.reshape(-1, num_points or desired.shape[0], 2)
    else:
        desired = np.zeros((0, 2))
        planned = np.zeros((0, num_points, 2))

    if "scenario" in records.metadata:
        scenario_yaml = records.metadata["scenario"]["yaml"]
    elif "scenario.yaml" in records.attachments:
        scenario_yaml = records.attachments["scenario.yaml"].data.decode()
    else:
        scenario_yaml = ""
    summary = records.metadata.get("summary")
    return RunRecord(
        times=np.array([sample["time_s"] for sample in metrics], dtype=float),
        points=np.array(points, dtype=float).reshape(len(stamps), num_points, 2),
        targets=np.array(targets, dtype=float).reshape(len(stamps), num_points, 2),
        desired=desired,
        planned_shapes=planned,
        gripper_poses=np.array(poses, dtype=float).reshape(len(stamps), 6),
        commands=np.array(commands, dtype=float).reshape(len(stamps), 6),
        metrics=metrics,
        scenario_yaml=scenario_yaml,
        summary=(
            RunSummary.from_dict(json.loads(summary["json"]), f"{path}: summary")
            if summary is not None
            else None
        ),
    )
