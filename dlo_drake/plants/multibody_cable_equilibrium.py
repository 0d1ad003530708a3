"""Settled shapes of the MultibodyPlant cable: lay it, move the grippers, let it settle.

With Coulomb friction on the table the cable's resting shape depends on the path: where it
comes to rest after a gripper motion depends on where it started and how the grippers moved.
`CableSettler` computes such shapes on the physical plant itself: it steps
`dlo_drake.plants.multibody_cable.MultibodyCablePlant.step` (the same physics, time step and
health checks as the closed loop) one period at a time, as the plant steps under a held
velocity command:

- `lay`: the cable laid flat in a shape at that shape's clamp poses, then `settle`;
- `move`: the tools' reference ramps linearly from the state's poses to the end poses at a
  held velocity (at most `speed` m/s per clamp and `angular_speed` rad/s per heading), then
  `settle` with the tools held still;
- `settle` (the rule): step periods of `period` s with zero velocity until no feature point
  moved more than `tolerance` m over one period; `SettleError` when that takes more than
  `max_settle_time` s.

A `CableState` is the full physical state (positions and velocities) with its feature points
and the tools' commanded poses, so a motion from it continues exactly where the last one ended.
"""

import dataclasses
import math
import typing

import numpy as np

from dlo_drake.dlo import DloParams
from dlo_drake.plants.mass_spring import EquilibriumError, gripper_poses_from_points
from dlo_drake.plants.multibody_cable import MultibodyCablePlant
from dlo_drake.plants.multibody_cable_chain import wrap_angle
from dlo_drake.plants.multibody_cable_config import MultibodyCable, validate
from dlo_drake.plants.multibody_cable_model import SETTLE_CHECK, SETTLE_TOLERANCE


class SettleError(EquilibriumError):
    """The cable did not come to rest within `max_settle_time`."""


@dataclasses.dataclass(frozen=True)
class CableState:
    """A state of the cable and its tools."""

    physics: np.ndarray  # The MultibodyPlant's positions and velocities.
    points: np.ndarray  # (N, 2) feature points, m.
    poses: np.ndarray  # (6,) the tools' commanded poses [x1, y1, phi1, x2, y2, phi2], m, rad.
    time: float  # Simulated time, s.


# Called after every period of a motion with (feature points (N, 2) m, commanded poses (6,));
# False rejects the motion (`move` returns None).
Check = typing.Callable[[np.ndarray, np.ndarray], bool]


class CableSettler:
    """Lays, moves and settles one MultibodyPlant cable (module docstring).

    Args:
        config: the `!MultibodyCable` configuration.
        params: the DLO (L, d, E, N).
        period: the stepping period, s (also the settle rule's interval).
        tolerance: the settle rule: largest feature point motion over one period, m.
        max_settle_time: longest settling, s.
        speed: largest clamp speed of a motion, m/s.
        angular_speed: largest heading rate of a motion, rad/s.

    Raises:
        CableConfigError: a configuration field out of range.
    """

    def __init__(
        self,
        config: MultibodyCable,
        params: DloParams,
        *,
        period: float = SETTLE_CHECK,
        tolerance: float = SETTLE_TOLERANCE,
        max_settle_time: float = 15.0,
        speed: float = 0.05,
        angular_speed: float = 0.5,
    ):
        validate(config)
        self.params = params
        self.period = period
        self.tolerance = tolerance
        self.max_settle_time = max_settle_time
        self.speed = speed
        self.angular_speed = angular_speed
        straight = np.column_stack(
            [np.linspace(0.0, params.length, params.num_points), np.zeros(params.num_points)]
        )
        self.plant = MultibodyCablePlant(config, params, straight, period)

    def lay(self, points: np.ndarray) -> CableState:
        """The cable laid flat in `points` ((N, 2) m, l_s apart) at their clamp poses, settled.

        Raises:
            EquilibriumError: the physics failed, or SettleError.
        """
        points = np.asarray(points, dtype=float)
        model = self.plant.model
        positions = model.laid_positions(points)
        physics = np.concatenate([positions, np.zeros(model.plant.num_velocities())])
        context = self.plant.physics_context
        model.plant.SetPositionsAndVelocities(context, physics)
        laid = CableState(
            physics, model.feature_points(context), gripper_poses_from_points(points), 0.0
        )
        return self.settle(laid)

    def settle(self, state: CableState) -> CableState:
        """Hold the tools still until the shape stops changing (the rule: module docstring).

        Raises:
            EquilibriumError: the physics failed, or SettleError.
        """
        elapsed = 0.0
        while True:
            moved_state = self.step(state, np.zeros(6))
            moved = float(np.max(np.abs(moved_state.points - state.points)))
            state = moved_state
            elapsed += self.period
            if moved <= self.tolerance:
                return state
            if elapsed >= self.max_settle_time - 1e-9:
                raise SettleError(
                    f"the cable did not settle in {self.max_settle_time:g} s (a point still "
                    f"moved {moved * 1e3:.3f} mm in {self.period:g} s)"
                )

    def motion_periods(self, start: np.ndarray, end: np.ndarray) -> tuple[int, np.ndarray]:
        """The number of periods and the held velocity (6,) (m/s, rad/s) of the motion from
        poses `start` to `end` (headings along the shorter way)."""
        delta = np.asarray(end, dtype=float) - start
        delta[[2, 5]] = wrap_angle(delta[[2, 5]])
        duration = max(
            max(math.hypot(*delta[0:2]), math.hypot(*delta[3:5])) / self.speed,
            max(abs(delta[2]), abs(delta[5])) / self.angular_speed,
        )
        periods = max(1, math.ceil(duration / self.period - 1e-9))
        return periods, delta / (periods * self.period)

    def move(
        self, state: CableState, end: np.ndarray, check: Check | None = None
    ) -> CableState | None:
        """Ramp the tools from `state.poses` to `end` (module docstring) and settle; None when
        `check` rejects a period of the motion.

        Raises:
            EquilibriumError: the physics failed, or SettleError.
        """
        periods, velocity = self.motion_periods(state.poses, end)
        for _ in range(periods):
            state = self.step(state, velocity)
            if check is not None and not check(state.points, state.poses):
                return None
        return self.settle(state)

    def arc_length(self, state: CableState) -> float:
        """The chain's centreline length from c_1 to c_N (m), including the weld's gap."""
        model = self.plant.model
        context = self.plant.physics_context
        model.plant.SetPositionsAndVelocities(context, state.physics)
        return float(np.sum(np.linalg.norm(np.diff(model.centreline(context), axis=0), axis=1)))

    def step(self, state: CableState, velocity: np.ndarray) -> CableState:
        """One period under a held velocity, as the plant's discrete update does it."""
        physics, points, _ = self.plant.step(state.physics, state.poses, velocity, state.time)
        return CableState(
            physics, points, state.poses + self.period * velocity, state.time + self.period
        )
