"""Reads a run log back into arrays (`read_run`), its last camera frame and its schemas.

Needs only numpy, `mcap` and `protobuf` (with Foxglove's schemas), and OpenCV for camera frames:
no pydrake, so a log is readable in a plain Python environment. A log cut short (a killed
process, a copy of a growing file) is read up to its last whole chunk.
"""

import dataclasses
import io
import json
import struct
import typing
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from dlo_drake.io.mcap_schemas import (
    ANNOTATIONS_TOPIC,
    ARM_JOINT_FIELDS,
    CAMERA_TOPIC,
    COMMAND_TOPIC,
    LCM_LINKS_TOPIC,
    MCAP_MAGIC,
    METRICS_TOPIC,
    PLAN_TOPIC,
    SAFETY_EVENTS_TOPIC,
    SAMPLE_TOPICS,
    SCENE_TOPIC,
    AnnotatedFrame,
)
from dlo_drake.io.run_record import ArmSamples, RunRecord
from dlo_drake.io.run_summary import RunSummary

__all__ = ["AnnotatedFrame", "last_camera_frame", "read_run", "schema_names"]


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
    magic = stream.read(len(MCAP_MAGIC))
    if magic != MCAP_MAGIC:
        raise InvalidMagic(magic)
    size = stream.seek(0, io.SEEK_END)
    position = len(MCAP_MAGIC)
    while position + 9 <= size:
        stream.seek(position)
        opcode, length = struct.unpack("<BQ", stream.read(9))
        end = position + 9 + length
        if end > size:
            break
        position = end
        if opcode == Opcode.FOOTER:
            stream.seek(position)
            return position, stream.read() == MCAP_MAGIC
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
    arm_messages: dict[str, list[bytes]] = {}  # Joints topic -> messages.
    safety_events, lcm_links = [], []

    def take(topic: str, message: Message) -> None:
        if topic.startswith("/arms/") and topic.endswith("/joints"):
            arm_messages.setdefault(topic, []).append(message.data)
        elif topic == SAFETY_EVENTS_TOPIC:
            safety_events.append(json.loads(message.data))
        elif topic == LCM_LINKS_TOPIC:
            lcm_links.append(json.loads(message.data))
        elif topic == PLAN_TOPIC:
            last_plan[:] = [message.data]
        elif topic in SAMPLE_TOPICS:
            sample = pending.setdefault(message.log_time, {})
            sample[topic] = message.data  # The last one at a time wins.
            if len(sample) == len(SAMPLE_TOPICS):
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
    arms_info = records.metadata.get("arms")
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
        arms=(
            _arm_samples(json.loads(arms_info["json"]), arm_messages)
            if arms_info is not None
            else None
        ),
        safety_events=sorted(safety_events, key=lambda event: event["time_s"]),
        lcm_links=lcm_links,
    )


def _arm_samples(info: dict, messages: dict[str, list[bytes]]) -> dict[str, ArmSamples]:
    """{arm: its samples} from metadata ``arms`` and the joints topics' messages (null, a
    non-finite number in the log, reads as NaN)."""
    arms = {}
    for name, arm in info.items():
        decoded = sorted(
            (json.loads(data) for data in messages.get(arm["topic"], [])),
            key=lambda sample: sample["time_s"],
        )
        fields = {
            field: np.array(
                [[np.nan if v is None else v for v in sample[field]] for sample in decoded],
                dtype=float,
            ).reshape(-1, 7)
            for field in ARM_JOINT_FIELDS
        }
        arms[name] = ArmSamples(
            times=np.array([sample["time_s"] for sample in decoded], dtype=float),
            **fields,
            position_lower=np.asarray(arm["position_lower"], dtype=float),
            position_upper=np.asarray(arm["position_upper"], dtype=float),
            velocity_limit=np.asarray(arm["velocity_limit"], dtype=float),
        )
    return arms


def read_json_metadata(path: str | Path, name: str) -> dict | None:
    """The metadata `name` a log holds as {"json": JSON text}, decoded (None when absent)."""
    metadata = _read_records(path).metadata.get(name)
    return json.loads(metadata["json"]) if metadata is not None else None
