"""A finished closed loop's summary and per-tick record, from the simulator's final context."""

import dataclasses

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from dlo_drake.diagram import ClosedLoop
from dlo_drake.io.run_record import RunRecord
from dlo_drake.io.run_summary import RunSummary
from dlo_drake.metrics import iteration_metrics, mean_error, std_error
from dlo_drake.outcome import Outcome
from dlo_drake.scenario import Scenario
from dlo_drake.status import SolverStatus


@dataclasses.dataclass(frozen=True)
class Failure:
    """Why a run ended before its planner said done."""

    outcome: Outcome
    reason: str


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A finished closed-loop run: its summary and its per-tick record."""

    summary: RunSummary
    record: RunRecord


def summarize(
    scenario: Scenario,
    name: str,
    loop: ClosedLoop,
    context,
    wall_time: float,
    failure: Failure | None,
) -> RunResult:
    """The summary and record of `loop` at its final root `context`.

    Args:
        scenario: the scenario the loop was built from.
        name: the scenario's name.
        loop: the built closed loop.
        context: the simulator's root context when the run ended.
        wall_time: wall time of the simulation, s.
        failure: why the run stopped early, or None when it ran to done.
    """
    plan = loop.planner.plan(loop.planner.GetMyContextFromRoot(context))
    final = loop.true_dlo_points(context)
    status = SolverStatus(
        loop.controller.GetOutputPort("solver_status").Eval(
            loop.controller.GetMyContextFromRoot(context)
        )
    )
    e_mean = mean_error(final, loop.desired_points)
    converged = bool(e_mean < scenario.threshold())
    # The shape the loop saw; none when the shape source never gave one.
    measured = None
    if failure is None or failure.outcome != Outcome.SHAPE_SOURCE_FAILED:
        measured = loop.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    outcome, reason = _outcome(scenario, loop, final, measured, converged, failure)
    if outcome != Outcome.CONVERGED and status.held_ticks > 0:
        reason += f"; held {int(status.held_ticks)} ticks without a valid shape"
    summary = RunSummary(
        scenario=name,
        method=scenario.isg.method,
        outcome=outcome,
        reason=reason,
        interrupted=outcome == Outcome.INTERRUPTED,
        converged=converged,
        iterations=plan.progress.total_iterations,
        iteration_budget=plan.settings.iteration_budget,
        num_shapes=len(plan.shapes),
        e_mean_m=e_mean,
        e_std_m=std_error(final, loop.desired_points),
        threshold_m=scenario.threshold(),
        wall_time_s=wall_time,
        simulated_time_s=context.get_time(),
        failed_solves=int(status.failed_solves),
        held_ticks=int(status.held_ticks),
        num_points=scenario.dlo.num_points,
        dlo_length_m=scenario.dlo.length,
        plant_dlo=dataclasses.asdict(scenario.plant_dlo_params()),
        step_m=scenario.isg.step,
        initial_points=loop.initial_points.tolist(),
        settled_initial_points=loop.settled_initial_points.tolist(),
        desired_points=loop.desired_points.tolist(),
        final_points=final.tolist(),
        realtime_factor=context.get_time() / wall_time if wall_time > 0 else float("inf"),
        **_camera_fields(loop, context, final, measured),
        **_arm_fields(loop, context),
    )
    record = _record(scenario, loop, context, plan, summary, measured is not None)
    return RunResult(summary=summary, record=record)


def _outcome(scenario, loop, final, measured, converged, failure) -> tuple[Outcome, str]:
    """The run's outcome and its reason."""
    if failure is not None:
        return failure.outcome, failure.reason
    if converged:
        return Outcome.CONVERGED, "e_mean below the threshold"
    if mean_error(measured, loop.desired_points) < scenario.threshold():
        # Only with a shape source that is not the truth (a camera): it said done too early.
        e_mean = mean_error(final, loop.desired_points)
        return Outcome.MEASURED_CONVERGED, (
            f"the measured shape reached the threshold but the true shape is "
            f"{e_mean * 1e3:.2f} mm off (the estimate is "
            f"{mean_error(measured, final) * 1e3:.2f} mm from it)"
        )
    return Outcome.BUDGET_EXHAUSTED, "the iteration budget ran out above the threshold"


def _camera_fields(loop: ClosedLoop, context, final, measured) -> dict:
    """The VFP's fields of the summary, when the loop saw a camera's estimate."""
    vfp = loop.shape_source.vfp
    if vfp is None:
        return {}
    fields = {}
    if measured is not None:
        fields["vfp_final_points"] = measured.tolist()
        fields["vfp_error_mean_m"] = mean_error(measured, final)
        fields["vfp_error_max_m"] = float(np.max(np.linalg.norm(measured - final, axis=1)))
    vfp_context = vfp.GetMyContextFromRoot(context)
    fields["vfp_failed_frames"] = vfp.failed_frames(vfp_context)
    fields["vfp_last_error"] = vfp.last_error(vfp_context)
    return fields


def _arm_fields(loop: ClosedLoop, context) -> dict:
    """The arms' fields of the summary: LCM link counts, joint-limit checks."""
    fields = {}
    links = loop.lcm_link_counts(context)
    if links is not None:
        fields["lcm_links"] = links
    joints = loop.joint_limit_status(context)
    if joints is not None:
        fields["joint_limit_violations"] = int(joints.violations)
        fields["max_joint_speed_fraction"] = float(joints.max_speed_fraction)
        fields["joint_samples"] = int(joints.samples)
    return fields


def _record(
    scenario: Scenario, loop: ClosedLoop, context, plan, summary: RunSummary, measured: bool
) -> RunRecord:
    """The per-tick history of the run from the diagram's logs, plus the final state when the
    run stopped between ticks (a plant failure, an interrupt), as the MCAP log holds it;
    without a `measured` shape (the shape source never gave one) there is no state to add."""
    logs = (
        loop.points_log,
        loop.targets_log,
        loop.status_log,
        loop.solver_log,
        loop.poses_log,
        loop.commands_log,
    )
    # An interrupt can land between two loggers' publishes of one tick: keep complete ticks.
    ticks = min(log.FindLog(context).num_samples() for log in logs)
    times = loop.points_log.FindLog(context).sample_times()[:ticks]
    # Runs that end done or out of budget stop at a tick, which is logged already.
    add_final = measured and (ticks == 0 or context.get_time() > times[-1])
    if add_final:
        times = np.append(times, context.get_time())

    def samples(log, port: str) -> np.ndarray:
        """The log's samples (one row per tick), then the port's final value if needed."""
        rows = log.FindLog(context).data().T[:ticks]
        if add_final:
            rows = np.vstack([rows, loop.diagram.GetOutputPort(port).Eval(context)])
        return rows

    num_points = scenario.dlo.num_points
    points = samples(loop.points_log, "dlo_points").reshape(len(times), num_points, 2)
    targets = samples(loop.targets_log, "target_points").reshape(len(times), num_points, 2)
    statuses = samples(loop.status_log, "plan_status")
    solver = samples(loop.solver_log, "solver_status")
    metrics = [
        iteration_metrics(t, c, target, loop.desired_points, status, solve)
        for t, c, target, status, solve in zip(
            times, points, targets, statuses, solver, strict=True
        )
    ]
    return RunRecord(
        times=times,
        points=points,
        targets=targets,
        desired=loop.desired_points,
        planned_shapes=plan.shapes,
        gripper_poses=samples(loop.poses_log, "gripper_poses"),
        commands=samples(loop.commands_log, "gripper_velocity_command"),
        metrics=metrics,
        scenario_yaml=yaml_dump_typed(scenario),
        summary=summary,
    )
