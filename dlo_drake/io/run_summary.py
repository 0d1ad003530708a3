"""A closed-loop run's summary: the typed content of summary.json and of the log's summary.

Imports no pydrake: a summary reads back in a plain Python environment.
"""

import dataclasses
import json
from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.outcome import Outcome

Points = list[list[float]]  # [[x, y], ...] in m.


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """What a run reached, in SI units. Written to summary.json by `to_dict` (fields that are
    None are left out: they belong to other plants or shape sources).

    Attributes:
        scenario: the scenario's name.
        method: the intermediary-shapes method: "isg", "linear" or "none".
        outcome: how the run ended.
        reason: the outcome in words.
        interrupted: the run was interrupted (outcome interrupted).
        converged: the true shape's e_mean is below the threshold.
        iterations: control iterations run (OCP solves).
        iteration_budget: the run's iteration budget.
        num_shapes: K, the planned shapes (intermediary + desired).
        e_mean_m: the final mean point error to the desired shape, m.
        e_std_m: the final sample standard deviation of the point errors, m.
        threshold_m: the convergence threshold on e_mean, m.
        wall_time_s: wall time of the closed loop, s.
        simulated_time_s: simulated time reached, s.
        failed_solves: OCP solves that failed (each commanded the zero step).
        held_ticks: control ticks held still without a valid shape.
        num_points: N, the points the controller uses.
        dlo_length_m: L as the controller assumes it, m.
        plant_dlo: the simulated plant's DLO (length, diameter m; youngs_modulus Pa; num_points).
        step_m: lambda, the pivot's step between planned shapes, m.
        initial_points: the commanded initial shape, (N, 2) m.
        settled_initial_points: the equilibrium it settled to, (N, 2) m.
        desired_points: (N, 2) m.
        final_points: the plant's true final shape, (N, 2) m.
        realtime_factor: simulated time over wall time.
        vfp_final_points: with a camera, the VFP's last estimate, (N, 2) m.
        vfp_error_mean_m: with a camera, the mean distance of that estimate from the truth, m.
        vfp_error_max_m: with a camera, the largest such distance, m.
        vfp_failed_frames: with a camera, frames on which the VFP gave no shape.
        vfp_last_error: with a camera, the last VFP failure's message ("" if none).
        lcm_links: with real arms, message counts per LCM link.
        joint_limit_violations: with simulated arms, samples beyond a joint limit.
        max_joint_speed_fraction: with simulated arms, the largest joint speed over its limit.
        joint_samples: with simulated arms, joint samples checked.
    """

    scenario: str
    method: str
    outcome: Outcome
    reason: str
    interrupted: bool
    converged: bool
    iterations: int
    iteration_budget: int
    num_shapes: int
    e_mean_m: float
    e_std_m: float
    threshold_m: float
    wall_time_s: float
    simulated_time_s: float
    failed_solves: int
    held_ticks: int
    num_points: int
    dlo_length_m: float
    plant_dlo: dict[str, float]
    step_m: float
    initial_points: Points
    settled_initial_points: Points
    desired_points: Points
    final_points: Points
    realtime_factor: float
    vfp_final_points: Points | None = None
    vfp_error_mean_m: float | None = None
    vfp_error_max_m: float | None = None
    vfp_failed_frames: int | None = None
    vfp_last_error: str | None = None
    lcm_links: dict | None = None
    joint_limit_violations: int | None = None
    max_joint_speed_fraction: float | None = None
    joint_samples: int | None = None

    def to_dict(self) -> dict:
        """The summary as summary.json holds it: plain JSON values, None fields left out."""
        return {
            field.name: (str(value) if isinstance(value, Outcome) else value)
            for field in dataclasses.fields(self)
            if (value := getattr(self, field.name)) is not None
        }

    @classmethod
    def from_dict(cls, data: dict, where: str = "summary") -> "RunSummary":
        """A summary from `to_dict`'s mapping (summary.json or a log's summary).

        Raises:
            UserError: naming `where` and the field that is missing, unknown or not valid.
        """
        if not isinstance(data, dict):
            raise UserError(f"{where}: expected a mapping of summary fields, got {data!r}")
        fields = {field.name: field for field in dataclasses.fields(cls)}
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise UserError(f"{where}: unknown summary field {unknown[0]!r}")
        missing = [
            name
            for name, field in fields.items()
            if field.default is dataclasses.MISSING and name not in data
        ]
        if missing:
            raise UserError(f"{where}: the summary has no field {missing[0]!r}")
        try:
            outcome = Outcome(data["outcome"])
        except ValueError:
            known = ", ".join(Outcome)
            raise UserError(
                f"{where}: outcome: expected one of {known}, got {data['outcome']!r}"
            ) from None
        return cls(**{**data, "outcome": outcome})

    def save(self, path: Path) -> None:
        """Write summary.json (indented JSON; infinities as JSON's Infinity)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: Path) -> "RunSummary":
        """Read summary.json.

        Raises:
            UserError: the file cannot be read or is not a summary (naming the file).
        """
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise UserError(f"{path}: not a readable summary.json: {error}") from None
        return cls.from_dict(data, str(path))
