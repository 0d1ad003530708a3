"""The arms in a run log, as Foxglove draws them: the links' geometry (a SceneUpdate written
once, one frame-locked entity per link) and the links' poses (FrameTransforms, ``world`` -> each
link, per sample). No pydrake: `dlo_drake.io.arm_logger` extracts the shapes and poses from the
model and hands them here as plain numbers."""

import dataclasses

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from dlo_drake.io.mcap_encoder import set_color, set_time

__all__ = ["LinkGeometry", "LinkShape", "link_transforms", "links_scene"]

SHAPE_KINDS = ("cylinder", "sphere", "box")


@dataclasses.dataclass(frozen=True)
class LinkShape:
    """One primitive of a link, in the link's frame.

    Attributes:
        kind: "cylinder" (axis along its z), "sphere" or "box".
        size: (3,) m: the cylinder's (diameter, diameter, length), the sphere's diameter three
            times, the box's edge lengths.
        translation: (3,) m, of the shape's frame in the link's.
        rotation: (4,) the shape's orientation in the link's frame, quaternion (w, x, y, z).
        rgba: colour in [0, 1].
    """

    kind: str
    size: tuple[float, float, float]
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class LinkGeometry:
    """A link's frame id and its shapes."""

    frame_id: str
    shapes: tuple[LinkShape, ...]


def _set_pose(pose, translation, rotation_wxyz) -> None:
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in translation)
    w, x, y, z = (float(v) for v in rotation_wxyz)
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = w, x, y, z


def links_scene(time_ns: int, links: list[LinkGeometry]) -> bytes:
    """A serialized foxglove.SceneUpdate: entity ``<frame_id>`` per link, frame-locked to the
    link's frame, lifetime 0 (stays until replaced)."""
    update = SceneUpdate()
    for link in links:
        entity = update.entities.add(id=link.frame_id, frame_id=link.frame_id, frame_locked=True)
        set_time(entity.timestamp, time_ns)
        for shape in link.shapes:
            if shape.kind not in SHAPE_KINDS:
                raise ValueError(f"{link.frame_id}: unknown shape kind {shape.kind!r}")
            primitive = {
                "cylinder": entity.cylinders,
                "sphere": entity.spheres,
                "box": entity.cubes,
            }[shape.kind].add()
            _set_pose(primitive.pose, shape.translation, shape.rotation)
            primitive.size.x, primitive.size.y, primitive.size.z = (float(v) for v in shape.size)
            set_color(primitive.color, shape.rgba)
            if shape.kind == "cylinder":
                primitive.bottom_scale = primitive.top_scale = 1.0
    return update.SerializeToString()


def link_transforms(
    time_ns: int, frame_ids: list[str], poses: np.ndarray, parent: str = "world"
) -> bytes:
    """A serialized foxglove.FrameTransforms: `parent` -> each frame id, from `poses` (L, 7)
    rows [x, y, z (m), qw, qx, qy, qz]."""
    message = FrameTransforms()
    for frame_id, row in zip(frame_ids, np.asarray(poses, dtype=float), strict=True):
        transform = message.transforms.add(parent_frame_id=parent, child_frame_id=frame_id)
        set_time(transform.timestamp, time_ns)
        transform.translation.x, transform.translation.y, transform.translation.z = row[:3]
        rotation = transform.rotation
        rotation.w, rotation.x, rotation.y, rotation.z = row[3:7]
    return message.SerializeToString()
