"""The arms in a run log, as Foxglove draws them: the links' geometry (a SceneUpdate written
once, one frame-locked entity per link) and the links' poses (FrameTransforms, ``world`` -> each
link, per sample). No pydrake: `dlo_drake.io.arm_logger` extracts the shapes and poses from the
model and hands them here as plain numbers."""

import dataclasses

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from dlo_drake.io.mcap_encoder import _Sentinels, _StampedElements, _timestamp, set_color, set_time

__all__ = [
    "LinkGeometry",
    "LinkShape",
    "LinkTransformsEncoder",
    "link_transforms",
    "links_scene",
    "quaternions_wxyz",
]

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
    """A link's frame id and its shapes (in that frame); ``entity_id`` names the scene's entity
    when it is not the frame id (e.g. a world-fixed body drawn in frame ``world``)."""

    frame_id: str
    shapes: tuple[LinkShape, ...]
    entity_id: str = ""


def _set_pose(pose, translation, rotation_wxyz) -> None:
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in translation)
    w, x, y, z = (float(v) for v in rotation_wxyz)
    pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = w, x, y, z


def links_scene(time_ns: int, links: list[LinkGeometry]) -> bytes:
    """A serialized foxglove.SceneUpdate: an entity per link (id ``entity_id``, else the frame
    id), frame-locked to the link's frame, lifetime 0 (stays until replaced)."""
    update = SceneUpdate()
    for link in links:
        entity = update.entities.add(
            id=link.entity_id or link.frame_id, frame_id=link.frame_id, frame_locked=True
        )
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


class LinkTransformsEncoder:
    """Serializes ``/arms/transforms`` for a fixed list of frames: the same bytes as
    `link_transforms`, written into a template (mcap_encoder's stamped elements), a few
    microseconds a sample rather than a protobuf message built field by field."""

    def __init__(self, frame_ids: list[str], parent: str = "world"):
        self.frame_ids = list(frame_ids)
        sentinel = _Sentinels()
        transforms = []
        for frame_id in self.frame_ids:
            transform = FrameTransform(parent_frame_id=parent, child_frame_id=frame_id)
            for vector, names in ((transform.translation, "xyz"), (transform.rotation, "wxyz")):
                for name in names:
                    setattr(vector, name, sentinel())
            transforms.append(transform)
        self._elements = _StampedElements(
            FrameTransforms.DESCRIPTOR.fields_by_name["transforms"], transforms, sentinel.values
        )

    def encode(self, time_ns: int, poses: np.ndarray) -> bytes:
        """The serialized FrameTransforms for `poses` (L, 7) [x, y, z, qw, qx, qy, qz]."""
        values = np.asarray(poses, dtype=float).reshape(-1)  # The sentinels' order.
        return self._elements.encode(_timestamp(time_ns), values)


def quaternions_wxyz(rotations: np.ndarray) -> np.ndarray:
    """(L, 4) unit quaternions (w, x, y, z) of (L, 3, 3) rotation matrices.

    Each row of `candidates` is 4 q_i q for i = w, x, y, z; the one with the largest q_i^2 (its
    own i-th entry) is normalized, which is accurate for every rotation (Shepperd's method)."""
    R = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    r00, r01, r02 = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2]
    r10, r11, r12 = R[:, 1, 0], R[:, 1, 1], R[:, 1, 2]
    r20, r21, r22 = R[:, 2, 0], R[:, 2, 1], R[:, 2, 2]
    candidates = np.stack(
        [
            [1 + r00 + r11 + r22, r21 - r12, r02 - r20, r10 - r01],
            [r21 - r12, 1 + r00 - r11 - r22, r01 + r10, r02 + r20],
            [r02 - r20, r01 + r10, 1 - r00 + r11 - r22, r12 + r21],
            [r10 - r01, r02 + r20, r12 + r21, 1 - r00 - r11 + r22],
        ]
    ).transpose(2, 0, 1)  # (L, candidate, component)
    rows = np.arange(len(R))
    best = candidates[rows, np.argmax(candidates[:, [0, 1, 2, 3], [0, 1, 2, 3]], axis=1)]
    return best / np.linalg.norm(best, axis=1, keepdims=True)
