"""`ArmLogger`: the Drake system that adds the arms to a run log (topics in
`dlo_drake.io.mcap_schemas`): each arm's joints, the links' poses and geometry for Foxglove's
3D panel (with the world's fixed geometry: the table, the arms' mounting), the safety events
and the LCM links' counts.

It samples on its own clock (``ARM_LOG_PERIOD``, faster than the control ticks the per-tick
`McapLogger` samples at) and writes through the same `RunLogWriter`. The links are placed by
forward kinematics of the arms' model (loaded from the scenario's directives) at the measured
joint positions, so the simulated and the real arms are drawn the same way.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Capsule, Cylinder, Rgba, SceneGraph, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from dlo_drake.io.arm_scene import LinkGeometry, LinkShape, LinkTransformsEncoder, quaternions_wxyz
from dlo_drake.io.mcap_schemas import ARM_LOG_PERIOD
from dlo_drake.io.mcap_writer import RunLogWriter
from dlo_drake.plants.arm_rig import load_directives

__all__ = ["ArmLogger", "arm_link_geometry", "world_fixed_geometry"]

LINK_COUNTS_PERIOD = 1.0  # s: /lcm/links once a second.
_GREY = Rgba(0.75, 0.75, 0.78, 1.0)


def _pose_row(transform) -> np.ndarray:
    """[x, y, z, qw, qx, qy, qz] of a RigidTransform."""
    quaternion = transform.rotation().ToQuaternion()
    return np.concatenate([transform.translation(), quaternion.wxyz()])


def _shapes(shape, pose_row: np.ndarray, rgba) -> list[LinkShape]:
    """A Drake shape as the primitives Foxglove draws (a capsule as a cylinder and two
    spheres); other shapes (meshes) are left out."""
    colour = (rgba.r(), rgba.g(), rgba.b(), rgba.a())
    translation, rotation = tuple(pose_row[:3]), tuple(pose_row[3:])
    if isinstance(shape, Cylinder | Capsule):
        d, length = 2 * shape.radius(), shape.length()
        result = [LinkShape("cylinder", (d, d, length), translation, rotation, colour)]
        if isinstance(shape, Capsule):
            axis = _rotate(pose_row[3:], np.array([0.0, 0.0, 0.5 * length]))
            for sign in (1.0, -1.0):
                centre = tuple(pose_row[:3] + sign * axis)
                result.append(LinkShape("sphere", (d, d, d), centre, rotation, colour))
        return result
    if isinstance(shape, Sphere):
        d = 2 * shape.radius()
        return [LinkShape("sphere", (d, d, d), translation, rotation, colour)]
    if isinstance(shape, Box):
        size = (shape.width(), shape.depth(), shape.height())
        return [LinkShape("box", size, translation, rotation, colour)]
    return []


def _rotate(wxyz: np.ndarray, vector: np.ndarray) -> np.ndarray:
    w, u = wxyz[0], np.asarray(wxyz[1:])
    return vector + 2.0 * np.cross(u, np.cross(u, vector) + w * vector)


def arm_link_geometry(
    plant: MultibodyPlant, scene_graph: SceneGraph, bodies: list
) -> list[LinkGeometry]:
    """Each body's illustration geometry in its own frame (frame id ``<model>::<body>``)."""
    inspector = scene_graph.model_inspector()
    return [
        LinkGeometry(_frame_id(plant, body), _body_shapes(plant, inspector, body))
        for body in bodies
    ]


def world_fixed_geometry(
    plant: MultibodyPlant, scene_graph: SceneGraph, bodies: list
) -> list[LinkGeometry]:
    """The illustration geometry of bodies welded to the world (`plant` finalized), in frame
    ``world``: an entity ``<model>::<body>`` per body that has any."""
    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()  # A welded body's pose does not depend on it.
    fixed = []
    for body in bodies:
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        shapes = _body_shapes(plant, inspector, body, X_WB)
        if shapes:
            fixed.append(LinkGeometry("world", shapes, entity_id=_frame_id(plant, body)))
    return fixed


def _body_shapes(
    plant: MultibodyPlant, inspector, body, X_FB: RigidTransform | None = None
) -> tuple[LinkShape, ...]:
    """A body's illustration geometry as primitives in frame F (X_FB; the body's own frame
    when None)."""
    shapes = []
    for geometry in plant.GetVisualGeometriesForBody(body):
        properties = inspector.GetIllustrationProperties(geometry)
        rgba = (
            properties.GetPropertyOrDefault("phong", "diffuse", _GREY)
            if properties is not None
            else _GREY
        )
        X_BG = inspector.GetPoseInFrame(geometry)
        pose = _pose_row(X_BG if X_FB is None else X_FB @ X_BG)
        shapes += _shapes(inspector.GetShape(geometry), pose, rgba)
    return tuple(shapes)


def _frame_id(plant: MultibodyPlant, body) -> str:
    return f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"


class ArmLogger(LeafSystem):
    """Logs the arms into a run log every ``period`` s of simulation time from t = 0.

    .. pydrake_system::

        name: ArmLogger
        input_ports:
        - <arm>.joints
        - safety_events_<i>
        - <channel>.counts

    Ports: ``<arm>.joints`` (35) per arm (the arm's model instance name, e.g.
    ``iiwa_left.joints``): position measured and commanded, velocity estimated, torque
    measured and external, 7 each (rad, rad/s, N m); ``safety_events_<i>`` (abstract) tuples of
    dlo_drake.hardware.safety.SafetyTally; ``<channel>.counts`` [used, ignored] per LCM link,
    written once a second.

    The links' geometry, the world's fixed geometry (the bodies of the directives welded to the
    world, but the arms': the table, the gantry) and the arms' joint limits are written at
    construction.

    Args:
        writer: the run's log (its McapLogger's writer).
        directives: the model directives of the arms (path or package:// URL).
        arm_names: the arms' model instance names.
        num_safety_sources: how many ``safety_events_<i>`` inputs.
        link_channels: the LCM channels with a ``<channel>.counts`` input.
        period: the sampling period, s.
    """

    def __init__(
        self,
        writer: RunLogWriter,
        directives: str,
        arm_names: list[str],
        *,
        num_safety_sources: int = 0,
        link_channels: tuple[str, ...] = (),
        period: float = ARM_LOG_PERIOD,
    ):
        super().__init__()
        self._writer = writer
        self._plant = MultibodyPlant(0.0)
        scene_graph = SceneGraph()
        self._plant.RegisterAsSourceForSceneGraph(scene_graph)
        load_directives(self._plant, directives)
        plant = self._plant
        self._instances = [plant.GetModelInstanceByName(name) for name in arm_names]
        self._bodies = self._moving_bodies_and_arms()
        self._frame_ids = [_frame_id(plant, body) for body in self._bodies]
        self._transforms = LinkTransformsEncoder(self._frame_ids)
        self._plant_context = plant.CreateDefaultContext()
        self._joints = [self.DeclareVectorInputPort(f"{name}.joints", 35) for name in arm_names]
        self._names = list(arm_names)
        self._safety = [
            self.DeclareAbstractInputPort(f"safety_events_{i}", AbstractValue.Make(()))
            for i in range(num_safety_sources)
        ]
        self._links = [
            (channel, self.DeclareVectorInputPort(f"{channel}.counts", 2))
            for channel in link_channels
        ]
        self._written: dict[tuple[str, str], int] = {}  # (source, kind) -> total written.
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        if link_channels:
            self.DeclarePeriodicPublishEvent(LINK_COUNTS_PERIOD, 0.0, self._publish_links)
        lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        speed = plant.GetVelocityUpperLimits()
        arms = {
            name: {
                "rate_hz": 1.0 / period,
                "position_lower": plant.GetPositionsFromArray(instance, lower),
                "position_upper": plant.GetPositionsFromArray(instance, upper),
                "velocity_limit": plant.GetVelocitiesFromArray(instance, speed),
            }
            for name, instance in zip(arm_names, self._instances, strict=True)
        }
        scene = arm_link_geometry(plant, scene_graph, self._bodies) + world_fixed_geometry(
            plant, scene_graph, self._world_fixed_bodies()
        )
        writer.write_arm_scene(0.0, scene, arms)

    @property
    def frame_ids(self) -> list[str]:
        """The links' frame ids, in the order of the transforms."""
        return list(self._frame_ids)

    def link_poses(self, positions: list[np.ndarray]) -> np.ndarray:
        """(L, 7) [x, y, z, qw, qx, qy, qz] of every link for the arms' joint positions (rad)."""
        for instance, q in zip(self._instances, positions, strict=True):
            self._plant.SetPositions(self._plant_context, instance, q)
        matrices = np.array(
            [
                self._plant.EvalBodyPoseInWorld(self._plant_context, body).GetAsMatrix34()
                for body in self._bodies
            ]
        )
        return np.concatenate([matrices[:, :, 3], quaternions_wxyz(matrices[:, :, :3])], axis=1)

    def _moving_bodies_and_arms(self) -> list:
        """Every body of the arms' instances, then the other bodies the arms carry (the
        tools): those not welded to the world."""
        plant = self._plant
        static = {body.index() for body in plant.GetBodiesWeldedTo(plant.world_body())}
        arms = [plant.get_body(i) for m in self._instances for i in plant.GetBodyIndices(m)]
        carried = [
            body
            for body in (plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies()))
            if body.index() not in static and body.model_instance() not in self._instances
        ]
        return arms + carried

    def _world_fixed_bodies(self) -> list:
        """The bodies welded to the world (the world itself included) but the arms'."""
        plant = self._plant
        return [
            body
            for body in plant.GetBodiesWeldedTo(plant.world_body())
            if body.model_instance() not in self._instances
        ]

    def _publish(self, context):
        time_s = context.get_time()
        joints = {
            name: port.Eval(context) for name, port in zip(self._names, self._joints, strict=True)
        }
        measured = [values[:7] for values in joints.values()]
        poses = self.link_poses(measured) if np.all(np.isfinite(measured)) else None
        if poses is not None:
            self._writer.write_arm_sample(time_s, joints, self._transforms, poses)
        else:  # No kinematics without measured positions: the joints alone.
            self._writer.write_arm_sample(time_s, joints)
        self._writer.write_safety_events(self._new_events(context, time_s))

    def _new_events(self, context, time_s: float) -> list[dict]:
        """The safety events since the last sample, one per source and kind."""
        events = []
        for port in self._safety:
            for tally in port.Eval(context):
                key = (tally.source, tally.kind)
                written = self._written.get(key, 0)
                if tally.total > written:
                    events.append(
                        {
                            "time_s": tally.time_s if math.isfinite(tally.time_s) else time_s,
                            "source": tally.source,
                            "kind": tally.kind,
                            "count": tally.total - written,
                            "total": tally.total,
                            "reason": tally.reason,
                            "values": tally.values,
                        }
                    )
                    self._written[key] = tally.total
        return events

    def _publish_links(self, context):
        links = {}
        for channel, port in self._links:
            used, ignored = port.Eval(context)
            links[channel] = {"used": int(used), "ignored": int(ignored)}
        self._writer.write_lcm_links(context.get_time(), links)
