"""Simulate a scenario's closed loop with Drake's Simulator, in the regime its plant sets
(as fast as possible, paced, or at the wall clock's rate with real arms)."""

import dataclasses
import time
import typing
from pathlib import Path

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from dlo_drake import stop
from dlo_drake.diagram import ClosedLoop, build_diagram
from dlo_drake.metrics import mean_error
from dlo_drake.outcome import Outcome
from dlo_drake.perception.vfp_system import ShapeSourceError
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.run_outputs import LOG_NAME, write_run_outputs
from dlo_drake.scenario import Scenario
from dlo_drake.status import is_set
from dlo_drake.summarize import Failure, RunResult, summarize
from dlo_drake.task import plant_initial_shape, task_shapes

# After a watchdog fault, the held measured positions are commanded this long before the run
# stops, s.
_HOLD_AFTER_FAULT = 0.05


def run(
    scenario: Scenario,
    *,
    name: str = "scenario",
    progress: typing.Callable[[dict], None] | None = None,
    out_dir: Path | None = None,
    log_path: Path | None = None,
    meshcat: Meshcat | None = None,
) -> RunResult:
    """Run `scenario` until converged, out of iterations, failed or interrupted.

    The summary's `outcome` (dlo_drake.outcome.Outcome) says which, and its `reason` why;
    whatever the outcome, the summary describes the state reached.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        progress: called about once a second of wall time with {iteration, budget, kappa, K,
            e_mean_m}.
        out_dir: write all of the run's outputs there (dlo_drake.run_outputs): its log
            run.mcap, summary.json and the figures. The directory must exist.
        log_path: write only the MCAP log, there (not with `out_dir`).
        meshcat: draw the run live in this Meshcat.

    The log, when there is one, is closed whatever happens, with the summary when the run
    ended (an exception from a bug leaves it readable, without a summary).
    """
    if out_dir is not None:
        if log_path is not None:
            raise ValueError("run(): give out_dir or log_path, not both")
        log_path = Path(out_dir) / LOG_NAME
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
        simulated = _simulate(scenario, name, loop, progress)
        write_run_outputs(
            simulated.run, logger=loop.logger, context=simulated.context, out_dir=out_dir
        )
        return simulated.run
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
    loop.connect()  # With real arms: waits (wall clock) for the links and the drivers' guard.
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
                failure = Failure(Outcome.INTERRUPTED, "interrupted by the user")
    except EquilibriumError as error:
        failure = Failure(Outcome.PLANT_FAILED, str(error))
    except ShapeSourceError as error:
        failure = Failure(Outcome.SHAPE_SOURCE_FAILED, str(error))
    except KeyboardInterrupt:
        failure = Failure(Outcome.INTERRUPTED, "interrupted by the user")
    if fault_since[0] is not None:
        failure = Failure(
            Outcome.FAULT,
            loop.fault_message(simulator.get_context()) + "; the arms hold their last commands",
        )
    wall_time = time.perf_counter() - start
    context = simulator.get_context()
    return _Simulated(summarize(scenario, name, loop, context, wall_time, failure), context)
