"""The DLO as SceneGraph geometry: a smooth tube through the points, so that visualizers and
cameras see it."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Capsule,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort

from dlo_drake.dlo import DloParams
from dlo_drake.geometry import segment_transforms, smooth_centreline

# The length of the tube's pieces is at most this, m.
PIECE_LENGTH = 0.01
# Each inner cylinder reaches this many radii past its piece's ends: tan(15 deg), which closes
# the outer side of a joint turning up to 30 deg.
JOINT_OVERLAP = float(np.tan(np.deg2rad(15.0)))


def subdivisions(segment_length: float) -> int:
    """Tube pieces per DLO segment of `segment_length` m: the fewest of at most PIECE_LENGTH."""
    return max(1, math.ceil(segment_length / PIECE_LENGTH - 1e-9))


def perception_properties(rgba, label: int) -> PerceptionProperties:
    """What cameras see of a geometry: its diffuse colour (RGBA in [0, 1]) and render label."""
    properties = PerceptionProperties()
    properties.AddProperty("phong", "diffuse", Rgba(*rgba))
    properties.AddProperty("label", "id", RenderLabel(label))
    return properties


def add_dlo_geometry(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    params: DloParams,
    dlo_points: OutputPort,
    height: float,
    name: str = "dlo_geometry",
) -> "DloGeometry":
    """Add a DloGeometry of the DLO `params` to `builder`, posed from `dlo_points` (2N, m) at
    `height` (m), and connect it to `scene_graph`."""
    geometry = builder.AddNamedSystem(
        name,
        DloGeometry(
            scene_graph,
            num_points=params.num_points,
            segment_length=params.segment_length,
            radius=0.5 * params.diameter,
            height=height,
        ),
    )
    builder.Connect(dlo_points, geometry.GetInputPort("dlo_points"))
    builder.Connect(
        geometry.get_output_port(), scene_graph.get_source_pose_port(geometry.source_id)
    )
    return geometry


class DloGeometry(LeafSystem):
    """Registers the cable with a SceneGraph and poses it from ``dlo_points``: a smooth tube of
    radius d/2 along `smooth_centreline` of the points (a cable does not kink at the model's
    masses), with rounded ends at the first and last point.

    The tube is `subdivisions(l_s)` pieces per segment, each about `PIECE_LENGTH` long: a
    capsule at each end, its cylinder ending at the end point, and cylinders between, each
    lengthened by `JOINT_OVERLAP` x radius at both ends so that joints turning up to 30 deg
    (and chords up to that much longer than l_s / subdivisions) stay closed.

    .. pydrake_system::

        name: DloGeometry
        input_ports:
        - dlo_points
        output_ports:
        - geometry_pose

    Connect ``geometry_pose`` to ``scene_graph.get_source_pose_port(source_id)``.

    Args:
        scene_graph: the SceneGraph to register with (before the diagram is built).
        num_points: N.
        segment_length: l_s in m.
        radius: the tube's radius in m (the DLO's d / 2).
        height: the height of the DLO's centreline in world, m.
        color: RGBA, a dark cable on a light table by default.
    """

    def __init__(
        self,
        scene_graph: SceneGraph,
        *,
        num_points: int,
        segment_length: float,
        radius: float,
        height: float,
        color=(0.1, 0.1, 0.12, 1.0),
    ):
        super().__init__()
        self._height = height
        self._subdivisions = subdivisions(segment_length)
        self._piece_length = segment_length / self._subdivisions
        self.source_id = scene_graph.RegisterSource("dlo")
        perception = perception_properties(color, label=1)
        count = (num_points - 1) * self._subdivisions
        self._frames = []
        for index in range(count):
            if index in (0, count - 1):
                shape = Capsule(radius, self._piece_length)
            else:
                shape = Cylinder(radius, self._piece_length + 2.0 * JOINT_OVERLAP * radius)
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"dlo_piece_{index}"))
            geometry = scene_graph.RegisterGeometry(
                self.source_id,
                frame,
                GeometryInstance(RigidTransform(), shape, f"dlo_piece_{index}"),
            )
            scene_graph.AssignRole(
                self.source_id, geometry, MakePhongIllustrationProperties(np.array(color))
            )
            scene_graph.AssignRole(self.source_id, geometry, perception)
            self._frames.append(frame)
        self._points_port = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        # Recomputed only when the points change (SceneGraph asks for it at every plant step).
        self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            self._calc_poses,
            prerequisites_of_calc={self._points_port.ticket()},
        )

    def _calc_poses(self, context, output):
        points = self._points_port.Eval(context).reshape(-1, 2)
        centreline = smooth_centreline(points, self._subdivisions)
        poses = output.get_mutable_value()
        poses.clear()
        transforms = segment_transforms(centreline, self._height)
        # The end capsules' cylinders end at the end points, whatever the chord of their piece.
        for end, transform, inward in ((0, transforms[0], 1.0), (-1, transforms[-1], -1.0)):
            axis = transform.rotation().col(2)
            centre = np.append(centreline[end], self._height)
            transforms[end] = RigidTransform(
                transform.rotation(), centre + inward * 0.5 * self._piece_length * axis
            )
        for frame, pose in zip(self._frames, transforms, strict=True):
            poses.set_value(frame, pose)
