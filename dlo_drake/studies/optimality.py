"""The optimality gap: how close any pair of gripper poses can bring the plant to a shape.

The controller can only reach equilibria of the plant. For a desired shape `s`, the best e_mean
over all gripper poses `r` (six numbers) of the equilibrium `c*(r)` is a floor for every
controller; a shape whose floor is above the convergence threshold is unreachable, whatever the
controller does. We estimate it offline:

    min_r  e_mean(c*(r), s)

- Start at the shape's own clamp poses (`gripper_poses_from_points(s)`), with `s` itself as the
  equilibrium's first guess, so the equilibrium branch is the one around the desired shape.
- Each evaluation solves the equilibrium (`MassSpringModel.solve_equilibrium`) warm-started from
  the best equilibrium found so far, so the search walks along one physical branch instead of
  jumping between branches (the shape depends on its history).
- Nelder-Mead from that start and from `starts - 1` seeded perturbations of it (10 mm, 0.1
  rad), then a Powell and a Nelder-Mead polish from the best point. Deterministic for a seed.

The result is the best found, a local optimum on that branch: it bounds the true floor from
above. "Unreachable" therefore means: no poses found by this search bring e_mean below the
threshold, and the controller's final e_mean cannot beat the floor by more than the search
missed (a controller that does better than the "limit" shows that the search missed a point).
"""

import dataclasses
import math
import time

import numpy as np

# Perturbation scale of the multi-starts: x, y (m) and heading (rad) of each gripper.
_START_SCALE = np.array([0.01, 0.01, 0.1, 0.01, 0.01, 0.1])
# e_mean (m) given to poses whose equilibrium does not converge.
_PENALTY = 1.0


@dataclasses.dataclass(frozen=True)
class LimitTask:
    """One desired shape of a DLO whose reachable limit to compute (picklable, no Drake)."""

    label: str
    length: float  # m
    diameter: float  # m
    youngs_modulus: float  # Pa
    desired: tuple  # ((x, y), ...) in m, N points
    starts: int = 4
    seed: int = 0
    max_evaluations: int = 1500  # per Nelder-Mead / Powell run

    @property
    def key(self) -> tuple:
        return limit_key(self.length, self.diameter, self.youngs_modulus, self.desired)


def limit_key(length: float, diameter: float, youngs_modulus: float, desired) -> tuple:
    """A hashable key of (DLO, desired shape), the shape rounded to 1 um (as the studies'
    JSON files store it, so keys made from those files match)."""
    points = tuple(tuple(round(float(v), 6) for v in point) for point in desired)
    return (round(length, 9), round(diameter, 9), round(youngs_modulus, 3), points)


def reachable_limit(
    desired,
    params,
    *,
    starts: int = 4,
    seed: int = 0,
    max_evaluations: int = 1500,
) -> dict:
    """The best e_mean to `desired` over all gripper poses, through the plant's equilibria.

    Args:
        desired: (N, 2) desired shape in m.
        params: the DLO's `DloParams` (its num_points must be N).
        starts: number of Nelder-Mead starts (the first at the desired shape's clamp poses).
        seed: seed of the perturbed starts.
        max_evaluations: function evaluations per Nelder-Mead or Powell run.

    Returns:
        {limit_e_mean_m, limit_e_std_m, at_clamp_poses_e_mean_m (the equilibrium at the desired
        shape's own clamp poses), poses (6,), shape (N, 2) lists, evaluations, wall_time_s}.
    """
    from scipy.optimize import minimize

    from dlo_drake.metrics import mean_error, std_error
    from dlo_drake.plants.mass_spring import MassSpringModel, gripper_poses_from_points

    start_time = time.perf_counter()
    desired = np.asarray(desired, dtype=float)
    model = MassSpringModel(params)
    first = gripper_poses_from_points(desired)
    best = {"e": math.inf, "poses": first.copy(), "shape": desired.copy()}
    evaluations = [0]

    def objective(poses: np.ndarray) -> float:
        evaluations[0] += 1
        result = model.solve_equilibrium(poses, best["shape"])
        if not result.converged or not np.all(np.isfinite(result.points)):
            return _PENALTY
        error = mean_error(result.points, desired)
        if error < best["e"]:
            best.update(e=error, poses=np.array(poses, dtype=float), shape=result.points.copy())
        return error

    at_clamps = objective(first)
    nelder_mead = {"maxfev": max_evaluations, "xatol": 1e-7, "fatol": 1e-10}
    rng = np.random.default_rng(seed)
    for index in range(starts):
        start = first if index == 0 else best["poses"] + rng.normal(size=6) * _START_SCALE
        minimize(objective, start, method="Nelder-Mead", options=nelder_mead)
    minimize(
        objective,
        best["poses"],
        method="Powell",
        options={"maxfev": max_evaluations, "xtol": 1e-7, "ftol": 1e-12},
    )
    minimize(objective, best["poses"], method="Nelder-Mead", options=nelder_mead)
    return {
        "limit_e_mean_m": best["e"],
        "limit_e_std_m": std_error(best["shape"], desired),
        "at_clamp_poses_e_mean_m": at_clamps,
        "poses": best["poses"].tolist(),
        "shape": best["shape"].tolist(),
        "evaluations": evaluations[0],
        "wall_time_s": time.perf_counter() - start_time,
    }


def solve_task(task: LimitTask) -> dict:
    """`reachable_limit` of a task, with the task's label and DLO (a pool worker's function)."""
    from dlo_drake.dlo import DloParams

    params = DloParams(task.length, task.diameter, task.youngs_modulus, len(task.desired))
    result = reachable_limit(
        task.desired,
        params,
        starts=task.starts,
        seed=task.seed,
        max_evaluations=task.max_evaluations,
    )
    return {
        "label": task.label,
        "dlo_length_m": task.length,
        "dlo_diameter_m": task.diameter,
        "dlo_youngs_modulus_pa": task.youngs_modulus,
        "num_points": len(task.desired),
        "threshold_m": 0.01 * task.length,
        "desired_points": [list(p) for p in task.desired],
        **result,
        "reachable": result["limit_e_mean_m"] < 0.01 * task.length,
    }


def task_error(task: LimitTask, message: str) -> dict:
    """The result of a task that failed."""
    return {"label": task.label, "limit_e_mean_m": None, "error": message}


def summary_key(summary: dict) -> tuple | None:
    """The (DLO, desired shape) key of a run summary; None for a run that failed to start."""
    if summary.get("desired_points") is None or summary.get("dlo_diameter_m") is None:
        return None
    return limit_key(
        summary["dlo_length_m"],
        summary["dlo_diameter_m"],
        summary["dlo_youngs_modulus_pa"],
        summary["desired_points"],
    )


def tasks_for(summaries: list[dict], **options) -> dict[tuple, LimitTask]:
    """One task per distinct (DLO, desired shape) of the summaries, in first-seen order."""
    tasks: dict[tuple, LimitTask] = {}
    for summary in summaries:
        key = summary_key(summary)
        if key is None or key in tasks:
            continue
        label = (
            f"{summary.get('desired_shape', '?')} "
            f"(L = {summary['dlo_length_m']:.3g} m, N = {summary['num_points']})"
        )
        tasks[key] = LimitTask(
            label=label,
            length=summary["dlo_length_m"],
            diameter=summary["dlo_diameter_m"],
            youngs_modulus=summary["dlo_youngs_modulus_pa"],
            desired=tuple(tuple(p) for p in summary["desired_points"]),
            **options,
        )
    return tasks


def attach_limits(summaries: list[dict], limits: dict[tuple, dict]) -> None:
    """Add the reachable limit of each run's desired shape to its summary, in place:
    `limit_e_mean_m` and `gap_m` (final e_mean minus the limit)."""
    for summary in summaries:
        limit = limits.get(summary_key(summary)) if summary_key(summary) else None
        value = None if limit is None else limit.get("limit_e_mean_m")
        summary["limit_e_mean_m"] = value
        summary["gap_m"] = (
            None
            if value is None or summary.get("e_mean_m") is None
            else summary["e_mean_m"] - value
        )


def limits_by_key(results: list[dict]) -> dict[tuple, dict]:
    """Limit results (as `solve_task` returns them, e.g. read back from JSON) by key."""
    return {
        limit_key(
            r["dlo_length_m"], r["dlo_diameter_m"], r["dlo_youngs_modulus_pa"], r["desired_points"]
        ): r
        for r in results
        if r.get("limit_e_mean_m") is not None
    }
