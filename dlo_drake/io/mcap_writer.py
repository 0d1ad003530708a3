"""Writes a run log: one MCAP file per closed-loop run (format in `dlo_drake.io.mcap_schemas`).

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
native wheel that also carries servers we must not run and would still need `mcap` and
`protobuf` beside it, for a small saving per sample (most of a sample's cost is the same in
both: port evaluation, the metrics, JSON, the scene's numbers). The schemas are Foxglove's own
descriptors (each schema record is its FileDescriptorSet).

No pydrake here: `RunLogWriter` can be fed by any process (hardware runs, tests).
"""

import contextlib
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.writer import CompressionType, Writer

from dlo_drake.io.arm_scene import LinkGeometry, LinkTransformsEncoder, links_scene
from dlo_drake.io.mcap_encoder import SceneEncoder, set_color, set_time
from dlo_drake.io.mcap_schemas import (
    ANNOTATIONS_TOPIC,
    ARM_JOINT_FIELDS,
    ARM_JOINTS_SCHEMA,
    ARM_SCENE_TOPIC,
    ARM_TRANSFORMS_TOPIC,
    CAMERA_TOPIC,
    COMMAND_SCHEMA,
    COMMAND_TOPIC,
    FORMAT,
    GRIPPERS_TOPIC,
    LCM_LINKS_SCHEMA,
    LCM_LINKS_TOPIC,
    METRICS_SCHEMA,
    METRICS_TOPIC,
    PLAN_TOPIC,
    SAFETY_EVENT_SCHEMA,
    SAFETY_EVENTS_TOPIC,
    SCENE_TOPIC,
    AnnotatedFrame,
    arm_joints_topic,
    file_descriptor_set,
)
from dlo_drake.metrics import iteration_metrics

__all__ = ["RunLogWriter"]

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
    """Writes a run log (the format of `dlo_drake.io.mcap_schemas`) as it goes.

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
        self._encoder = SceneEncoder(num_points, frame_id)
        self._stream = open(self._path, "wb")  # Closed by close().
        self._closed = False
        # Chunks are cut by flush() only, between samples: the size limit never triggers.
        self._writer = Writer(
            self._stream, chunk_size=sys.maxsize, compression=CompressionType.ZSTD
        )
        self._writer.start()
        self._channels = {}
        self._last_image: tuple[float, np.ndarray] | None = None  # (time s, H x W x 3 BGR)
        self._last_annotations: tuple[float, list] | None = None  # (time s, layers)
        protobuf_schemas = {}
        for topic, message in (
            (SCENE_TOPIC, SceneUpdate),
            (PLAN_TOPIC, SceneUpdate),
            (GRIPPERS_TOPIC, FrameTransforms),
        ):
            descriptor = message.DESCRIPTOR
            if descriptor.full_name not in protobuf_schemas:
                protobuf_schemas[descriptor.full_name] = self._writer.register_schema(
                    descriptor.full_name, "protobuf", file_descriptor_set(descriptor.file)
                )
            schema = protobuf_schemas[descriptor.full_name]
            self._channels[topic] = self._writer.register_channel(topic, "protobuf", schema)
        for topic, schema_json in (
            (METRICS_TOPIC, METRICS_SCHEMA),
            (COMMAND_TOPIC, COMMAND_SCHEMA),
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
            solver_status: a `SolverStatus` [last solve time s, success 1/0, failed solves,
                held ticks, shape age s].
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
        self._flush_if_due()

    def _flush_if_due(self) -> None:
        if (
            self._pending_bytes >= self._chunk_bytes
            or time.perf_counter() - self._last_flush >= self._flush_interval_s
        ):
            self.flush()

    def write_arm_scene(
        self, time_s: float, links: list[LinkGeometry], arms: Mapping[str, Mapping]
    ) -> None:
        """Write the arms' links' geometry on ``/arms/scene`` (once, before the first arm
        sample) and metadata ``arms`` {name: {topic, rate_hz, limits}}.

        Args:
            time_s: the stamp, s.
            links: every link's frame id and shapes.
            arms: {arm name: {"rate_hz": ..., "position_lower", "position_upper" (7, rad),
                "velocity_limit" (7, rad/s)}}; the topics are added here.
        """
        self._register_once(ARM_SCENE_TOPIC, SceneUpdate.DESCRIPTOR)
        self._register_once(ARM_TRANSFORMS_TOPIC, FrameTransforms.DESCRIPTOR)
        self._register_json_once(SAFETY_EVENTS_TOPIC, SAFETY_EVENT_SCHEMA)  # Even if none come.
        time_ns = round(time_s * 1e9)
        with _signals_deferred():
            self._add(ARM_SCENE_TOPIC, time_ns, links_scene(time_ns, links))
        self.write_json_metadata(
            "arms", {name: {"topic": arm_joints_topic(name), **info} for name, info in arms.items()}
        )

    def write_arm_sample(
        self,
        time_s: float,
        joints: Mapping[str, np.ndarray],
        links: LinkTransformsEncoder | None = None,
        link_poses: np.ndarray | None = None,
    ) -> None:
        """Write one sample of the arms: each arm's joints on ``/arms/<side>/joints`` and the
        links' poses on ``/arms/transforms``, stamped `time_s` (s).

        Args:
            joints: {arm name: (5, 7) rows in the order of ARM_JOINT_FIELDS (rad, rad/s, N m)}.
            links: the encoder of the links' transforms (their frame ids, as in the scene).
            link_poses: (L, 7) [x, y, z, qw, qx, qy, qz] of each link in ``world``, m; with
                None (no measured positions yet), no transforms are written.
        """
        if self._closed:
            raise ValueError(f"{self._path}: the run log is closed")
        time_ns = round(time_s * 1e9)
        messages = []
        for name, values in joints.items():
            topic = arm_joints_topic(name)
            self._register_json_once(topic, ARM_JOINTS_SCHEMA)
            rows = np.asarray(values, dtype=float).reshape(len(ARM_JOINT_FIELDS), 7).tolist()
            message = {"time_s": float(time_s), **dict(zip(ARM_JOINT_FIELDS, rows, strict=True))}
            messages.append((topic, _json_bytes(message)))
        if links is not None and link_poses is not None:
            self._register_once(ARM_TRANSFORMS_TOPIC, FrameTransforms.DESCRIPTOR)
            messages.append((ARM_TRANSFORMS_TOPIC, links.encode(time_ns, link_poses)))
        with _signals_deferred():
            for topic, data in messages:
                self._add(topic, time_ns, data)
        self._sequence += 1
        self._flush_if_due()

    def write_safety_events(self, events: list[Mapping]) -> None:
        """Write safety events on ``/safety/events``, each stamped with its ``time_s`` (s); see
        dlo_drake.io.mcap_schemas for the fields."""
        if not events:
            return
        self._register_json_once(SAFETY_EVENTS_TOPIC, SAFETY_EVENT_SCHEMA)
        with _signals_deferred():
            for event in events:
                data = json.dumps(dict(event), default=_json_default).encode()
                self._add(SAFETY_EVENTS_TOPIC, round(event["time_s"] * 1e9), data)

    def write_lcm_links(self, time_s: float, links: Mapping[str, Mapping[str, int]]) -> None:
        """Write the LCM links' counts {channel: {"used": n, "ignored": m}} on ``/lcm/links``."""
        self._register_json_once(LCM_LINKS_TOPIC, LCM_LINKS_SCHEMA)
        message = {"time_s": float(time_s), "links": {k: dict(v) for k, v in links.items()}}
        with _signals_deferred():
            self._add(LCM_LINKS_TOPIC, round(time_s * 1e9), _json_bytes(message))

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
        self._last_image = (time_s, image_bgr)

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
        self._last_annotations = (
            time_s,
            [
                (PointsAnnotation.Type.Name(kind), rgba, np.asarray(p))
                for p, kind, rgba, _ in layers
            ],
        )
        for points, kind, rgba, thickness in layers:
            annotation = message.points.add(type=kind, thickness=thickness)
            set_time(annotation.timestamp, time_ns)
            set_color(annotation.outline_color, rgba)
            set_color(annotation.fill_color, rgba)
            for u, v in np.asarray(points, dtype=float).reshape(-1, 2):
                annotation.points.add(x=u, y=v)
        with _signals_deferred():
            self._add(ANNOTATIONS_TOPIC, time_ns, message.SerializeToString())

    @property
    def last_camera_frame(self) -> AnnotatedFrame | None:
        """The last camera frame written, as written (before JPEG), with the annotations
        stamped with it; None before the first frame."""
        if self._last_image is None:
            return None
        time_s, image = self._last_image
        stamp, layers = self._last_annotations or (None, [])
        return AnnotatedFrame(time_s, image, layers if stamp == time_s else [])

    def _register_once(self, topic: str, descriptor) -> None:
        """A protobuf channel for `topic`, registered with its schema on first use."""
        if topic not in self._channels:
            schema = self._writer.register_schema(
                descriptor.full_name, "protobuf", file_descriptor_set(descriptor.file)
            )
            self._channels[topic] = self._writer.register_channel(topic, "protobuf", schema)

    def _register_json_once(self, topic: str, schema_json: dict) -> None:
        """A JSON channel for `topic`, registered with its JSON schema on first use."""
        if topic not in self._channels:
            schema = self._writer.register_schema(
                schema_json["title"], "jsonschema", json.dumps(schema_json).encode()
            )
            self._channels[topic] = self._writer.register_channel(topic, "json", schema)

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
        """Add the run's summary (a `RunSummary.to_dict()`) as metadata ``summary`` {"json":
        JSON text} (and flush)."""
        self.write_json_metadata("summary", summary)

    def write_json_metadata(self, name: str, values: Mapping) -> None:
        """Add metadata `name` {"json": `values` as JSON text} (and flush): what a tool that is
        not a closed-loop run (a soak, a benchmark) keeps in the log beside its samples."""
        if self._closed:
            raise ValueError(f"{self._path}: the run log is closed")
        text = json.dumps(dict(values), default=_json_default)
        self.flush()  # The samples before the metadata, so a cut file without it has them all.
        with _signals_deferred():
            self._writer.add_metadata(name, {"json": text})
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
