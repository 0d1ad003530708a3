"""Drake Meshcat views of the DLO task: a live visualizer system and self-contained HTML replays.

The scene, under ``/drake/<prefix>/`` (see `DloMeshcatVisualizer.paths`):

- ``dlo_points/segments/<i>``: the DLO as a tube, one dark capsule per segment (axis along the
  segment, centred at its midpoint); ``dlo_points/points/<i>``: a sphere at each point.
- ``target_points/dashes/<i>``: the target shape, dashed: one thin magenta capsule per segment,
  shorter than the segment, centred at its midpoint.
- ``desired_points``: the desired shape, a green line.
- ``planned_shapes/<k>``: the intermediary shapes (all planned shapes but the last, which is
  the desired one), thin light-blue lines.
- ``gripper_poses/1`` and ``gripper_poses/2``: a box behind each gripper point, rotated by phi
  about z (gripper 1 red, gripper 2 grey).
- ``table``: a light slab under the shapes, its top touching the tube's underside.

Only poses change over time, so a publish is one SetTransform per segment, point, dash and
gripper; objects are made (SetObject/SetLine) on the first publish and again only when their
data changes. This is also what makes the view animate: a Meshcat animation holds transforms
and properties, not objects, and a line cannot change shape in one. So the DLO and the target
are chains of rigid capsules moved by transforms; their lengths are fixed when made (a DLO
capsule is re-made, live, if its segment stretches by more than 2 %; the dashes leave gaps, so
small changes of length do not show). The desired and planned shapes do not change during a run
and are plain lines. Points are planar, at z = ``height`` (0 by default).
"""

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    Capsule,
    Meshcat,
    MeshcatAnimation,
    MeshcatParams,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, LeafSystem

from dlo_drake.geometry import gripper_transform, segment_transforms
from dlo_drake.io.run_record import RunRecord

DLO_RGBA = Rgba(0.12, 0.12, 0.15, 1.0)
POINT_RGBA = Rgba(0.32, 0.32, 0.4, 1.0)
TARGET_RGBA = Rgba(0.85, 0.15, 0.85, 1.0)
DESIRED_RGBA = Rgba(0.1, 0.7, 0.2, 1.0)
PLANNED_RGBA = Rgba(0.45, 0.7, 1.0, 1.0)
TABLE_RGBA = Rgba(0.8, 0.78, 0.74, 1.0)
GRIPPER_RGBAS = (Rgba(0.85, 0.1, 0.1, 1.0), Rgba(0.55, 0.55, 0.55, 1.0))

_LENGTH_TOLERANCE = 0.02  # A DLO capsule is re-made when its segment's length strays further.
_DASH_FRACTION = 0.6  # Target dash length over segment length.
_DASH_RADIUS = 0.5  # Target dash radius over the DLO radius.
_POINT_RADIUS = 1.3  # Point sphere radius over the DLO radius.
_GRIPPER_BOX = (0.04, 0.016, 0.016)  # m, length along phi first.
_GRIPPER_REACH = 0.008  # m, how far the box's front face lies past the gripper point along phi.
_TABLE_MARGIN = 0.1  # m, the table's border around the shapes.
_TABLE_THICKNESS = 0.01  # m
_LINE_LIFT = 1e-3  # m, the desired line lies this far above the top of the tube.
_DESIRED_LINE_WIDTH = 3.0  # px (WebGL may draw 1 px whatever is asked).
_PLANNED_LINE_WIDTH = 1.0

TransformSink = Callable[[str, RigidTransform], None]


def look_down_at(meshcat: Meshcat, points, *, height: float = 0.0, margin: float = 1.3) -> None:
    """Point Meshcat's default (perspective) camera down at the table so that `points` fill the
    view: world x to the right, y up, tilted a few degrees so that z stays the camera's up.

    Args:
        points: any array of (x, y) in m, e.g. (K, N, 2); its bounding box is framed.
        height: the table's z, m.
        margin: the framed box's size over the points' bounding box.
    """
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    center = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    # Meshcat's default camera has a 75 degree vertical field of view; assume a window at least
    # 4:3 wide.
    tan_half = math.tan(math.radians(37.5))
    distance = margin * max(half[1] / tan_half, half[0] / (tan_half * 4.0 / 3.0), 0.05)
    target = np.array([center[0], center[1], height])
    meshcat.SetCameraPose(target + np.array([0.0, -0.1 * distance, distance]), target)


class _Scene:
    """The Meshcat objects of the view and what they currently show (see the module doc)."""

    def __init__(
        self, meshcat: Meshcat, num_points: int, prefix: str, dlo_radius: float, height: float
    ):
        if num_points < 2:
            raise ValueError(f"num_points must be at least 2, got {num_points}")
        if not dlo_radius > 0.0:
            raise ValueError(f"dlo_radius must be positive, got {dlo_radius}")
        self.meshcat = meshcat
        self.num_points = num_points
        self.radius = dlo_radius
        self.height = height
        root = prefix.rstrip("/")
        self.paths = {
            "segments": [f"{root}/dlo_points/segments/{i}" for i in range(num_points - 1)],
            "points": [f"{root}/dlo_points/points/{i}" for i in range(num_points)],
            "target": [f"{root}/target_points/dashes/{i}" for i in range(num_points - 1)],
            "desired": [f"{root}/desired_points"],
            "planned": [],  # Filled as the planned shapes are drawn.
            "grippers": [f"{root}/gripper_poses/1", f"{root}/gripper_poses/2"],
            "table": [f"{root}/table"],
        }
        self._planned_root = f"{root}/planned_shapes"
        self._segment_lengths = np.full(num_points - 1, np.nan)  # As made; NaN: not yet.
        self._dash_length = math.nan
        self._spheres_made = False
        self._grippers_made = False
        self._desired = None
        self._planned = None
        # The planned lines lie on the DLO's centreline height (the tube hides them where it lies
        # on one); the desired line above the tube; the dashes half out of the tube's top.
        self._planned_z = height
        self._desired_z = height + dlo_radius + _LINE_LIFT
        self._dash_z = height + dlo_radius

    # Objects (SetObject / SetLine): made once, or again when their data changes.

    def make_grippers(self) -> None:
        """The gripper boxes, once."""
        if self._grippers_made:
            return
        length = _GRIPPER_BOX[0]
        for path, rgba in zip(self.paths["grippers"], GRIPPER_RGBAS, strict=True):
            self.meshcat.SetObject(f"{path}/body", Box(*_GRIPPER_BOX), rgba)
            self.meshcat.SetTransform(
                f"{path}/body", RigidTransform([_GRIPPER_REACH - 0.5 * length, 0.0, 0.0])
            )
        self._grippers_made = True

    def make_table(self, xy: np.ndarray) -> None:
        """The table under the points `xy` (M, 2), with a margin."""
        lo, hi = xy.min(axis=0) - _TABLE_MARGIN, xy.max(axis=0) + _TABLE_MARGIN
        size = hi - lo
        path = self.paths["table"][0]
        self.meshcat.SetObject(path, Box(size[0], size[1], _TABLE_THICKNESS), TABLE_RGBA)
        center = 0.5 * (lo + hi)
        top = self.height - self.radius
        self.meshcat.SetTransform(
            path, RigidTransform([center[0], center[1], top - 0.5 * _TABLE_THICKNESS])
        )

    def make_dlo(self, lengths: np.ndarray) -> None:
        """The point spheres, once, and the DLO capsules whose segment length (m) is new or has
        strayed."""
        if not self._spheres_made:
            sphere = Sphere(_POINT_RADIUS * self.radius)
            for path in self.paths["points"]:
                self.meshcat.SetObject(path, sphere, POINT_RGBA)
            self._spheres_made = True
        drawn = self._segment_lengths
        stale = ~(np.abs(lengths - drawn) <= _LENGTH_TOLERANCE * drawn)  # NaN counts as stale.
        for i in np.flatnonzero(stale):
            capsule = Capsule(self.radius, max(float(lengths[i]), 1e-6))
            self.meshcat.SetObject(self.paths["segments"][i], capsule, DLO_RGBA)
            drawn[i] = lengths[i]

    def make_dashes(self, segment_length: float) -> None:
        """(Re)make the target dashes for segments of `segment_length` m, when it has strayed."""
        if abs(segment_length - self._dash_length) <= _LENGTH_TOLERANCE * self._dash_length:
            return
        radius = _DASH_RADIUS * self.radius
        # A capsule's length is its cylinder's; the caps add a radius at each end.
        capsule = Capsule(radius, max(_DASH_FRACTION * segment_length - 2.0 * radius, 1e-6))
        for path in self.paths["target"]:
            self.meshcat.SetObject(path, capsule, TARGET_RGBA)
        self._dash_length = segment_length

    def draw_desired(self, desired: np.ndarray) -> None:
        """The desired shape (N, 2) as a green line, if it changed."""
        if self._desired is not None and np.array_equal(desired, self._desired):
            return
        self.meshcat.SetLine(
            self.paths["desired"][0],
            self._line_vertices(desired, self._desired_z),
            _DESIRED_LINE_WIDTH,
            DESIRED_RGBA,
        )
        self._desired = np.array(desired)

    def draw_planned(self, shapes: np.ndarray) -> None:
        """The intermediary shapes of the plan (K, N, 2) as thin lines, if the plan changed."""
        if self._planned is not None and np.array_equal(shapes, self._planned):
            return
        paths = [f"{self._planned_root}/{k}" for k in range(len(shapes) - 1)]
        for path, shape in zip(paths, shapes[:-1], strict=True):
            self.meshcat.SetLine(
                path, self._line_vertices(shape, self._planned_z), _PLANNED_LINE_WIDTH, PLANNED_RGBA
            )
        for path in self.paths["planned"][len(paths) :]:
            self.meshcat.Delete(path)
        self.paths["planned"] = paths
        self._planned = np.array(shapes)

    # Poses (SetTransform): every sample, into `sink` (Meshcat now, or an animation frame).

    def pose_dlo(self, points: np.ndarray, sink: TransformSink) -> None:
        """The DLO capsules and spheres at the points (N, 2)."""
        for path, transform in zip(
            self.paths["segments"], segment_transforms(points, self.height), strict=True
        ):
            sink(path, transform)
        positions = np.column_stack([points, np.full(len(points), self.height)])
        for path, position in zip(self.paths["points"], positions, strict=True):
            sink(path, RigidTransform(position))

    def pose_target(self, target: np.ndarray, sink: TransformSink) -> None:
        """The target dashes on the target shape (N, 2)."""
        for path, transform in zip(
            self.paths["target"], segment_transforms(target, self._dash_z), strict=True
        ):
            sink(path, transform)

    def pose_grippers(self, poses: np.ndarray, sink: TransformSink) -> None:
        """The gripper boxes at the poses [x1, y1, phi1, x2, y2, phi2]."""
        for path, (x, y, phi) in zip(
            self.paths["grippers"], np.reshape(poses, (2, 3)), strict=True
        ):
            sink(path, gripper_transform(x, y, phi, self.height))

    def _line_vertices(self, points: np.ndarray, z: float) -> np.ndarray:
        return np.asfortranarray(np.vstack([points.T, np.full(len(points), z)]))


def _segment_lengths(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(points, axis=-2), axis=-1)


class DloMeshcatVisualizer(LeafSystem):
    """Draws the DLO, its target, desired and planned shapes and the grippers in Meshcat.

    Every ``period`` seconds (offset 0), and on ForcedPublish, it poses the scene described in
    the module doc from its inputs. Objects are made on the first publish and only remade when
    their data changes (the desired and planned shapes, a stretched segment), so a publish is
    about 3N SetTransform calls. Transforms carry ``time_in_recording`` = the context time, so a
    run can be recorded with ``meshcat.StartRecording()`` ... ``meshcat.PublishRecording()``.
    What has been drawn is kept in the system (as Drake's own visualizers do): use one visualizer
    per Meshcat scene and run.

    .. pydrake_system::

        name: DloMeshcatVisualizer
        input_ports:
        - dlo_points
        - target_points
        - desired_points
        - gripper_poses
        - planned_shapes

    Ports: ``dlo_points``, ``target_points``, ``desired_points`` are [x1, y1, ...] in m (2N);
    ``gripper_poses`` is [x1, y1, phi1, x2, y2, phi2] in m and rad; ``planned_shapes``
    (abstract) is the (K, N, 2) array of planned shapes in m, the last being the desired one. An
    unconnected input is not drawn.

    Args:
        meshcat: the Meshcat to draw in.
        num_points: N, the number of DLO points.
        period: the publish period in s.
        dlo_radius: the tube's radius in m.
        prefix: the scene path the view lives under (relative to /drake).
        height: z of the planar points in m.
        look_down: on the first publish, point the camera down at the shapes (`look_down_at`).
        table: on the first publish, draw a table under the shapes.
    """

    def __init__(
        self,
        meshcat: Meshcat,
        *,
        num_points: int,
        period: float,
        dlo_radius: float = 0.0035,
        prefix: str = "dlo",
        height: float = 0.0,
        look_down: bool = True,
        table: bool = True,
    ):
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"period must be positive, got {period}")
        self._meshcat = meshcat
        self._scene = _Scene(meshcat, num_points, prefix, dlo_radius, height)
        self._look_down = look_down
        self._table = table
        self._framed = False  # Whether the first publish has framed the shapes.
        size = 2 * num_points
        self._points_port = self.DeclareVectorInputPort("dlo_points", size)
        self._target_port = self.DeclareVectorInputPort("target_points", size)
        self._desired_port = self.DeclareVectorInputPort("desired_points", size)
        self._poses_port = self.DeclareVectorInputPort("gripper_poses", 6)
        self._planned_port = self.DeclareAbstractInputPort(
            "planned_shapes", AbstractValue.Make(np.zeros((1, num_points, 2)))
        )
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    @property
    def paths(self) -> dict[str, list[str]]:
        """The Meshcat paths of the scene by role ("segments", "points", "target", "desired",
        "planned", "grippers", "table"), relative to /drake; "planned" lists those drawn so
        far. A path exists once its input has been published (the table: on the first publish
        with any input; the grippers' boxes are at ``<path>/body``)."""
        return {role: list(paths) for role, paths in self._scene.paths.items()}

    def _publish(self, context: Context) -> None:
        scene = self._scene
        time = context.get_time()

        def sink(path: str, transform: RigidTransform) -> None:
            self._meshcat.SetTransform(path, transform, time_in_recording=time)

        if self._planned_port.HasValue(context):
            shapes = np.asarray(self._planned_port.Eval(context), dtype=float)
            if shapes.ndim == 3 and len(shapes) > 0:
                scene.draw_planned(shapes)
        if self._desired_port.HasValue(context):
            scene.draw_desired(self._desired_port.Eval(context).reshape(-1, 2))
        if not self._framed:
            self._framed = True
            self._frame(context)
        if self._points_port.HasValue(context):
            points = self._points_port.Eval(context).reshape(-1, 2)
            scene.make_dlo(_segment_lengths(points))
            scene.pose_dlo(points, sink)
        if self._target_port.HasValue(context):
            target = self._target_port.Eval(context).reshape(-1, 2)
            scene.make_dashes(float(np.mean(_segment_lengths(target))))
            scene.pose_target(target, sink)
        if self._poses_port.HasValue(context):
            scene.make_grippers()
            scene.pose_grippers(self._poses_port.Eval(context), sink)

    def _frame(self, context: Context) -> None:
        """The table and camera around the shapes the inputs hold."""
        shown = [
            port.Eval(context).reshape(-1, 2)
            for port in (self._points_port, self._target_port, self._desired_port)
            if port.HasValue(context)
        ]
        if self._planned_port.HasValue(context):
            shown.append(np.asarray(self._planned_port.Eval(context), dtype=float).reshape(-1, 2))
        if not shown:
            return
        xy = np.vstack(shown)
        if self._table:
            self._scene.make_table(xy)
        if self._look_down:
            look_down_at(self._meshcat, xy, height=self._scene.height)


def replay_html(
    record: RunRecord,
    path,
    *,
    meshcat: Meshcat | None = None,
    frame_rate: float = 10.0,
    dlo_radius: float = 0.0035,
    prefix: str = "dlo",
    height: float = 0.0,
) -> Path:
    """Write a self-contained HTML replay of a recorded run (opens in a browser, no server).

    Builds the `DloMeshcatVisualizer` scene, then a Meshcat animation with one frame per
    recorded sample (frame i shows sample i, played at ``frame_rate`` frames per second; it
    autoplays once and stays on the last frame; Meshcat's controls have its time slider). The
    static scene shows the first sample, on a table, and the camera looks down at it. The DLO
    capsules take each segment's median length over the run.

    Args:
        record: the run.
        path: the HTML file to write (its directory must exist).
        meshcat: the Meshcat to build the scene in; anything already in it is part of the file,
            and its animation is replaced. None: a new one (bound to an ephemeral local port).
        frame_rate: playback frames (samples) per second.
        dlo_radius, prefix, height: as for `DloMeshcatVisualizer`.

    Returns:
        ``path`` as a Path.

    Raises:
        ValueError: the record holds no sample, or its arrays disagree in shape.
    """
    if not frame_rate > 0.0:
        raise ValueError(f"frame_rate must be positive, got {frame_rate}")
    points = np.asarray(record.points, dtype=float)
    targets = np.asarray(record.targets, dtype=float)
    poses = np.asarray(record.gripper_poses, dtype=float)
    shapes = np.asarray(record.planned_shapes, dtype=float)
    desired = np.asarray(record.desired, dtype=float)
    if points.ndim != 3 or points.shape[0] == 0 or points.shape[2] != 2:
        raise ValueError(f"record.points must be (T, N, 2) with T >= 1, got {points.shape}")
    num_samples, num_points = points.shape[:2]
    for name, array, shape in (
        ("targets", targets, points.shape),
        ("gripper_poses", poses, (num_samples, 6)),
        ("desired", desired, (num_points, 2)),
    ):
        if array.shape != shape:
            raise ValueError(f"record.{name} must be {shape}, got {array.shape}")
    if shapes.ndim != 3 or shapes.shape[1:] != (num_points, 2) or len(shapes) == 0:
        raise ValueError(
            f"record.planned_shapes must be (K, {num_points}, 2), K >= 1, got {shapes.shape}"
        )
    if meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0, show_stats_plot=False))
    scene = _Scene(meshcat, num_points, prefix, dlo_radius, height)
    scene.make_dlo(np.median(_segment_lengths(points), axis=0))
    scene.make_grippers()
    scene.make_dashes(float(np.median(_segment_lengths(targets))))
    scene.draw_planned(shapes)
    scene.draw_desired(desired)

    def pose(index: int, sink: TransformSink) -> None:
        scene.pose_dlo(points[index], sink)
        scene.pose_target(targets[index], sink)
        scene.pose_grippers(poses[index], sink)

    pose(0, meshcat.SetTransform)
    animation = MeshcatAnimation(frame_rate)
    for index in range(num_samples):
        # Integer frames: Meshcat's time_in_recording would floor t * fps, which can drop a frame.
        pose(index, lambda path_, transform, i=index: animation.SetTransform(i, path_, transform))
    meshcat.SetAnimation(animation)
    xy = np.vstack([points.reshape(-1, 2), targets.reshape(-1, 2), shapes.reshape(-1, 2)])
    scene.make_table(xy)
    look_down_at(meshcat, xy, height=height)
    path = Path(path)
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    return path
