"""The run log format: one MCAP file per closed-loop run, for Foxglove, reports and replays.

This module names the topics and holds the schemas; `dlo_drake.io.mcap_writer` writes a log,
`dlo_drake.io.mcap_logger` drives the writer from a Diagram and `dlo_drake.io.mcap_reader`
reads a log back (without pydrake).

`McapLogger` samples the loop at every control tick and writes, stamped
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
  ocp_solve_time_s, solver_success, failed_solves, held_ticks (ticks held without a valid
  shape so far), shape_age_s (the age of the shape the tick's solve started from, s)}.
- ``/dlo/command``, JSON (schema ``dlo_drake.GripperCommand``): {time_s,
  gripper_velocity_command (6, m/s and rad/s), gripper_poses (6, m and rad: phi as the plant
  holds it, unwrapped, where the transforms' quaternions only know it modulo 2 pi)}.

Runs on arms (`plant: !IiwaSim` or `!IiwaLcm`) add, written by `dlo_drake.io.arm_logger`:

- ``/arms/left/joints`` and ``/arms/right/joints``, JSON (schema ``dlo_drake.ArmJoints``), every
  ``ARM_LOG_PERIOD`` s of simulation time from t = 0 (the rate is also in metadata ``arms``):
  {time_s, position_measured, position_commanded (rad), velocity_estimated (rad/s),
  torque_measured, torque_external (N m)}, 7 numbers each, as the driver (simulated or real)
  reports them.
- ``/arms/transforms``, ``foxglove.FrameTransforms``, stamped with each joints sample:
  ``world`` -> every link of both arms and their tools, frame ids ``<model>::<body>`` (e.g.
  ``iiwa_left::iiwa_link_3``), from the measured joint positions.
- ``/arms/scene``, ``foxglove.SceneUpdate``, written once at t = 0: one entity per link, in the
  link's frame (frame-locked), holding the link's illustration geometry as primitives
  (cylinders, spheres, cubes) in its own colour; and one entity per body of the arms' model
  welded to the world but the arms' own (``table::table_top``, ``gantry::frame``: the table
  and the beam the arms hang from), in frame ``world``. With the transforms, Foxglove's 3D
  panel draws the arms moving in their world, with no configuration.
- ``/safety/events``, JSON (schema ``dlo_drake.SafetyEvent``): at each joints sample, one
  message per source and kind that had new events since the last sample: {time_s (of the
  latest, or the sample's when unknown), source, kind, count (new since the last message of
  this source and kind), total, reason, values (the latest's)}; kinds: ``clip: <limit>`` (the
  gripper layer changed a gripper velocity command, source ``gripper_safety``; limits
  ``speed``, ``workspace``, ``gripper distance``, ``not finite``; values: the component, the
  requested and applied values and the limit, each key ending in its unit, e.g.
  {component: vx1, requested_m_s, applied_m_s, limit_m_s}), ``clip`` (a joint step or position
  limited), ``hold`` (the joint command held on a fault), ``ignored: <problem kind>`` (an LCM
  message ignored) and ``watchdog trip``. The count of a clip or hold is in command updates
  (one every ``ik_period``, 5 ms by default). The safety layer is on the real arms' side
  (dlo_drake.hardware.safety): a simulated-arms log has the topic, with no messages.
- ``/lcm/links`` (real arms only), JSON (schema ``dlo_drake.LcmLinks``), once a second:
  {time_s, links: {channel: {used, ignored}}}, the messages of each LCM link so far.

Metadata ``arms`` {"json": {arm name: {topic, rate_hz, position_lower, position_upper,
velocity_limit}}} gives each arm's topic, sampling rate and joint limits (rad, rad/s), which the
report plots against.

The file also holds the resolved scenario (attachment ``scenario.yaml``, media type
application/yaml, and metadata ``scenario`` {"yaml": text}), metadata ``dlo_drake``
{format, num_points, frame_id, period_s} and, when the run's code calls `write_summary` before
`close`, metadata ``summary`` {"json": the summary as JSON text} (MCAP metadata values are
strings).
"""

import dataclasses

import numpy as np
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.descriptor_pb2 import FileDescriptorSet


@dataclasses.dataclass(frozen=True)
class AnnotatedFrame:
    """A logged camera frame and the annotations stamped with it."""

    time_s: float
    image_bgr: np.ndarray  # H x W x 3, uint8.
    # (kind, rgba, (M, 2) points in px): kind is foxglove's PointsAnnotation type name.
    annotations: list[tuple[str, tuple[float, float, float, float], np.ndarray]]


__all__ = [
    "ANNOTATIONS_TOPIC",
    "ARM_JOINTS_SCHEMA",
    "ARM_JOINT_FIELDS",
    "ARM_LOG_PERIOD",
    "ARM_SCENE_TOPIC",
    "ARM_TRANSFORMS_TOPIC",
    "CAMERA_TOPIC",
    "COMMAND_SCHEMA",
    "COMMAND_TOPIC",
    "FORMAT",
    "GRIPPERS_TOPIC",
    "LCM_LINKS_SCHEMA",
    "LCM_LINKS_TOPIC",
    "MCAP_MAGIC",
    "METRICS_SCHEMA",
    "METRICS_TOPIC",
    "PLAN_TOPIC",
    "SAFETY_EVENTS_TOPIC",
    "SAFETY_EVENT_SCHEMA",
    "SAMPLE_TOPICS",
    "SCENE_TOPIC",
    "AnnotatedFrame",
    "arm_joints_topic",
    "file_descriptor_set",
]

SCENE_TOPIC = "/dlo/scene"
PLAN_TOPIC = "/dlo/plan"
CAMERA_TOPIC = "/camera/color"  # foxglove.CompressedImage (JPEG), when a camera feeds the loop
# foxglove.ImageAnnotations on the camera frames: the VFP's points and the true shape, px.
ANNOTATIONS_TOPIC = "/camera/annotations"
GRIPPERS_TOPIC = "/dlo/grippers"
METRICS_TOPIC = "/dlo/metrics"
COMMAND_TOPIC = "/dlo/command"
ARM_TRANSFORMS_TOPIC = "/arms/transforms"
ARM_SCENE_TOPIC = "/arms/scene"
SAFETY_EVENTS_TOPIC = "/safety/events"
LCM_LINKS_TOPIC = "/lcm/links"
ARM_LOG_PERIOD = 0.04  # s: the arms' samples at 25 Hz.
FORMAT = "dlo_drake.mcap_log/1"

MCAP_MAGIC = b"\x89MCAP0\r\n"  # The first and last bytes of an MCAP file.
# The topics with one message per sample.
SAMPLE_TOPICS = (SCENE_TOPIC, GRIPPERS_TOPIC, METRICS_TOPIC, COMMAND_TOPIC)
_NUMBER = {"type": "number"}
METRICS_SCHEMA = {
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
        "held_ticks": {"type": "integer"},
        "shape_age_s": _NUMBER,
    },
}
_SIX = {"type": "array", "items": _NUMBER, "minItems": 6, "maxItems": 6}
COMMAND_SCHEMA = {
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


ARM_JOINT_FIELDS = (
    "position_measured",
    "position_commanded",
    "velocity_estimated",
    "torque_measured",
    "torque_external",
)
_SEVEN = {"type": "array", "items": _NUMBER, "minItems": 7, "maxItems": 7}
ARM_JOINTS_SCHEMA = {
    "title": "dlo_drake.ArmJoints",
    "description": "One arm's joints as its driver reports them: positions measured and "
    "commanded (rad), velocity estimated (rad/s), torque measured and external (N m).",
    "type": "object",
    "properties": {"time_s": _NUMBER, **{field: _SEVEN for field in ARM_JOINT_FIELDS}},
}
SAFETY_EVENT_SCHEMA = {
    "title": "dlo_drake.SafetyEvent",
    "description": "New safety events of one source and kind (clip: <limit>, clip, hold, "
    "ignored: <problem>, watchdog trip) since its last message: how many, the total so far, the "
    "latest one's reason and values (SI units).",
    "type": "object",
    "properties": {
        "time_s": _NUMBER,
        "source": {"type": "string"},
        "kind": {"type": "string"},
        "count": {"type": "integer"},
        "total": {"type": "integer"},
        "reason": {"type": "string"},
        "values": {"type": "object"},
    },
}
LCM_LINKS_SCHEMA = {
    "title": "dlo_drake.LcmLinks",
    "description": "The messages used and ignored so far on each LCM link, by channel.",
    "type": "object",
    "properties": {
        "time_s": _NUMBER,
        "links": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "properties": {"used": {"type": "integer"}, "ignored": {"type": "integer"}},
            },
        },
    },
}


def arm_joints_topic(arm_name: str) -> str:
    """The joints topic of an arm model instance: ``iiwa_left`` -> ``/arms/left/joints``."""
    return f"/arms/{arm_name.removeprefix('iiwa_')}/joints"


def file_descriptor_set(file: FileDescriptor) -> bytes:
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
