"""Simulate a scenario's closed loop with Drake's Simulator and summarize the run."""

import dataclasses
import time
import typing

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from dlo_drake.diagram import ClosedLoop, build_diagram
from dlo_drake.metrics import mean_error, std_error
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.scenario import Scenario
from dlo_drake.task import task_shapes


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A finished closed-loop run.

    Attributes:
        summary: the fields of summary.json (see `summarize`).
        times: (T,) control tick times in s.
        points: (T, N, 2) the shape the controller saw at each tick, in m.
        kappas: (T,) the 1-based target index worked on at each tick.
        shapes: (K, N, 2) the planned shapes, in m.
    """

    summary: dict
    times: np.ndarray
    points: np.ndarray
    kappas: np.ndarray
    shapes: np.ndarray


def run(
    scenario: Scenario,
    *,
    name: str = "scenario",
    progress: typing.Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run `scenario` until converged, out of iterations, failed or interrupted.

    The summary's `outcome` says which: "converged", "budget_exhausted", "plant_failed" (no
    equilibrium found; `reason` has the message) or "interrupted" (Ctrl-C or SIGTERM raised
    KeyboardInterrupt). Whatever the outcome, the summary describes the state reached.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        progress: called as progress(iteration, budget) about once a second of wall time.
    """
    initial, desired = task_shapes(scenario, name)
    loop = build_diagram(scenario, initial, desired)
    simulator = Simulator(loop.diagram)
    diagram_context = simulator.get_mutable_context()
    planner_context = loop.planner.GetMyContextFromRoot(diagram_context)
    done_port = loop.planner.GetOutputPort("done")
    last_report = [time.perf_counter()]

    def monitor(root_context):
        if done_port.Eval(planner_context)[0] > 0.5:
            return EventStatus.ReachedTermination(loop.planner, "done")
        if progress is not None and time.perf_counter() - last_report[0] > 1.0:
            last_report[0] = time.perf_counter()
            plan = loop.planner.plan(planner_context)
            progress(plan.progress.total_iterations, plan.settings.iteration_budget)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    budget = loop.planner.plan(planner_context).settings.iteration_budget
    start = time.perf_counter()
    failure = None
    try:
        # The monitor ends the run when done; the horizon only bounds it (one tick more than
        # the budget, plus the half-period plant update).
        simulator.AdvanceTo((budget + 2) * scenario.controller.period)
    except EquilibriumError as error:
        failure = ("plant_failed", str(error))
    except KeyboardInterrupt:
        failure = ("interrupted", "interrupted by the user")
    wall_time = time.perf_counter() - start
    return _result(scenario, name, loop, simulator, wall_time, failure)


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
    final = (
        loop.plant.GetOutputPort("dlo_points")
        .Eval(loop.plant.GetMyContextFromRoot(context))
        .reshape(-1, 2)
    )
    settled = loop.plant.settled_initial_points()
    status = loop.controller.GetOutputPort("solver_status").Eval(
        loop.controller.GetMyContextFromRoot(context)
    )
    points_log = loop.points_log.FindLog(context)
    status_log = loop.status_log.FindLog(context)
    e_mean = mean_error(final, loop.desired_points)
    converged = bool(e_mean < scenario.threshold())
    if failure is not None:
        outcome, reason = failure
    elif converged:
        outcome, reason = "converged", "e_mean below the threshold"
    else:
        outcome, reason = "budget_exhausted", "the iteration budget ran out above the threshold"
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
        "failed_solves": int(status[2]),
        "num_points": scenario.dlo.num_points,
        "dlo_length_m": scenario.dlo.length,
        "step_m": scenario.isg.step,
        "initial_points": loop.initial_points.tolist(),
        "settled_initial_points": settled.tolist(),
        "desired_points": loop.desired_points.tolist(),
        "final_points": final.tolist(),
    }
    return RunResult(
        summary=summary,
        times=points_log.sample_times(),
        points=points_log.data().T.reshape(len(points_log.sample_times()), -1, 2),
        kappas=status_log.data()[0].astype(int),
        shapes=plan.shapes,
    )
