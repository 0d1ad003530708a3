"""The physical cable carried by the two arms (`plant: !IiwaSim {dlo: multibody}`).

The cable's chain of rigid capsule links (dlo_drake.plants.multibody_cable_model,
docs/method.md 5.1) is added to the arms' own MultibodyPlant: its first link leaves tool 1's
clamp frame, its last link is weld-constrained in tool 2's, the free links lie on the table top
under gravity with Coulomb friction (the table's contact material becomes the cable's), and
their visual capsules are what cameras see. The tools do not collide with the cable they hold.

The laid cable is settled once, before the station is built, in a plant of its own: the chain
between the two clamp frames fixed at the arms' initial clamp poses, on a table half-space; the
settled joint angles become the station plant's default positions, so the station starts with
the cable at rest. `ChainPoints` outputs the chain's feature points (its link ends at arc
lengths ``(n - 1) l_s``, projected on the table plane) from the plant's body poses.
"""

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from dlo_drake.dlo import DloParams
from dlo_drake.plants.arm_rig import ARMS
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.plants.multibody_cable_chain import feature_point_indices, laid_joint_angles
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.plants.multibody_cable_model import (
    SETTLE_CHECK,
    SETTLE_TOLERANCE,
    CableChain,
    add_cable_chain,
    add_cable_model_instances_rest,
    contact_properties,
    exclude_self_contact,
)

# The cable's colour, as the mass-spring tube's (dlo_drake.dlo_geometry): dark on a light table.
CABLE_RGBA = (0.1, 0.1, 0.12, 1.0)
# Mass of tool 2's jaw, the cable's last link held by the weld constraint, kg: a part of the
# tool (models/tools/dlo_tool.sdf, 0.15 kg), weightless as the chain's jaw always is.
_JAW_MASS = 0.05
# The table's model instance and body in the directives.
_TABLE = ("table", "table_top")


def clamp_frames(plant: MultibodyPlant) -> list:
    """The two tools' clamp frames of a plant loaded from the directives, gripper 1 first."""
    return [plant.GetFrameByName("clamp", plant.GetModelInstanceByName(tool)) for _, tool in ARMS]


def add_arms_cable(plant: MultibodyPlant, config: MultibodyCable, params: DloParams) -> CableChain:
    """Add the cable's chain between the two tools' clamp frames to the arms' plant (loaded from
    the directives, not finalized); the visual capsules have `CABLE_RGBA`.

    Call `finish_arms_cable` after `plant.Finalize()`."""
    start, end = clamp_frames(plant)
    return add_cable_chain(
        plant, config, params, start, end, jaw_mass=_JAW_MASS, color=np.array(CABLE_RGBA)
    )


def finish_arms_cable(
    plant: MultibodyPlant, scene_graph: SceneGraph, config: MultibodyCable, chain: CableChain
) -> None:
    """Give the table the cable's contact material (stiffness, dissipation, friction), exclude
    the cable's self-contact and its contact with the tools holding it."""
    table = plant.GetBodyByName(_TABLE[1], plant.GetModelInstanceByName(_TABLE[0]))
    properties = contact_properties(config)
    for geometry in plant.GetCollisionGeometriesForBody(table):
        scene_graph.AssignRole(plant.get_source_id(), geometry, properties, RoleAssign.kReplace)
    exclude_self_contact(scene_graph, chain)
    tools = []
    for frame in (chain.start_frame, chain.end_frame):
        tools += plant.GetCollisionGeometriesForBody(frame.body())
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(
            GeometrySet(chain.collision), GeometrySet(tools)
        )
    )


def settle_arms_cable(
    config: MultibodyCable,
    params: DloParams,
    clamp_poses: list[RigidTransform],
    initial_points: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Lay the cable flat along a shape between two fixed clamp poses and let it settle on a
    table half-space (top at z = 0) at the cable's `time_step`, until no feature point moves
    more than `SETTLE_TOLERANCE` in `SETTLE_CHECK` s or `settle_time` passes.

    Args:
        config: the cable.
        params: the DLO.
        clamp_poses: X_WC of the two clamp frames (origin c_1 / c_N, x into the cable), m.
        initial_points: (N, 2) the shape to lay it in, m, consecutive points l_s apart.

    Returns:
        ``(angles, points)``: the chain joints' settled angles (rad, in `CableChain.chain_joints`
        order) and the settled feature points ((N, 2), m).

    Raises:
        EquilibriumError: the simulation failed or its state is not finite.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step, discrete_contact_approximation="sap", contact_model="point"
        ),
        builder,
    )
    start = plant.AddFrame(FixedOffsetFrame("clamp1", plant.world_frame(), clamp_poses[0]))
    # The weld constraint holds the jaw to a body welded to the world, not to the world itself.
    end = plant.AddRigidBody("clamp2", SpatialInertia.SolidSphereWithMass(1.0, 0.01))
    plant.WeldFrames(plant.world_frame(), end.body_frame(), clamp_poses[1])
    chain = add_cable_chain(plant, config, params, start, end.body_frame())
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "table", contact_properties(config)
    )
    plant.Finalize()
    exclude_self_contact(scene_graph, chain)
    add_cable_model_instances_rest(builder, plant, chain)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    yaw = laid_joint_angles(initial_points, config.links_per_segment)
    for joint, angle in zip(chain.chain_joints, yaw, strict=False):
        joint.set_angle(context, angle)
    indices = feature_point_indices(params.num_points, config.links_per_segment)

    def points():
        return chain_vertices(chain, lambda body: plant.EvalBodyPoseInWorld(context, body))[
            indices, :2
        ]

    last, time = points(), 0.0
    while time < config.settle_time:
        time = min(time + SETTLE_CHECK, config.settle_time)
        try:
            simulator.AdvanceTo(time)
        except RuntimeError as error:
            reason = str(error).split(". ")[0]
            raise EquilibriumError(f"settling the arms' cable failed: {reason}") from None
        if not np.all(np.isfinite(plant.GetPositionsAndVelocities(context))):
            raise EquilibriumError("settling the arms' cable failed: the state is not finite")
        now = points()
        moved, last = float(np.max(np.abs(now - last))), now
        if moved <= SETTLE_TOLERANCE:
            break
    angles = np.array([joint.get_angle(context) for joint in chain.chain_joints])
    return angles, last


def chain_vertices(chain: CableChain, body_pose) -> np.ndarray:
    """``(k (N - 1) + 1, 3)`` the chain's link ends in world, m, c_1 to c_N.

    Args:
        chain: the chain.
        body_pose: a body's pose in world, ``RigidBody -> RigidTransform``.
    """
    return np.array(
        [
            (body_pose(frame.body()) @ frame.GetFixedPoseInBodyFrame()).translation()
            for frame in chain.vertex_frames()
        ]
    )


def health_problem(
    vertices: np.ndarray, end: np.ndarray, params: DloParams, config: MultibodyCable
) -> str:
    """Why the chain's state is not physical, or '' if it is.

    Args:
        vertices: ``(K + 1, 3)`` the chain's link ends, c_1 to c_N (tool 2's clamp point), m.
        end: (3,) the chain's end, the far end of its last link, m.
        params: the DLO.
        config: the cable's settings (``max_stretch``).
    """
    if not (np.all(np.isfinite(vertices)) and np.all(np.isfinite(end))):
        return "the state is not finite (NaN or inf)"
    gap = float(np.linalg.norm(end - vertices[-1]))
    if not gap <= config.max_stretch * params.length:
        return (
            f"the cable's end is {gap * 1e3:.1f} mm off its tool, more than max_stretch "
            f"{config.max_stretch:g} L (the cable was pulled apart)"
        )
    lowest = float(np.min(vertices[:, 2]))
    if lowest < -0.5 * params.diameter:
        return f"the cable fell through the table (z = {lowest * 1e3:.1f} mm)"
    return ""


class ChainPoints(LeafSystem):
    """The cable's feature points from the plant's body poses.

    .. pydrake_system::

        name: ChainPoints
        input_ports:
        - body_poses
        output_ports:
        - dlo_points
        - vertices

    ``dlo_points`` (2N) [x1, y1, ...] in m: the chain's link ends at arc lengths
    ``(n - 1) l_s`` projected on the table plane (c_1 and c_N the clamp points); ``vertices``
    (3 (k (N - 1) + 1)) every link end in world, [x, y, z, ...] in m.

    Evaluating either raises `EquilibriumError` (the run's plant_failed) when the state is not
    physical: not finite, the chain's end more than ``max_stretch`` L off tool 2's clamp point
    (the cable was pulled apart) or a link end below ``-d / 2`` (it fell through the table).

    Args:
        plant: the finalized plant holding `chain`.
        chain: the cable's chain.
        params: the DLO.
        config: the cable's settings.
    """

    def __init__(
        self, plant: MultibodyPlant, chain: CableChain, params: DloParams, config: MultibodyCable
    ):
        super().__init__()
        self._chain = chain
        self._params = params
        self._config = config
        num_points = params.num_points
        self._indices = feature_point_indices(num_points, config.links_per_segment)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        count = len(chain.vertex_frames())
        self._vertices = self.DeclareVectorOutputPort(
            "vertices", 3 * count, self._calc_vertices, prerequisites_of_calc={self._poses.ticket()}
        )
        self.DeclareVectorOutputPort(
            "dlo_points",
            2 * num_points,
            self._calc_points,
            prerequisites_of_calc={self._vertices.cache_entry().ticket()},
        )

    @property
    def chain(self) -> CableChain:
        """The chain whose points it outputs."""
        return self._chain

    def _calc_vertices(self, context, output):
        poses = self._poses.Eval(context)
        vertices = chain_vertices(self._chain, lambda body: poses[int(body.index())])
        jaw = poses[int(self._chain.last_clamp.index())]
        end = jaw @ np.array([2.0 * self._chain.half_length, 0.0, 0.0])
        problem = health_problem(vertices, end, self._params, self._config)
        if problem:
            raise EquilibriumError(
                f"the arms' cable failed at t = {context.get_time():.3f} s: {problem}"
            )
        output.SetFromVector(vertices.reshape(-1))

    def _calc_points(self, context, output):
        vertices = self._vertices.Eval(context).reshape(-1, 3)
        output.SetFromVector(vertices[self._indices, :2].reshape(-1))


class ChainClampLoads(LeafSystem):
    """The cable's wrenches on the two clamps, from the plant's joint reaction forces.

    Tool 1 carries the chain's first yaw joint: the cable pulls on it with minus the joint's
    reaction on its child link. Tool 2 holds the jaw (the last link) by the weld constraint; the
    weightless, light jaw passes on what the last yaw joint's reaction puts on it.

    .. pydrake_system::

        name: ChainClampLoads
        input_ports:
        - body_poses
        - reaction_forces
        output_ports:
        - cable_wrenches

    ``cable_wrenches`` (12): ``[tau_x, tau_y, tau_z, f_x, f_y, f_z]`` on c_1's clamp then on
    c_N's, about the clamp points, world frame, N m and N.

    Args:
        plant: the finalized plant holding `chain`.
        chain: the cable's chain.
    """

    def __init__(self, plant: MultibodyPlant, chain: CableChain):
        super().__init__()
        yaw = [joint for joint in chain.chain_joints if joint.name().startswith("yaw")]
        # (joint index, its child body, sign of the load on the clamp, the clamp frame)
        self._ends = [
            (yaw[0].index(), yaw[0].child_body().index(), -1.0, chain.start_frame),
            (yaw[-1].index(), yaw[-1].child_body().index(), 1.0, chain.end_frame),
        ]
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._reactions = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("cable_wrenches", 12, self._calc)

    def _calc(self, context, output):
        poses = self._poses.Eval(context)
        reactions = self._reactions.Eval(context)
        wrenches = []
        for joint, child, sign, clamp in self._ends:
            X_WC = poses[int(child)]  # the child body's frame is the joint's child frame
            F = reactions[int(joint)]
            torque = sign * (X_WC.rotation() @ F.rotational())
            force = sign * (X_WC.rotation() @ F.translational())
            X_WF = poses[int(clamp.body().index())] @ clamp.GetFixedPoseInBodyFrame()
            torque = torque + np.cross(X_WC.translation() - X_WF.translation(), force)
            wrenches.append(np.concatenate([torque, force]))
        output.SetFromVector(np.concatenate(wrenches))
