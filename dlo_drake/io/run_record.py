"""A run as arrays: what a log holds, what reports and replays read."""

import dataclasses

import numpy as np

from dlo_drake.io.run_summary import RunSummary


@dataclasses.dataclass(frozen=True)
class ArmSamples:
    """One arm's logged joints (SI units: rad, rad/s, N m), sampled at the arms' rate.

    Attributes:
        times: (S,) simulation time of each sample, s.
        position_measured, position_commanded: (S, 7) rad.
        velocity_estimated: (S, 7) rad/s.
        torque_measured, torque_external: (S, 7) N m.
        position_lower, position_upper: (7,) the joint position limits, rad.
        velocity_limit: (7,) rad/s.
    """

    times: np.ndarray
    position_measured: np.ndarray
    position_commanded: np.ndarray
    velocity_estimated: np.ndarray
    torque_measured: np.ndarray
    torque_external: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limit: np.ndarray


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """One closed-loop run, sampled at every control tick (SI units: m, rad, s).

    Attributes:
        times: (T,) simulation time of each sample, s.
        points: (T, N, 2) the DLO points the controller saw.
        targets: (T, N, 2) the target shape at each sample.
        desired: (N, 2) the desired shape.
        planned_shapes: (K, N, 2) the planned (intermediary + desired) shapes.
        gripper_poses: (T, 6) [x1, y1, phi1, x2, y2, phi2].
        commands: (T, 6) the commanded gripper velocity, m/s and rad/s.
        metrics: one dict per control iteration (see dlo_drake.io.mcap_log).
        scenario_yaml: the resolved scenario, as YAML text.
        summary: the run's summary, when the log holds it (else None).
        arms: {arm model instance name: its samples} of a run on arms (else None).
        safety_events: the safety events, in time order (dlo_drake.io.mcap_schemas).
        lcm_links: the LCM links' counts once a second: {time_s, links: {channel: {used,
            ignored}}}.
    """

    times: np.ndarray
    points: np.ndarray
    targets: np.ndarray
    desired: np.ndarray
    planned_shapes: np.ndarray
    gripper_poses: np.ndarray
    commands: np.ndarray
    metrics: list[dict]
    scenario_yaml: str
    summary: RunSummary | None = None
    arms: dict[str, ArmSamples] | None = None
    safety_events: list[dict] = dataclasses.field(default_factory=list)
    lcm_links: list[dict] = dataclasses.field(default_factory=list)
