"""The MultibodyPlant cable as a plant of the control loop, with the mass-spring plant's ports.

`MultibodyCablePlant` steps the physics Diagram of `dlo_drake.plants.multibody_cable_model`
(rigid capsule links on a table under gravity, Coulomb friction, implicit bending springs, two
PD-driven tools) one control period at a time with its own Simulator; the whole physical state
lives in the plant's discrete state, so a context can be copied, reset or rerun as any other.
`add_multibody_cable` adds it to a DiagramBuilder. Equations: docs/method.md, "5.1 The
MultibodyPlant cable".
"""

import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from dlo_drake.dlo import DloParams
from dlo_drake.plants.mass_spring import EquilibriumError, gripper_poses_from_points
from dlo_drake.plants.multibody_cable_config import MultibodyCable, validate
from dlo_drake.plants.multibody_cable_model import (
    SETTLE_CHECK,
    SETTLE_TOLERANCE,
    CableModel,
    build_cable_model,
)


class MultibodyCablePlant(LeafSystem):
    """Two tools holding a cable simulated as rigid links in a MultibodyPlant.

    Every ``period`` seconds, at half a period after each control tick (as `MassSpringPlant`),
    the plant simulates one period of the physics: the tools' reference moves at the held
    gripper velocity (``r_d += v dt``, tracked by stiff implicit PD joints) and the cable
    follows, dragged over the table. So the controller at each tick sees the shape its last
    command produced. The cable starts laid flat in the initial shape and let settle.

    .. pydrake_system::

        name: MultibodyCablePlant
        input_ports:
        - gripper_velocity_command
        output_ports:
        - dlo_points
        - gripper_poses

    Ports: ``gripper_velocity_command`` (6) in m/s and rad/s; ``dlo_points`` [x1, y1, ...] in m
    (2N), the chain's points at arc lengths ``n l_s`` (c_1 and c_N the clamp points);
    ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m and rad, the tools' measured poses.

    Args:
        config: a validated `MultibodyCable`.
        params: the DLO (L, d, E, N).
        initial_points: the shape to lay the cable in, (N, 2) in m, consecutive points l_s apart;
            the tools take its clamp poses.
        period: the control period in s.
        explicit_springs: bending as explicit spring force elements (see `build_cable_model`).

    Raises:
        EquilibriumError: the physics failed while settling (see `step`).
    """

    def __init__(
        self,
        config: MultibodyCable,
        params: DloParams,
        initial_points: np.ndarray,
        period: float,
        *,
        explicit_springs: bool = False,
    ):
        super().__init__()
        points = np.asarray(initial_points, dtype=float)
        poses = gripper_poses_from_points(points)
        self._model = build_cable_model(config, params, poses, explicit_springs=explicit_springs)
        self._period = period
        self._simulator = Simulator(self._model.diagram)
        self._root = self._simulator.get_mutable_context()
        self._plant_context = self._model.plant.GetMyMutableContextFromRoot(self._root)
        self._reference_context = self._model.reference.GetMyMutableContextFromRoot(self._root)
        plant = self._model.plant
        plant.SetPositions(self._plant_context, self._model.laid_positions(points))
        self._simulator.Initialize()
        state = self._settle(poses)
        self._settled = self._model.feature_points(self._plant_context)
        self._command_port = self.DeclareVectorInputPort("gripper_velocity_command", 6)
        self._physics_index = self.DeclareDiscreteState(state)
        self._desired_index = self.DeclareDiscreteState(poses)
        self._poses_index = self.DeclareDiscreteState(
            self._model.gripper_poses(self._plant_context)
        )
        self._points_index = self.DeclareDiscreteState(self._settled.reshape(-1))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.5 * period, self._update)
        self.DeclareStateOutputPort("dlo_points", self._points_index)
        self.DeclareStateOutputPort("gripper_poses", self._poses_index)

    @property
    def model(self) -> CableModel:
        """The physics Diagram and its parts."""
        return self._model

    @property
    def physics_context(self):
        """The MultibodyPlant's context in the plant's own Simulator: the state the last
        settling or `step` reached (read it; the plant's discrete state is the record)."""
        return self._plant_context

    def settled_initial_points(self) -> np.ndarray:
        """(N, 2) the shape the laid cable settled to, in m."""
        return self._settled.copy()

    def _settle(self, poses: np.ndarray) -> np.ndarray:
        """Let the laid cable settle, the tools held still; returns the physical state."""
        config = self._model.config
        self._model.reference.set_ramp(self._reference_context, poses, np.zeros(6), 0.0)
        last = self._model.feature_points(self._plant_context)
        time = 0.0
        while time < config.settle_time:
            time = min(time + SETTLE_CHECK, config.settle_time)
            self._advance(time, "settling the laid cable")
            points = self._model.feature_points(self._plant_context)
            moved = float(np.max(np.abs(points - last)))
            last = points
            if moved <= SETTLE_TOLERANCE:
                break
        return self._model.plant.GetPositionsAndVelocities(self._plant_context)

    def step(self, state: np.ndarray, desired: np.ndarray, velocity: np.ndarray, start: float):
        """Simulate one period of the physics from a state.

        Args:
            state: the MultibodyPlant's positions and velocities.
            desired: (6,) the tools' desired planar poses at ``start``, m and rad.
            velocity: (6,) the held gripper velocity, m/s and rad/s.
            start: the time at the period's start, s.

        Returns:
            ``(state, points (N, 2) m, measured gripper poses (6,))`` at ``start + period``.

        Raises:
            EquilibriumError: the simulation failed: the contact solver failed, the state is not
                finite, the cable's end left its tool by more than ``max_stretch`` L (the cable
                was pulled apart) or a link fell through the table.
        """
        self._root.SetTime(start)
        self._model.plant.SetPositionsAndVelocities(self._plant_context, state)
        self._model.reference.set_ramp(self._reference_context, desired, velocity, start)
        self._simulator.Initialize()
        self._advance(start + self._period, f"at t = {start:.3f} s")
        return (
            self._model.plant.GetPositionsAndVelocities(self._plant_context),
            self._model.feature_points(self._plant_context),
            self._model.gripper_poses(self._plant_context),
        )

    def _advance(self, time: float, when: str) -> None:
        try:
            self._simulator.AdvanceTo(time)
        except RuntimeError as error:
            # Drake's solver messages go on with advice on debugging: keep the first sentence.
            reason = str(error).split(". ")[0]
            raise EquilibriumError(f"multibody cable simulation failed {when}: {reason}") from None
        problem = self._health_problem()
        if problem:
            raise EquilibriumError(f"multibody cable simulation failed {when}: {problem}")

    def _health_problem(self) -> str:
        """Why the simulated state is not physical, or '' if it is."""
        model, context = self._model, self._plant_context
        if not np.all(np.isfinite(model.plant.GetPositionsAndVelocities(context))):
            return "the state is not finite (NaN or inf)"
        length = model.params.length
        gap = model.clamp_gap(context)
        if not gap <= model.config.max_stretch * length:
            return (
                f"the cable's end is {gap * 1e3:.1f} mm off its tool, more than max_stretch "
                f"{model.config.max_stretch:g} L (the cable was pulled apart or the step is too "
                f"large)"
            )
        lowest = float(np.min(model.vertices(context)[:, 2]))
        if lowest < -0.5 * model.params.diameter:
            return f"the cable fell through the table (z = {lowest * 1e3:.1f} mm)"
        return ""

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._physics_index).get_value()
        desired = context.get_discrete_state(self._desired_index).get_value()
        velocity = self._command_port.Eval(context)
        state, points, poses = self.step(state, desired, velocity, context.get_time())
        discrete_state.get_mutable_vector(self._physics_index).SetFromVector(state)
        discrete_state.get_mutable_vector(self._desired_index).SetFromVector(
            desired + self._period * velocity
        )
        discrete_state.get_mutable_vector(self._poses_index).SetFromVector(poses)
        discrete_state.get_mutable_vector(self._points_index).SetFromVector(points.reshape(-1))


def add_multibody_cable(
    builder: DiagramBuilder,
    config: MultibodyCable,
    dlo_params: DloParams,
    initial_points: np.ndarray,
    period: float,
    name: str = "plant",
) -> tuple[MultibodyCablePlant, np.ndarray]:
    """Add the MultibodyPlant cable to a builder.

    Args:
        builder: the closed loop's builder.
        config: the `!MultibodyCable` configuration (validated here).
        dlo_params: the cable (L, d, E, N).
        initial_points: (N, 2) the shape the cable is laid in, m.
        period: the control period, s.
        name: the system's name.

    Returns:
        ``(plant, settled points (N, 2) m)``.

    Raises:
        CableConfigError: a field out of range (naming it).
        EquilibriumError: the laid cable's simulation failed.
    """
    validate(config)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be a finite number > 0, got {period!r}")
    plant = builder.AddNamedSystem(
        name, MultibodyCablePlant(config, dlo_params, initial_points, period)
    )
    return plant, plant.settled_initial_points()
