"""A run as arrays: what a log holds, what reports and replays read."""

import dataclasses

import numpy as np

from dlo_drake.io.run_summary import RunSummary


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
