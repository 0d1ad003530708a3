"""A simulated top-view camera of the table: its scene (table, DLO, the start tool's colour
marker), a Drake RgbdSensor rendered with VTK, and its plane calibration.

The camera looks straight down from `height` above the table point `center` (camera z down),
turned by `yaw` about the vertical: with yaw 0 the image x axis is world +x; the default 90 deg
puts the image's long side along world y, where the scenarios' workspace is widest. Intrinsics
like a RealSense D435 colour stream at 640x480 (fx = fy = 615 px). The DLO is drawn as capsules
lying on the table (its centreline at z = d/2), the marker as a thin red disk on the table under
gripper 1's clamp point.
"""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from dlo_drake.dlo import DloParams
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.plants.dlo_geometry import add_dlo_geometry, perception_properties

_RENDERER = "vtk"
_TABLE_RGBA = (0.82, 0.82, 0.80, 1.0)
_MARKER_RGBA = (0.9, 0.05, 0.05, 1.0)


@dataclasses.dataclass(frozen=True)
class TopCamera:
    """Args:
    center: the table point (x, y) the camera looks down at, m.
    height: the camera's height above the table, m.
    yaw: the image x axis's heading in the table plane, rad.
    width, height_px: image size, px.
    focal_px: focal length fx = fy, px.
    marker_radius: the start tool's colour marker, a disk of this radius, m.
    """

    center: tuple[float, float]
    height: float
    yaw: float
    width: int
    height_px: int
    focal_px: float
    marker_radius: float

    def pose(self) -> RigidTransform:
        """X_WC: camera z down, x along the heading `yaw`."""
        rotation = RotationMatrix.MakeZRotation(self.yaw).multiply(
            RotationMatrix.MakeXRotation(np.pi)
        )
        return RigidTransform(rotation, [self.center[0], self.center[1], self.height])

    def info(self) -> CameraInfo:
        return CameraInfo(
            self.width,
            self.height_px,
            self.focal_px,
            self.focal_px,
            (self.width - 1) / 2,
            (self.height_px - 1) / 2,
        )

    def calibration(self, plane_height: float) -> PlaneCalibration:
        """Pixels <-> metres on the plane z = plane_height, from the intrinsics and pose."""
        info = self.info()
        return PlaneCalibration.from_pinhole(
            info.intrinsic_matrix(),
            self.pose().GetAsMatrix4(),
            plane_height,
            image_size=(self.width, self.height_px),
        )


def centreline_height(params: DloParams) -> float:
    """The rendered cable's centreline height, m: it lies on the table (d/2, plus 1 mm off the
    table's surface). The camera's calibration plane."""
    return 0.5 * params.diameter + 0.001


class MarkerGeometry(LeafSystem):
    """A red disk on the table under gripper 1's clamp point (the colour-marked start tool).

    Input ``gripper_poses`` (6, m and rad); output ``geometry_pose`` for the SceneGraph.
    """

    def __init__(self, scene_graph: SceneGraph, radius: float):
        super().__init__()
        self.source_id = scene_graph.RegisterSource("marker")
        self._frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame("marker"))
        geometry = scene_graph.RegisterGeometry(
            self.source_id,
            self._frame,
            GeometryInstance(RigidTransform(), Cylinder(radius, 0.001), "marker"),
        )
        scene_graph.AssignRole(self.source_id, geometry, perception_properties(_MARKER_RGBA, 2))
        self._poses = self.DeclareVectorInputPort("gripper_poses", 6)
        self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: AbstractValue.Make(FramePoseVector()),
            self._calc,
            prerequisites_of_calc={self._poses.ticket()},
        )

    def _calc(self, context, output):
        x, y = self._poses.Eval(context)[:2]
        poses = output.get_mutable_value()
        poses.clear()
        poses.set_value(self._frame, RigidTransform([x, y, 0.0005]))


def add_top_camera(
    builder: DiagramBuilder,
    camera: TopCamera,
    params: DloParams,
    dlo_points: OutputPort,
    gripper_poses: OutputPort,
) -> RgbdSensor:
    """Add the camera's scene and the RgbdSensor to `builder`; returns the sensor (its
    ``color_image`` output is the frame)."""
    scene_graph = builder.AddNamedSystem("camera_scene", SceneGraph())
    scene_graph.AddRenderer(_RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    table_source = scene_graph.RegisterSource("table")
    table = scene_graph.RegisterAnchoredGeometry(
        table_source,
        GeometryInstance(
            RigidTransform([camera.center[0], camera.center[1], -0.025]),
            Box(2.0, 2.0, 0.05),
            "table",
        ),
    )
    scene_graph.AssignRole(table_source, table, perception_properties(_TABLE_RGBA, 3))
    add_dlo_geometry(
        builder, scene_graph, params, dlo_points, centreline_height(params), "camera_dlo"
    )
    marker = builder.AddNamedSystem(
        "camera_marker", MarkerGeometry(scene_graph, camera.marker_radius)
    )
    builder.Connect(gripper_poses, marker.GetInputPort("gripper_poses"))
    builder.Connect(marker.get_output_port(), scene_graph.get_source_pose_port(marker.source_id))
    core = RenderCameraCore(
        _RENDERER, camera.info(), ClippingRange(0.05, 2 * camera.height + 1.0), RigidTransform()
    )
    sensor = builder.AddNamedSystem(
        "top_camera",
        RgbdSensor(
            SceneGraph.world_frame_id(),
            camera.pose(),
            ColorRenderCamera(core),
            DepthRenderCamera(core, DepthRange(0.06, 2 * camera.height + 0.9)),
        ),
    )
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor
