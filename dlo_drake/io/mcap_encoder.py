"""Serializes a run log's scene, plan and gripper transforms (foxglove protobuf messages).

Per sample, the scene and transforms are not rebuilt message by message: their serialized layout
is fixed, so the changing doubles are written into a template in place (`_StampedElements`),
faster than setting the fields of reused protobuf messages (see
benchmarks/logging_overhead.py for the measured cost of a sample).
"""

import math
import struct

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.timestamp_pb2 import Timestamp

__all__ = ["SceneEncoder", "set_color", "set_time"]

# Colours (r, g, b, a) and sizes of the scene; line thicknesses in screen pixels.
_DLO_COLOR = (0.10, 0.35, 0.90, 1.0)
_TARGET_COLOR = (1.00, 0.55, 0.00, 1.0)
_DESIRED_COLOR = (0.10, 0.70, 0.20, 1.0)
_INTERMEDIARY_COLOR = (0.55, 0.55, 0.60, 0.6)
_GRIPPER_COLORS = ((0.85, 0.10, 0.10, 1.0), (0.60, 0.10, 0.75, 1.0))
_POINT_DIAMETER = 0.012  # m
_ARROW = {"shaft_length": 0.04, "shaft_diameter": 0.006, "head_length": 0.015}


def set_color(color: Color, rgba: tuple[float, float, float, float]) -> None:
    """Set a foxglove Color from (r, g, b, a) in [0, 1]."""
    color.r, color.g, color.b, color.a = rgba


def set_time(stamp: Timestamp, time_ns: int) -> None:
    """Set a protobuf Timestamp from a time in ns."""
    stamp.seconds, stamp.nanos = divmod(time_ns, 1_000_000_000)


def _line(entity, points: np.ndarray, thickness_px: float, rgba) -> None:
    """Add a line strip through `points` (M, 2), m, to a SceneEntity."""
    line = entity.lines.add(type=LinePrimitive.LINE_STRIP, thickness=thickness_px)
    line.scale_invariant = True
    line.pose.orientation.w = 1.0
    set_color(line.color, rgba)
    for x, y in points.tolist():
        line.points.add(x=x, y=y)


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
        self._bounds = list(zip([0, *ends[:-1]], ends, strict=True))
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


class SceneEncoder:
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
            set_color(sphere.color, _DLO_COLOR)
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
            set_color(arrow.color, rgba)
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
        set_time(entity.timestamp, time_ns)
        _line(entity, desired, 2.0, _DESIRED_COLOR)
        entity = plan.entities.add(id="intermediary", frame_id=self._frame_id)
        set_time(entity.timestamp, time_ns)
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
