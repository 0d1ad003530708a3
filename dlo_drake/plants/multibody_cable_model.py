"""The MultibodyPlant cable: a chain of rigid capsule links on a table, held by two tools.

Builds the physics Diagram (MultibodyPlant with discrete SAP contact + SceneGraph + the tools'
reference) that `dlo_drake.plants.multibody_cable.MultibodyCablePlant` steps one control period
at a time. Chain geometry and mechanics: `dlo_drake.plants.multibody_cable_chain`; equations:
docs/method.md, "5.1 The MultibodyPlant cable".

Bodies and joints (frames: x along the cable, z up; table top at z = 0, the cable's centreline
at z = d/2):

- each tool: world -> prismatic x -> prismatic y -> revolute z (the tool, x axis along the
  heading phi into the cable), every joint driven by an implicit PD actuator towards the
  commanded planar pose; tool 1 carries the cable's first link (clamped, from c_1 along phi_1);
- the chain: a yaw joint at the clamped link's end, then per free link a first half body, a
  pitch joint at its middle and a second half body, a yaw joint at its end; the last yaw joint
  carries the cable's last link, which a weld constraint holds in tool 2 (ending at c_N);
- every chain joint is a bending spring and damper, modelled as an implicit PD actuator with
  gains ``(k_b, tau k_b)`` and desired state zero (stable at any time step);
- the first half of each link (or both halves: ``contacts_per_link``) has a capsule that touches
  the table (a half-space) with point contact and Coulomb friction; the cable's own capsules do
  not collide with each other.
"""

import dataclasses

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    Capsule,
    CollisionFilterDeclaration,
    GeometryInstance,
    GeometrySet,
    HalfSpace,
    MakePhongIllustrationProperties,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    DiscreteContactApproximation,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    RevoluteSpring,
    RigidBody,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DloParams
from dlo_drake.dlo_geometry import perception_properties
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.plants.multibody_cable_chain import (
    bending_stiffness,
    cylinder_inertia,
    cylinder_mass,
    feature_point_indices,
    laid_joint_angles,
    link_length,
    num_links,
)
from dlo_drake.plants.multibody_cable_config import MultibodyCable

# Mass of each of a tool's three bodies (two carriages and the tool), kg, and the tool's
# rotational inertia about z, kg m^2: a light end effector.
_TOOL_MASS = 0.5
_TOOL_INERTIA = 1e-3
# The tools' PD tracking: natural frequency (rad/s) and damping ratio of a tool body on its gains.
_TOOL_FREQUENCY = 1000.0
_TOOL_DAMPING_RATIO = 1.0
# The laid cable has settled when no feature point moved more than this over `SETTLE_CHECK`, m.
SETTLE_TOLERANCE = 1e-5
SETTLE_CHECK = 0.1  # s
# Relaxation time of SAP's contact dissipation, s.
_CONTACT_RELAXATION_TIME = 0.01


class ToolReference(LeafSystem):
    """The tools' desired joint state: ``q_d = p0 + v (t - t0)``, ``v_d = v``.

    Its numeric parameter ``[p0 (6), v (6), t0]`` is set once per control period: the desired
    planar poses at the period's start (m, rad), the held velocity (m/s, rad/s) and the start
    time (s).

    .. pydrake_system::

        name: ToolReference
        output_ports:
        - desired_state

    ``desired_state`` (12): ``[x1, y1, phi1, x2, y2, phi2]`` then their rates.
    """

    def __init__(self, initial_poses: np.ndarray):
        super().__init__()
        value = np.concatenate([np.asarray(initial_poses, dtype=float), np.zeros(7)])
        self._index = self.DeclareNumericParameter(BasicVector(value))
        self.DeclareVectorOutputPort("desired_state", 12, self._calc)

    def set_ramp(self, context, poses: np.ndarray, velocity: np.ndarray, start: float) -> None:
        """Hold ``velocity`` from ``poses`` at time ``start`` on."""
        context.get_mutable_numeric_parameter(self._index).SetFromVector(
            np.concatenate([poses, velocity, [start]])
        )

    def _calc(self, context, output):
        p = context.get_numeric_parameter(self._index).get_value()
        velocity = p[6:12]
        output.SetFromVector(
            np.concatenate([p[:6] + velocity * (context.get_time() - p[12]), velocity])
        )


@dataclasses.dataclass
class CableModel:
    """The built physics Diagram and what the plant reads from it."""

    diagram: Diagram  # plant, scene_graph, reference
    plant: MultibodyPlant
    reference: ToolReference
    tool_joints: list  # [x1, y1, yaw1, x2, y2, yaw2] joints
    tool_bodies: list  # [tool 1, tool 2]
    first_halves: list  # the M free links' first halves (origins at the link junctions)
    half_links: list  # the 2 M half-link bodies from tool 1 to tool 2
    chain_joints: list  # yaw joints (M + 1) then pitch joints (M)
    last_clamp: RigidBody  # tool 2's jaw: the cable's last link, clamped, ending at c_N
    params: DloParams
    config: MultibodyCable
    feature_indices: np.ndarray  # feature points among the chain's vertices
    half_length: float  # h = l / 2, m

    def laid_positions(self, points: np.ndarray) -> np.ndarray:
        """The plant's generalized positions that lay the cable flat in a shape ((N, 2), m)."""
        context = self.plant.CreateDefaultContext()
        for joint, value in zip(self.tool_joints, gripper_poses_from_points(points), strict=True):
            if isinstance(joint, PrismaticJoint):
                joint.set_translation(context, value)
            else:
                joint.set_angle(context, value)
        yaw = laid_joint_angles(points, self.config.links_per_segment)
        for joint, angle in zip(self.chain_joints, yaw, strict=False):
            joint.set_angle(context, angle)
        return self.plant.GetPositions(context)

    def vertices(self, plant_context) -> np.ndarray:
        """``(k (N - 1) + 1, 3)`` the chain's link ends in world, m, from c_1 to c_N (the clamp
        point of tool 2)."""
        pose = self.plant.EvalBodyPoseInWorld
        bodies = [self.tool_bodies[0], *self.first_halves, self.last_clamp, self.tool_bodies[1]]
        points = [pose(plant_context, body).translation() for body in bodies]
        return np.array(points)

    def centreline(self, plant_context) -> np.ndarray:
        """``(2 M + 3, 3)`` the chain's centreline in world, m: c_1, every half link's start
        (link ends and middles), then c_N."""
        pose = self.plant.EvalBodyPoseInWorld
        bodies = [self.tool_bodies[0], *self.half_links, self.last_clamp, self.tool_bodies[1]]
        return np.array([pose(plant_context, body).translation() for body in bodies])

    def clamp_gap(self, plant_context) -> float:
        """Distance (m) between the chain's end and tool 2's clamp point: the weld's stretch."""
        end = self.plant.EvalBodyPoseInWorld(plant_context, self.last_clamp) @ np.array(
            [2.0 * self.half_length, 0.0, 0.0]
        )
        tool = self.plant.EvalBodyPoseInWorld(plant_context, self.tool_bodies[1]).translation()
        return float(np.linalg.norm(end - tool))

    def feature_points(self, plant_context) -> np.ndarray:
        """``(N, 2)`` the feature points (m): the chain's vertices at arc lengths n l_s."""
        return self.vertices(plant_context)[self.feature_indices, :2]

    def gripper_poses(self, plant_context) -> np.ndarray:
        """(6,) the tools' measured planar poses ``[x1, y1, phi1, x2, y2, phi2]``, m and rad."""
        return np.array(
            [
                j.get_translation(plant_context)
                if isinstance(j, PrismaticJoint)
                else j.get_angle(plant_context)
                for j in self.tool_joints
            ]
        )


def _capsule_body(plant, name, instance, diameter, length, density):
    """A half-link body: a solid cylinder from its frame's origin along x."""
    mass = cylinder_mass(diameter, length, density)
    moments = cylinder_inertia(mass, diameter, length)
    inertia = SpatialInertia(
        mass,
        [length / 2.0, 0.0, 0.0],
        UnitInertia(*(moments / mass)).ShiftFromCenterOfMass([-length / 2.0, 0.0, 0.0]),
    )
    return plant.AddRigidBody(name, instance, inertia)


def _x_axis_capsule(length: float) -> RigidTransform:
    """Pose of a capsule (axis z in Drake) that spans [0, length] along the body's x."""
    return RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2.0), [length / 2.0, 0.0, 0.0])


@dataclasses.dataclass
class CableChain:
    """The cable's chain of links added to a MultibodyPlant by `add_cable_chain`."""

    instance: object  # the free links' model instance
    jaw_instance: object  # the last clamped link's model instance (no gravity)
    first_halves: list  # the M free links' first halves (origins at the link junctions)
    half_links: list  # the 2 M half-link bodies from the start clamp to the end clamp
    chain_joints: list  # yaw joints (M + 1) then pitch joints (M)
    last_clamp: RigidBody  # the end clamp's jaw: the cable's last link, ending at c_N
    collision: list  # the free links' contact GeometryIds
    start_frame: object  # c_1's frame: origin c_1, x along the heading into the cable
    end_frame: object  # c_N's frame on the end clamp's body
    half_length: float  # h = l / 2, m

    def vertex_frames(self) -> list:
        """The frames whose origins are the chain's link ends, c_1 to c_N."""
        return (
            [self.start_frame]
            + [body.body_frame() for body in self.first_halves]
            + [self.last_clamp.body_frame(), self.end_frame]
        )


def add_cable_chain(
    plant: MultibodyPlant,
    config: MultibodyCable,
    params: DloParams,
    start_frame,
    end_frame,
    *,
    jaw_mass: float = _TOOL_MASS,
    explicit_springs: bool = False,
    color=None,
) -> CableChain:
    """Add the cable's chain between two clamp frames to a plant that is not finalized.

    The first clamped link is part of `start_frame`'s body: it leaves c_1 (the frame's origin)
    along the frame's x. The last clamped link, a weightless jaw of `jaw_mass` (kg), is held at
    `end_frame` (origin c_N, x pointing into the cable) by a SAP weld constraint. The free links
    between carry the contact capsules (see the module docstring); the caller registers the
    table and, after `Finalize`, excludes `collision` from colliding within itself.

    Args:
        config: a validated `MultibodyCable`.
        params: the DLO (L, d, E, N).
        start_frame: c_1's clamp frame.
        end_frame: c_N's clamp frame.
        jaw_mass: the last clamped link's mass, kg.
        explicit_springs: bending as `RevoluteSpring` force elements and joint damping instead
            of implicit PD actuators (see `build_cable_model`).
        color: RGBA of the links' visual capsules (illustration and perception), or None for
            no visual geometry.
    """
    cable = plant.AddModelInstance("cable")
    jaw = plant.AddModelInstance("cable_jaw")
    d, rho = params.diameter, config.density
    k = config.links_per_segment
    m_links = num_links(params, k)
    half = link_length(params, k) / 2.0
    kb = bending_stiffness(params, k)
    cable_gains = PdControllerGains(p=kb, d=config.damping_time * kb)

    first_halves, half_links, yaw_joints, pitch_joints, collision = [], [], [], [], []
    z_axis, y_axis = [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]
    parent = plant.AddFrame(
        _fixed_frame("link_end_clamped", start_frame, RigidTransform([2 * half, 0, 0]))
    )
    for i in range(m_links):
        first, second = (_capsule_body(plant, f"link{i}_{p}", cable, d, half, rho) for p in "ab")
        yaw_joints.append(
            plant.AddJoint(RevoluteJoint(f"yaw{i}", parent, first.body_frame(), z_axis))
        )
        middle = plant.AddFrame(
            _fixed_frame(f"link{i}_middle", first.body_frame(), RigidTransform([half, 0, 0]))
        )
        pitch_joints.append(
            plant.AddJoint(RevoluteJoint(f"pitch{i}", middle, second.body_frame(), y_axis))
        )
        for body in (first, second)[: config.contacts_per_link]:
            collision.append(_register_collision(plant, body, d, half, config))
        first_halves.append(first)
        half_links += [first, second]
        parent = plant.AddFrame(
            _fixed_frame(f"link{i}_end", second.body_frame(), RigidTransform([half, 0, 0]))
        )
    last_clamp = plant.AddRigidBody("jaw", jaw, _tool_inertia(jaw_mass))
    yaw_joints.append(
        plant.AddJoint(RevoluteJoint(f"yaw{m_links}", parent, last_clamp.body_frame(), z_axis))
    )
    for joint in yaw_joints + pitch_joints:
        if explicit_springs:
            plant.AddForceElement(RevoluteSpring(joint, 0.0, kb))
            joint.set_default_damping(config.damping_time * kb)
        else:
            plant.AddJointActuator(joint.name(), joint).set_controller_gains(cable_gains)
    plant.AddWeldConstraint(
        last_clamp,
        RigidTransform(RotationMatrix.MakeZRotation(np.pi), [2.0 * half, 0.0, 0.0]),
        end_frame.body(),
        end_frame.GetFixedPoseInBodyFrame(),
    )
    if color is not None:
        _register_visuals(plant, start_frame, half_links, last_clamp, d, half, color)
    # The jaw's mass is the clamp's, which carries its own weight.
    plant.set_gravity_enabled(jaw, False)
    return CableChain(
        instance=cable,
        jaw_instance=jaw,
        first_halves=first_halves,
        half_links=half_links,
        chain_joints=yaw_joints + pitch_joints,
        last_clamp=last_clamp,
        collision=collision,
        start_frame=start_frame,
        end_frame=end_frame,
        half_length=half,
    )


def _register_visuals(plant, start_frame, half_links, last_clamp, d, half, color) -> None:
    """Visual capsules (illustration and perception) of radius d / 2 along every half link and
    both clamped links; the capsules' round ends overlap at the joints into one tube."""
    properties = perception_properties(color, label=1)
    start_pose = start_frame.GetFixedPoseInBodyFrame()
    pieces = [(start_frame.body(), start_pose @ _x_axis_capsule(2 * half), 2 * half, "clamp1")]
    pieces += [(body, _x_axis_capsule(half), half, body.name()) for body in half_links]
    pieces.append((last_clamp, _x_axis_capsule(2 * half), 2 * half, "clamp2"))
    for body, pose, length, name in pieces:
        instance = GeometryInstance(pose, Capsule(d / 2.0, length), f"cable_{name}_visual")
        instance.set_illustration_properties(MakePhongIllustrationProperties(np.array(color)))
        instance.set_perception_properties(properties)
        plant.RegisterVisualGeometry(body, instance)


def add_cable_model_instances_rest(builder: DiagramBuilder, plant, chain: CableChain) -> None:
    """Hold the chain's bending actuators' desired state at zero (their springs' rest)."""
    for instance in (chain.instance, chain.jaw_instance):
        if plant.num_actuators(instance):
            rest = builder.AddSystem(
                ConstantVectorSource(np.zeros(2 * plant.num_actuators(instance)))
            )
            builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(instance))


def exclude_self_contact(scene_graph, chain: CableChain) -> None:
    """The cable's capsules do not collide with each other (no self-contact)."""
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(chain.collision))
    )


def build_cable_model(
    config: MultibodyCable,
    params: DloParams,
    initial_poses: np.ndarray,
    *,
    explicit_springs: bool = False,
) -> CableModel:
    """Build the physics Diagram of the cable held by two tools.

    Args:
        config: a validated `MultibodyCable`.
        params: the DLO (L, d, E, N).
        initial_poses: (6,) the tools' planar poses the reference starts at, m and rad.
        explicit_springs: model the bending stiffness as `RevoluteSpring` force elements and
            the damping as joint damping instead of implicit PD actuators (the alternative
            benchmarks/multibody_cost.py measures).
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step, discrete_contact_approximation="sap", contact_model="point"
        ),
        builder,
    )
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    tools = plant.AddModelInstance("tools")
    height = params.diameter / 2.0
    tool_joints, tool_bodies = [], []
    for side in (1, 2):
        joints, body = _add_tool(plant, tools, side, height)
        tool_joints += joints
        tool_bodies.append(body)
    chain = add_cable_chain(
        plant,
        config,
        params,
        tool_bodies[0].body_frame(),
        tool_bodies[1].body_frame(),
        explicit_springs=explicit_springs,
    )
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "table", contact_properties(config)
    )
    plant.Finalize()
    exclude_self_contact(scene_graph, chain)

    reference = builder.AddNamedSystem("reference", ToolReference(initial_poses))
    builder.Connect(reference.get_output_port(), plant.get_desired_state_input_port(tools))
    add_cable_model_instances_rest(builder, plant, chain)
    diagram = builder.Build()
    return CableModel(
        diagram=diagram,
        plant=plant,
        reference=reference,
        tool_joints=tool_joints,
        tool_bodies=tool_bodies,
        first_halves=chain.first_halves,
        half_links=chain.half_links,
        chain_joints=chain.chain_joints,
        last_clamp=chain.last_clamp,
        params=params,
        config=config,
        feature_indices=feature_point_indices(params.num_points, config.links_per_segment),
        half_length=chain.half_length,
    )


def _tool_inertia(mass: float = _TOOL_MASS) -> SpatialInertia:
    """A tool body's (and tool 2's jaw's) spatial inertia about its origin: `mass` (kg) with
    the tool's radius of gyration."""
    return SpatialInertia(mass, np.zeros(3), UnitInertia(*np.full(3, _TOOL_INERTIA / _TOOL_MASS)))


def _add_tool(plant, instance, side: int, height: float):
    """A planar tool at the cable's height: world -> prismatic x -> prismatic y -> revolute z,
    each joint PD-driven (`_TOOL_FREQUENCY`, `_TOOL_DAMPING_RATIO`). Returns the three joints
    and the tool body (its x axis along the heading into the cable)."""
    parent = plant.AddFrame(
        _fixed_frame(f"tool{side}_base", plant.world_frame(), RigidTransform([0.0, 0.0, height]))
    )
    joints = []
    for name, joint_type, axis, inertia in (
        ("x", PrismaticJoint, [1.0, 0.0, 0.0], _TOOL_MASS),
        ("y", PrismaticJoint, [0.0, 1.0, 0.0], _TOOL_MASS),
        ("yaw", RevoluteJoint, [0.0, 0.0, 1.0], _TOOL_INERTIA),
    ):
        body = plant.AddRigidBody(f"tool{side}_{name}", instance, _tool_inertia())
        joint = plant.AddJoint(joint_type(f"tool{side}_{name}", parent, body.body_frame(), axis))
        kp = inertia * _TOOL_FREQUENCY**2
        kd = 2.0 * _TOOL_DAMPING_RATIO * np.sqrt(kp * inertia)
        plant.AddJointActuator(joint.name(), joint).set_controller_gains(
            PdControllerGains(p=kp, d=kd)
        )
        joints.append(joint)
        parent = body.body_frame()
    return joints, body


def _fixed_frame(name, parent, pose):
    return FixedOffsetFrame(name, parent, pose)


def contact_properties(config: MultibodyCable) -> ProximityProperties:
    """Point-contact stiffness, SAP dissipation and Coulomb friction (static = dynamic)."""
    properties = ProximityProperties()
    AddContactMaterial(
        point_stiffness=config.contact_stiffness,
        friction=CoulombFriction(config.friction, config.friction),
        properties=properties,
    )
    properties.AddProperty("material", "relaxation_time", _CONTACT_RELAXATION_TIME)
    return properties


def _register_collision(plant, body, diameter: float, length: float, config: MultibodyCable):
    """A half link's contact capsule (radius d / 2, length h); returns its GeometryId."""
    return plant.RegisterCollisionGeometry(
        body,
        _x_axis_capsule(length),
        Capsule(diameter / 2.0, length),
        body.name(),
        contact_properties(config),
    )
