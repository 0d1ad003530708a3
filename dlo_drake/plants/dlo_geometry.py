"""The DLO as SceneGraph geometry: a chain of capsules posed from the points, so that
visualizers and cameras see it."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Capsule,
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
from dlo_drake.geometry import segment_transforms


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
    """Registers N - 1 capsules (radius d/2, length l_s) with a SceneGraph and poses them from
    ``dlo_points``.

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
        radius: the capsules' radius in m (the DLO's d / 2).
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
        self.source_id = scene_graph.RegisterSource("dlo")
        perception = perception_properties(color, label=1)
        self._frames = []
        for index in range(num_points - 1):
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"dlo_segment_{index}"))
            geometry = scene_graph.RegisterGeometry(
                self.source_id,
                frame,
                GeometryInstance(
                    RigidTransform(), Capsule(radius, segment_length), f"dlo_segment_{index}"
                ),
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
        poses = output.get_mutable_value()
        poses.clear()
        for frame, pose in zip(self._frames, segment_transforms(points, self._height), strict=True):
            poses.set_value(frame, pose)
