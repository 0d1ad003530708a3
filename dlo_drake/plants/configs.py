"""The scenario's plants (`plant: !MassSpring {}`, `!IiwaSim {...}`, `!IiwaLcm {...}`): plain
config dataclasses, loadable with Drake's yaml, each with a `problem` check of its values. Built
by dlo_drake.diagram.plants; registered in dlo_drake.registry."""

import dataclasses
import math

from dlo_drake.plants.multibody_cable_config import MultibodyCable

# The arms' DLO models (`ArmsConfig.dlo`).
ARMS_DLO_MODELS = ("mass_spring", "multibody")


def _positive_problem(config, field: str, keys: tuple[str, ...]) -> str | None:
    for key in keys:
        value = getattr(config, key)
        if not (math.isfinite(value) and value > 0):
            return f"{field}.{key}: expected a finite number > 0, got {value!r}"
    return None


@dataclasses.dataclass
class MassSpring:
    """`plant: !MassSpring {}`, the quasi-static mass-spring plant: the grippers follow the
    commands exactly (dlo_drake.plants.mass_spring)."""

    def problem(self, field: str) -> str | None:
        """Nothing to check: no fields."""
        return None


@dataclasses.dataclass
class ArmsConfig:
    """The two iiwa arms' model and clocks, shared by `!IiwaSim` and `!IiwaLcm` (with real arms
    `time_step` and `dlo_period` set the fake station's simulation)."""

    # Model directives with iiwa_left / iiwa_right, tool_left / tool_right (clamp frames) and
    # the table; package://dlo_drake_models/ is the project's models/ folder.
    directives: str = "package://dlo_drake_models/dual_iiwa_table.dmd.yaml"
    time_step: float = 0.001  # MultibodyPlant discrete time step, s.
    ik_period: float = 0.005  # Differential IK and driver command period, s (iiwa status rate).
    dlo_period: float = 0.05  # Period of the DLO equilibrium following the clamps, s.
    clamp_height: float = 0.05  # Height of the DLO plane above the table top, m.
    # The simulated DLO: "mass_spring", the quasi-static mass-spring model following the
    # measured clamp poses; "multibody", the cable's chain of links (`cable`) in the arms'
    # MultibodyPlant, welded to the tools, on the table under gravity with friction.
    dlo: str = "mass_spring"
    # The multibody cable's settings (with dlo: multibody); the arms' time_step steps it, its
    # own time_step only settles the laid cable at start.
    cable: MultibodyCable = dataclasses.field(default_factory=MultibodyCable)

    def problem(self, field: str) -> str | None:
        """The first value out of range, naming `field`.<name>, or None."""
        problem = _positive_problem(
            self, field, ("time_step", "ik_period", "dlo_period", "clamp_height")
        )
        if problem:
            return problem
        if self.dlo not in ARMS_DLO_MODELS:
            expected = " or ".join(ARMS_DLO_MODELS)
            return f"{field}.dlo: expected {expected}, got {self.dlo!r}"
        return self.cable.problem(f"{field}.cable")


@dataclasses.dataclass
class IiwaSim(ArmsConfig):
    """`plant: !IiwaSim {...}`, two simulated KUKA iiwa 14 arms carry the DLO
    (dlo_drake.plants.iiwa_station); the mass-spring DLO follows the measured clamp poses, or
    (`dlo: multibody`) the physical cable is welded to the tools in the arms' plant."""


# What the shape channel's utime can be (IiwaLcm.shape_stamps).
SHAPE_STAMPS = ("capture", "arrival")


@dataclasses.dataclass
class IiwaLcm(ArmsConfig):
    """`plant: !IiwaLcm {...}`, two real iiwa arms over LCM, drake-iiwa-driver protocol
    (dlo_drake.hardware.lcm_iiwa), or the fake station (`dlo-drake fake-station`)."""

    lcm_bus: str = "default"  # The arms' LCM bus: a name in the scenario's lcm_buses.
    left_channel_suffix: str = "_LEFT"  # IIWA_STATUS_LEFT / IIWA_COMMAND_LEFT: gripper 1.
    right_channel_suffix: str = "_RIGHT"  # IIWA_STATUS_RIGHT / IIWA_COMMAND_RIGHT: gripper 2.
    shape_channel: str = "DLO_POINTS"  # drake.lcmt_scope: [x1, y1, ..., xN, yN] in m.
    startup_timeout: float = 5.0  # Wait this long for every link's first message, s.
    status_timeout: float = 0.1  # Stop (hold position) after this long without a status, s.
    shape_timeout: float = 0.5  # Stop (hold position) after this long without a shape, s.
    # What the shapes' utime is: "capture" (the frame's capture time on a synchronised system
    # clock: late shapes are predicted, stale ones ignored) or "arrival" (an ordering stamp);
    # see dlo_drake.hardware.shape_stamps.
    shape_stamps: str = "capture"
    joint_limit_margin: float = 0.05  # Commands stay this far inside the joint limits, rad.
    # The clamp points stay in [x_min, x_max, y_min, y_max], m.
    workspace: list[float] = dataclasses.field(default_factory=lambda: [-0.3, 1.0, -0.8, 0.8])
    # The grippers stay closer than this fraction of the DLO length (never stretch it).
    max_gripper_distance_fraction: float = 0.98
    # drake-iiwa-driver aborts on a command within --start_command_guard of its first status:
    # the first command waits for that guard (s) plus the margin (s) after the first status.
    start_command_guard: float = 0.25
    start_command_margin: float = 0.25
    # Arms per driver process: 1, a driver per arm on the suffixed channels; 2, one driver run
    # with --num_robots 2 for both, on IIWA_STATUS<shared_channel_suffix> and
    # IIWA_COMMAND<shared_channel_suffix> with 14 joints (the left arm's first: its --fri_port).
    driver_num_robots: int = 1
    shared_channel_suffix: str = ""

    def problem(self, field: str) -> str | None:
        """The first value out of range, naming `field`.<name>, or None."""
        problem = super().problem(field) or _positive_problem(
            self,
            field,
            ("startup_timeout", "status_timeout", "shape_timeout", "max_gripper_distance_fraction"),
        )
        if problem:
            return problem
        box = self.workspace
        if len(box) != 4 or not (box[0] < box[1] and box[2] < box[3]):
            return (
                f"{field}.workspace: expected [x_min, x_max, y_min, y_max] with min < max, m, "
                f"got {box!r}"
            )
        for key in ("start_command_guard", "start_command_margin"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                return f"{field}.{key}: expected a finite number of seconds >= 0, got {value!r}"
        if self.shape_stamps not in SHAPE_STAMPS:
            expected = " or ".join(SHAPE_STAMPS)
            return f"{field}.shape_stamps: expected {expected}, got {self.shape_stamps!r}"
        if self.driver_num_robots not in (1, 2):
            return (
                f"{field}.driver_num_robots: expected 1 (a driver per arm) or 2 (one driver), "
                f"got {self.driver_num_robots!r}"
            )
        return None
