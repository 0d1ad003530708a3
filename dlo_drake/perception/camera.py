"""A simulated top-view camera of the table: a Drake RgbdSensor rendered with VTK, its pose and
its plane calibration, and the scenes it renders.

The camera looks at the table point `center` from `height` above the table, its optical axis
tilted by `tilt` from straight down; with tilt 0 it looks straight down (camera z down). The
image x axis stays horizontal along the heading `yaw`: with yaw 0 it is world +x; the default
90 deg of the mass-spring scenarios puts the image's long side along world y. A tilted camera
stands back from `center` towards the image's bottom edge. Intrinsics like a RealSense D435
colour stream at 640x480 (fx = fy = 615 px).

Two scenes:
- `add_top_camera`: a scene of its own for the mass-spring plant: the table, the DLO as a tube
  lying on the table (centreline at z = d/2) and the marker, a thin red disk on the table under
  gripper 1's clamp point; lit by VTK's default light at the camera.
- `add_scene_camera`: any SceneGraph's whole perception scene, e.g. the iiwa station's arms,
  tools (the red-jawed start tool is the marker), table and DLO; lit evenly from every direction
  (`even_lighting`), so that curved light surfaces such as the arms' links show no dark
  silhouette edges that the VFP would take for cable.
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
    LightParameter,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort, System
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from dlo_drake.dlo import DloParams
from dlo_drake.dlo_geometry import add_dlo_geometry, perception_properties
from dlo_drake.perception.calibration import PlaneCalibration
from dlo_drake.perception.pixel_area import PixelAreaImage

_RENDERER = "vtk"
_TABLE_RGBA = (0.82, 0.82, 0.80, 1.0)
_MARKER_RGBA = (0.9, 0.05, 0.05, 1.0)
# Where Drake's rendered frames put the scene, relative to the OpenCV projection of the camera's
# intrinsics, px (see TopCamera.calibration).
RENDERED_PIXEL_OFFSET = 0.5


@dataclasses.dataclass
class TopCamera:
    """A camera looking down at the table: its pose, intrinsics and rendering (the one camera
    config: the scenario's `shape_source: !Camera {...}` is one, plus its frame faults).

    A config (mutable, loaded from YAML); copy a shared one with `dataclasses.replace`.
    `problem` says what is wrong with its values; construction raises ValueError with it.
    """

    center: list[float] = dataclasses.field(default_factory=lambda: [0.35, 0.02])  # Look-at, m.
    height: float = 1.3  # Camera height above the table, m (sees x -0.15..0.85, y -0.66..0.7).
    yaw_deg: float = 90.0  # Heading of the image x axis on the table, deg.
    width: int = 640  # Image width, px.
    height_px: int = 480  # Image height, px.
    focal_px: float = 615.0  # fx = fy, px (a D435 colour stream at 640x480).
    # The optical axis's angle from straight down, deg in [0, 90): the camera stands back
    # height * tan(tilt) from `center`, towards the image's bottom edge.
    tilt_deg: float = 0.0
    marker_radius: float = 0.012  # The mass-spring scene's red marker disk (add_top_camera), m.
    # Rendered samples per pixel along each axis: the scene is rendered at s times the
    # resolution and each s x s block averaged (`PixelAreaImage`), as a sensor integrates light
    # over a pixel's area; 1 renders pixel centres only (aliased edges; cost grows as s^2).
    pixel_samples: int = 2

    def __post_init__(self):
        problem = self.problem(type(self).__name__)
        if problem:
            raise ValueError(problem)

    def problem(self, field: str) -> str | None:
        """What is wrong with the values, naming `field`.<name>; None when they are usable."""
        for key in ("height", "width", "height_px", "focal_px", "marker_radius"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                return f"{field}.{key}: expected a finite number > 0, got {value!r}"
        if len(self.center) != 2 or not np.all(np.isfinite(self.center)):
            return f"{field}.center: expected [x, y] in m, finite, got {self.center!r}"
        if not (np.isfinite(self.yaw_deg)):
            return f"{field}.yaw_deg: expected a finite angle in deg, got {self.yaw_deg!r}"
        if not (np.isfinite(self.tilt_deg) and 0 <= self.tilt_deg < 90):
            return f"{field}.tilt_deg: expected an angle in [0, 90) deg, got {self.tilt_deg!r}"
        samples = self.pixel_samples
        if isinstance(samples, bool) or int(samples) != samples or not 1 <= samples <= 8:
            return f"{field}.pixel_samples: expected an integer in 1..8, got {samples!r}"
        return None

    @property
    def yaw(self) -> float:
        """The image x axis's heading in the table plane, rad."""
        return float(np.deg2rad(self.yaw_deg))

    @property
    def tilt(self) -> float:
        """The optical axis's angle from straight down, rad."""
        return float(np.deg2rad(self.tilt_deg))

    def pose(self) -> RigidTransform:
        """X_WC: camera z along the optical axis, x along the heading `yaw` (horizontal)."""
        rotation = (
            RotationMatrix.MakeZRotation(self.yaw)
            .multiply(RotationMatrix.MakeXRotation(np.pi))
            .multiply(RotationMatrix.MakeXRotation(self.tilt))
        )
        # The image's up direction on the table, yaw + 90 deg: the camera stands back from it.
        up = np.array([-np.sin(self.yaw), np.cos(self.yaw)])
        x, y = np.asarray(self.center, dtype=float) - self.height * np.tan(self.tilt) * up
        return RigidTransform(rotation, [x, y, self.height])

    def distance(self) -> float:
        """The camera's distance to `center` along the optical axis, m."""
        return self.height / np.cos(self.tilt)

    def info(self) -> CameraInfo:
        """The frames' intrinsics: W x H px, fx = fy = focal_px, the principal point centred."""
        return self._info(1)

    def rendered_info(self) -> CameraInfo:
        """The renderer's intrinsics: `info` at pixel_samples times the resolution. A block of
        s x s rendered pixels is one frame pixel with the same pixel-centre convention, so
        averaging the blocks gives a frame of `info`."""
        return self._info(self.pixel_samples)

    def _info(self, s: int) -> CameraInfo:
        width, height = s * self.width, s * self.height_px
        focal = s * self.focal_px
        return CameraInfo(width, height, focal, focal, (width - 1) / 2, (height - 1) / 2)

    def calibration(self, plane_height: float) -> PlaneCalibration:
        """Pixels <-> metres on the plane z = plane_height of the rendered frames, from the
        intrinsics and pose, in OpenCV's pixel convention (pixel centres at integers).

        Drake's VTK renderer puts pixel centres half a pixel further on (OpenGL's convention),
        so its frames show the scene at (u, v) - 0.5 of the intrinsics' projection: measured,
        the dark centroid of a straight rendered cable lies 0.50 px off its axis's projection
        in u and in v (tests/perception/test_camera_loop.py). That is half a rendered pixel, so
        1 / (2 s) of a frame pixel with pixel_samples s; the calibration's principal point is
        moved by it."""
        intrinsics = self.info().intrinsic_matrix().copy()
        intrinsics[:2, 2] -= RENDERED_PIXEL_OFFSET / self.pixel_samples
        return PlaneCalibration.from_pinhole(
            intrinsics,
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
) -> System:
    """Add the camera's scene and the RgbdSensor to `builder`; returns the system whose
    ``color_image`` output is the frame (`add_scene_camera`)."""
    scene_graph = builder.AddNamedSystem("camera_scene", SceneGraph())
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
    return add_scene_camera(builder, scene_graph, camera, "top_camera", lights=[])


def even_lighting(intensity: float = 1.0 / 3.0) -> list[LightParameter]:
    """Twelve white directional lights fixed in the world, one from each vertex direction of
    an icosahedron: every surface orientation receives within 15 % of the same light (a light
    box, or an overcast sky), so brightness follows colour, not curvature. With the default
    intensity a surface facing up is lit about as by one light of intensity 1 facing it."""
    golden = 0.5 * (1.0 + np.sqrt(5.0))
    directions = []
    for a in (-1.0, 1.0):
        for b in (-golden, golden):
            directions += [(0.0, a, b), (a, b, 0.0), (b, 0.0, a)]
    return [
        LightParameter(
            type="directional",
            frame="world",
            intensity=intensity,
            direction=np.asarray(direction) / np.linalg.norm(direction),
        )
        for direction in directions
    ]


def add_scene_camera(
    builder: DiagramBuilder,
    scene_graph: SceneGraph,
    camera: TopCamera,
    name: str,
    lights: list[LightParameter] | None = None,
) -> System:
    """Add a VTK renderer to `scene_graph` (before the diagram is built) and an RgbdSensor of
    `camera` rendering every geometry with a perception role, followed by a `PixelAreaImage`
    when camera.pixel_samples > 1; returns the system whose ``color_image`` output is the frame.

    Args:
        lights: the renderer's lights; None for `even_lighting()`, [] for VTK's default light at
            the camera.
    """
    params = RenderEngineVtkParams()
    params.lights = even_lighting() if lights is None else lights
    scene_graph.AddRenderer(_RENDERER, MakeRenderEngineVtk(params))
    far = 2.0 * camera.distance() + 1.0
    core = RenderCameraCore(
        _RENDERER, camera.rendered_info(), ClippingRange(0.05, far), RigidTransform()
    )
    sensor = builder.AddNamedSystem(
        name,
        RgbdSensor(
            SceneGraph.world_frame_id(),
            camera.pose(),
            ColorRenderCamera(core),
            DepthRenderCamera(core, DepthRange(0.06, far - 0.1)),
        ),
    )
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    if camera.pixel_samples == 1:
        return sensor
    pixel_area = builder.AddNamedSystem(
        f"{name}_pixel_area", PixelAreaImage(camera.width, camera.height_px, camera.pixel_samples)
    )
    builder.Connect(sensor.color_image_output_port(), pixel_area.get_input_port())
    return pixel_area
