"""The random-targets generator on the MultibodyPlant cable (`plant: !MultibodyCable`).

Friction makes the cable's rest shape path-dependent, so a target is not an equilibrium found
from a warm start but where the cable comes to rest after the generator's motion from the
generator's start: `CableWalker` simulates every motion on the plant's own physics
(`dlo_drake.plants.multibody_cable_equilibrium.CableSettler`: lay the start shape and settle,
ramp the tools to the drawn poses, settle; the settle rule is stated there). Its states are
`CableState`s (the full physical state), so a motion continues from where the last one came to
rest.

The generator's rejection rules (`target_generator`, step 4) apply with one difference: the
cable's feature-point segments are chords of `links_per_segment` rigid links, which cannot be
stretched (but at the end weld) and shorten when the links between bend. So a motion is
rejected when, after any period, the grippers are closer than `min_gripper_distance` L or
farther than `max_gripper_distance` L or a segment is stretched by more than `max_strain`
(pulled taut), or the plant fails (`EquilibriumError`: contact solver, cable pulled apart, the
settle rule not met in time); and the final shape is rejected when it intersects itself or a
segment is shorter than l_s by more than `CHORD_TOLERANCE` (the scenario loader's tolerance
for a point list, `dlo_drake.shapes.validate_points`).
"""

import numpy as np

from dlo_drake.shapes import is_self_intersecting
from dlo_drake.studies.target_generator import TargetDistribution, Walker

# Shortest segment of an accepted shape, a fraction of l_s below 1 (validate_points' rel_tol).
CHORD_TOLERANCE = 0.02
# The generator's motions (`CableSettler`'s arguments): stepped and checked every `period` s,
# the clamps at most `speed` m/s and the headings `angular_speed` rad/s; settled when no feature
# point moved more than `tolerance` m over a period, at most `max_settle_time` s.
SETTLER = {
    "period": 0.1,
    "tolerance": 1e-5,
    "max_settle_time": 15.0,
    "speed": 0.05,
    "angular_speed": 0.5,
}


class CableWalker(Walker):
    """The MultibodyPlant cable as the generator walks it (module docstring).

    Args:
        config: the scenario's `MultibodyCable`.
        params: the DLO (L, d, E, N).
        **settler: `CableSettler`'s keyword arguments, replacing those of `SETTLER`.
    """

    def __init__(self, config, params, **settler):
        from dlo_drake.plants.multibody_cable_equilibrium import CableSettler

        self.settler = CableSettler(config, params, **(SETTLER | settler))
        self.params = params

    def settle(self, shape: np.ndarray):
        from dlo_drake.plants.mass_spring import EquilibriumError

        try:
            return self.settler.lay(shape)
        except EquilibriumError:
            return None

    def move(self, state, end, length: float, distribution: TargetDistribution):
        from dlo_drake.plants.mass_spring import EquilibriumError

        low = distribution.min_gripper_distance * length
        high = distribution.max_gripper_distance * length
        segment = length / (self.params.num_points - 1)

        def check(points: np.ndarray, poses: np.ndarray) -> bool:
            distance = np.hypot(poses[3] - poses[0], poses[4] - poses[1])
            chords = np.linalg.norm(np.diff(points, axis=0), axis=1) / segment
            return low <= distance <= high and chords.max() - 1.0 <= distribution.max_strain

        try:
            moved = self.settler.move(state, end, check)
        except EquilibriumError:
            return None
        return None if moved is None else self._accepted(moved)

    def points(self, state) -> np.ndarray:
        return state.points

    def poses(self, state) -> np.ndarray:
        return state.poses

    def _accepted(self, state):
        """`state`, or None when its shape intersects itself or has a too short segment."""
        segment = self.params.segment_length
        chords = np.linalg.norm(np.diff(state.points, axis=0), axis=1) / segment
        if is_self_intersecting(state.points) or chords.min() < 1.0 - CHORD_TOLERANCE:
            return None
        return state


def cable_walker(params, config) -> CableWalker:
    """`random_targets.EQUILIBRIA`'s entry for `!MultibodyCable`: the walker of the scenario's
    cable (`config`, its plant) for a DloParams."""
    return CableWalker(config, params)
