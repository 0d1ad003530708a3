"""Simulate a scenario's closed loop with Drake's Simulator and summarize the run."""

import dataclasses
import time
import typing
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from dlo_drake import stop
from dlo_drake.diagram import ClosedLoop, build_diagram
from dlo_drake.io.run_record import RunRecord
from dlo_drake.metrics import iteration_metrics, mean_error, std_error
from dlo_drake.perception.vfp_system import ShapeSourceError
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.scenario import Scenario
from dlo_drake.status import SolverStatus, is_set
from dlo_drake.task import plant_initial_shape, task_shapes

# After a watchdog fault, the held measured positions are commanded this long before the run
# stops, s.
_HOLD_AFTER_FAULT = 0.05


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A finished closed-loop run: its summary (the fields of summary.json) and its record."""

    summary: dict
    record: RunRecord


def run(
    scenario: Scenario,
    *,
    name: str = "scenario",
    progress: typing.Callable[[dict], None] | None = None,
    log_path: Path | None = None,
    meshcat: Meshcat | None = None,
) -> RunResult:
    """Run `scenario` until converged, out of iterations, failed or interrupted.

    The summary's `outcome` says which: "converged", "budget_exhausted", "measured_converged"
    (the camera's estimate reached the threshold, the true shape did not), "plant_failed" (no
    equilibrium found; `reason` has the message), "fault" (a robot or the shape went silent:
    the arms hold position; `reason` names the link) or "interrupted" (Ctrl-C or SIGTERM raised
    KeyboardInterrupt). Whatever the outcome, the summary describes the state reached.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        progress: called about once a second of wall time with {iteration, budget, kappa, K,
            e_mean_m}.
        log_path: write the MCAP log there; it is closed, with the summary, whatever happens.
        meshcat: draw the run live in this Meshcat.
    """
    initial, desired = task_shapes(scenario, name)
    loop = build_diagram(
        scenario,
        initial,
        desired,
        plant_initial_points=plant_initial_shape(scenario, name),
        log_path=log_path,
        meshcat=meshcat,
    )
    try:
        result = _simulate(scenario, name, loop, progress)
        if loop.logger is not None:
            if result.run.summary["outcome"] != "shape_source_failed":  # else nothing to log
                loop.logger.write_final(result.context)
            loop.logger.write_summary(result.run.summary)
        return result.run
    finally:
        if loop.logger is not None:
            loop.logger.close()


@dataclasses.dataclass(frozen=True)
class _Simulated:
    run: RunResult
    context: object


def _simulate(scenario: Scenario, name: str, loop: ClosedLoop, progress) -> _Simulated:
    """Simulate a built loop to its end and summarize it."""
    simulator = Simulator(loop.diagram)
    diagram_context = simulator.get_mutable_context()
    planner_context = loop.planner.GetMyContextFromRoot(diagram_context)
    done_port = loop.planner.GetOutputPort("done")
    last_report = [time.perf_counter()]

    fault_since = [None]
    period = scenario.controller.period

    def monitor(root_context):
        if stop.requested():
            return EventStatus.ReachedTermination(loop.diagram, "stop requested")
        if loop.fault(root_context):
            # The safety layer holds the measured positions; keep sending that for a few
            # command periods, then stop.
            fault_since[0] = fault_since[0] or root_context.get_time()
            if root_context.get_time() - fault_since[0] >= _HOLD_AFTER_FAULT:
                return EventStatus.ReachedTermination(loop.diagram, "fault")
            return EventStatus.Succeeded()
        ticks = root_context.get_time() / period
        if abs(ticks - round(ticks)) > 1e-9:
            return EventStatus.Succeeded()  # Done can only change at a control tick.
        if is_set(done_port.Eval(planner_context)):
            return EventStatus.ReachedTermination(loop.planner, "done")
        if progress is not None and time.perf_counter() - last_report[0] > 1.0:
            last_report[0] = time.perf_counter()
            plan = loop.planner.plan(planner_context)
            points = loop.planner.GetInputPort("dlo_points").Eval(planner_context)
            progress(
                {
                    "iteration": plan.progress.total_iterations,
                    "budget": plan.settings.iteration_budget,
                    "kappa": plan.progress.kappa + 1,
                    "K": len(plan.shapes),
                    "e_mean_m": mean_error(points.reshape(-1, 2), loop.desired_points),
                }
            )
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    loop.connect()
    loop.set_initial_state(diagram_context)
    ApplySimulatorConfig(loop.simulator_config, simulator)
    start = time.perf_counter()
    failure = None
    try:
        with stop.running():
            simulator.Initialize()
            budget = loop.planner.plan(planner_context).settings.iteration_budget
            # The monitor ends the run when done; the horizon only bounds it (one tick more
            # than the budget, plus the half-period plant update).
            simulator.AdvanceTo((budget + 2) * scenario.controller.period)
            if stop.requested():
                failure = ("interrupted", "interrupted by the user")
    except EquilibriumError as error:
        failure = ("plant_failed", str(error))
    except ShapeSourceError as error:
        failure = ("shape_source_failed", str(error))
    except KeyboardInterrupt:
        failure = ("interrupted", "interrupted by the user")
    if fault_since[0] is not None:
        failure = (
            "fault",
            loop.fault_message(simulator.get_context()) + "; the arms hold their last commands",
        )
    wall_time = time.perf_counter() - start
    return _Simulated(
        _result(scenario, name, loop, simulator, wall_time, failure), simulator.get_context()
    )


def _result(
    scenario: Scenario,
    name: str,
    loop: ClosedLoop,
    simulator: Simulator,
    wall_time: float,
    failure: tuple[str, str] | None,
) -> RunResult:
    context = simulator.get_context()
    plan = loop.planner.plan(loop.planner.GetMyContextFromRoot(context))
    final = loop.true_dlo_points(context)
    settled = loop.settled_initial_points
    status = SolverStatus(
        loop.controller.GetOutputPort("solver_status").Eval(
            loop.controller.GetMyContextFromRoot(context)
        )
    )
    e_mean = mean_error(final, loop.desired_points)
    converged = bool(e_mean < scenario.threshold())
    # The shape the loop saw; none when the shape source never gave one.
    measured = None
    if failure is None or failure[0] != "shape_source_failed":
        measured = loop.diagram.GetOutputPort("dlo_points").Eval(context).reshape(-1, 2)
    if failure is not None:
        outcome, reason = failure
    elif converged:
        outcome, reason = "converged", "e_mean below the threshold"
    elif mean_error(measured, loop.desired_points) < scenario.threshold():
        # Only with a shape source that is not the truth (a camera): it said done too early.
        outcome = "measured_converged"
        reason = (
            f"the measured shape reached the threshold but the true shape is "
            f"{e_mean * 1e3:.2f} mm off (the estimate is "
            f"{mean_error(measured, final) * 1e3:.2f} mm from it)"
        )
    else:
        outcome, reason = "budget_exhausted", "the iteration budget ran out above the threshold"
    if outcome != "converged" and status.held_ticks > 0:
        reason += f"; held {int(status.held_ticks)} ticks without a valid shape"
    summary = {
        "scenario": name,
        "method": scenario.isg.method,
        "outcome": outcome,
        "reason": reason,
        "interrupted": outcome == "interrupted",
        "converged": converged,
        "iterations": plan.progress.total_iterations,
        "iteration_budget": plan.settings.iteration_budget,
        "num_shapes": len(plan.shapes),
        "e_mean_m": e_mean,
        "e_std_m": std_error(final, loop.desired_points),
        "threshold_m": scenario.threshold(),
        "wall_time_s": wall_time,
        "simulated_time_s": context.get_time(),
        "failed_solves": int(status.failed_solves),
        "held_ticks": int(status.held_ticks),
        "num_points": scenario.dlo.num_points,
        "dlo_length_m": scenario.dlo.length,
        "plant_dlo": dataclasses.asdict(scenario.plant_dlo_params()),
        "step_m": scenario.isg.step,
        "initial_points": loop.initial_points.tolist(),
        "settled_initial_points": settled.tolist(),
        "desired_points": loop.desired_points.tolist(),
        "final_points": final.tolist(),
        "realtime_factor": context.get_time() / wall_time if wall_time > 0 else float("inf"),
    }
    vfp = loop.shape_source.vfp
    if vfp is not None:  # The loop saw the camera's estimate.
        if measured is not None:
            summary["vfp_final_points"] = measured.tolist()
            summary["vfp_error_mean_m"] = mean_error(measured, final)
            summary["vfp_error_max_m"] = float(np.max(np.linalg.norm(measured - final, axis=1)))
        vfp_context = vfp.GetMyContextFromRoot(context)
        summary["vfp_failed_frames"] = vfp.failed_frames(vfp_context)
        summary["vfp_last_error"] = vfp.last_error(vfp_context)
    links = loop.lcm_link_counts(context)
    if links is not None:
        summary["lcm_links"] = links
    joints = loop.joint_limit_status(context)
    if joints is not None:
        summary["joint_limit_violations"] = int(joints.violations)
        summary["max_joint_speed_fraction"] = float(joints.max_speed_fraction)
        summary["joint_samples"] = int(joints.samples)
    record = _record(scenario, loop, context, plan, summary, measured is not None)
    return RunResult(summary=summary, record=record)


def _record(
    scenario: Scenario, loop: ClosedLoop, context, plan, summary: dict, measured: bool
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
