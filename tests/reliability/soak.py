"""Soak: one mass-spring closed loop driven through a cycle of desired shapes for many control
iterations, with its MCAP log; memory, speed and the log's completeness at the end.

    .venv/bin/python tests/reliability/soak.py --iterations 100000 [--out DIR]

The loop is `build_diagram`'s, from scenario U1 of ``diagrams/mass_spring.yaml``. Whenever the
planner is done with a desired shape (converged, or out of its 20 K iteration budget) it is
retargeted to the next of U, mirrored U, S, mirrored S, M, mirrored M (then U again), placed as
U1's desired shape: each plan starts from the shape the last one left. The diagram's in-memory
VectorLogSinks grow by one sample per tick by design (they feed `simulation.run`'s RunRecord);
the soak clears them at every change of target, so they hold at most one target's ticks.

Memory is the process's resident set (VmRSS of /proc/self/status): at the start (after a
warm-up, so that allocator pools, solver workspaces and import-time caches are in place), every
`sample_every` iterations, and at the end. The log is checked after the end figure is taken (its
reading allocates): `read_run` must give one sample per tick 0..I, a tick period apart, with
the metrics' iteration count, and the summary the soak writes; the file must end with its
summary section (closed cleanly).

This is test code, not part of the package: it qualifies the loop and its log for long runs (a
table row in docs/reliability.md, `make soak`), and reads Linux's /proc.
"""

import argparse
import dataclasses
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from dlo_drake.diagram import ClosedLoop, build_diagram
from dlo_drake.io.mcap_log import read_run
from dlo_drake.io.mcap_reader import read_json_metadata
from dlo_drake.planning.iteration_scheme import is_converged
from dlo_drake.scenario import Scenario, load_scenario
from dlo_drake.task import make_shape, task_shapes

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"
SCENARIO = "U1"
# The soak is not one closed-loop run: its results are the log's metadata "soak", not a summary.
SOAK_METADATA = "soak"
# (family, mirrored) of the desired shapes, in the order the soak cycles through them.
DESIRED_CYCLE = (("U", False), ("U", True), ("S", False), ("S", True), ("M", False), ("M", True))


def resident_kib(field: str = "VmRSS") -> int:
    """This process's resident memory in KiB, from /proc/self/status (VmRSS now, VmHWM peak)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"/proc/self/status has no {field} line")


@dataclasses.dataclass(frozen=True)
class LogCheck:
    """What the soak's log holds: its size, samples, and whether it is whole."""

    bytes: int
    samples: int
    complete: bool  # Closed cleanly: the file ends with its summary section.
    ticks_consecutive: bool  # Sample k at k periods, for k = 0..I.
    every_tick_counted: bool  # The metrics' iteration: +1 a tick, or 1 on a new target.
    iterations_logged: int  # The iterations the metrics count, over all targets.
    targets_logged: int  # The targets the metrics count (the last one unfinished).
    mean_ocp_solve_time_s: float
    summary: dict | None  # The results the soak wrote (metadata "soak"), as read back.
    read_time_s: float


@dataclasses.dataclass(frozen=True)
class SoakResult:
    """A finished soak. Memory in KiB; times in s."""

    iterations: int  # Control iterations in all, warm-up included.
    warmup_iterations: int
    targets_finished: int  # Desired shapes the planner was done with.
    targets_reached: int  # Of those, the ones converged (e_mean below the threshold).
    max_iterations_on_target: int
    # The most samples the VectorLogSinks held beyond the current target's ticks (1 on the
    # first target, which also holds tick 0; they are cleared at each new target).
    max_stale_sink_samples: int
    rss_start_kib: int  # After the warm-up.
    rss_end_kib: int
    rss_peak_kib: int  # VmHWM at the end (before the log is read).
    rss_samples: list[tuple[int, int]]  # (iteration, VmRSS) every `sample_every` iterations.
    wall_time_s: float  # The whole loop, warm-up included.
    measured_wall_time_s: float  # After the warm-up.
    measured_cpu_time_s: float  # This process's CPU time after the warm-up.
    log: LogCheck

    @property
    def iterations_per_s(self) -> float:
        """Control iterations per second of wall time after the warm-up."""
        return (self.iterations - self.warmup_iterations) / self.measured_wall_time_s

    @property
    def cpu_time_per_iteration_s(self) -> float:
        """CPU time per control iteration after the warm-up (not slowed by other processes)."""
        return self.measured_cpu_time_s / (self.iterations - self.warmup_iterations)

    @property
    def rss_growth_kib(self) -> int:
        """The highest VmRSS sampled after the warm-up (the end included) minus the start."""
        return (
            max(kib for _, kib in [*self.rss_samples, (0, self.rss_end_kib)]) - self.rss_start_kib
        )

    def line(self) -> str:
        """One line with the figures."""
        mib = 1.0 / 1024.0
        return (
            f"soak: {self.iterations} iterations, {self.targets_reached} of "
            f"{self.targets_finished} targets reached; RSS {self.rss_start_kib * mib:.1f} -> "
            f"{self.rss_end_kib * mib:.1f} MiB (at most {self.rss_growth_kib:+d} KiB; peak "
            f"{self.rss_peak_kib * mib:.1f} MiB); {self.iterations_per_s:.0f} iterations/s "
            f"({1e3 / self.iterations_per_s:.2f} ms each; CPU "
            f"{1e3 * self.cpu_time_per_iteration_s:.2f} ms, of which OCP solve "
            f"{1e3 * self.log.mean_ocp_solve_time_s:.2f} ms); wall {self.wall_time_s:.1f} s; log "
            f"{self.log.bytes / 1e6:.1f} MB, {self.log.samples} samples, "
            f"{'complete' if self.log.complete else 'INCOMPLETE'}"
        )


def desired_cycle(scenario: Scenario) -> list[np.ndarray]:
    """The desired shapes (N, 2) in m of DESIRED_CYCLE, placed as the scenario's desired one."""
    params = scenario.dlo_params()
    return [
        make_shape(
            dataclasses.replace(scenario.task.desired, family=family, mirror=mirrored),
            params,
            f"soak desired {family}{' mirrored' if mirrored else ''}",
        )
        for family, mirrored in DESIRED_CYCLE
    ]


class _Soak:
    """Drives a built loop through the desired shapes (the state of one soak)."""

    def __init__(
        self, loop: ClosedLoop, shapes: list[np.ndarray], period: float, clear_sinks: bool
    ):
        self.loop = loop
        self.clear_sinks = clear_sinks
        self.shapes = shapes
        self.period = period
        self.simulator = Simulator(loop.diagram)
        self.root = self.simulator.get_mutable_context()
        self.planner_context = loop.planner.GetMyMutableContextFromRoot(self.root)
        self.done_port = loop.planner.GetOutputPort("done")
        self.next_shape = 1
        self.finished = 0
        self.reached = 0
        self.max_iterations_on_target = 0
        self.simulator.set_monitor(self._monitor)

    def _at_tick(self, context) -> bool:
        ticks = context.get_time() / self.period
        return abs(ticks - round(ticks)) < 1e-9

    def _monitor(self, context):
        # Done is tested at control ticks only, as simulation.run does.
        if self._at_tick(context) and self.done_port.Eval(self.planner_context)[0] > 0.5:
            return EventStatus.ReachedTermination(self.loop.planner, "done with the target")
        return EventStatus.Succeeded()

    def iterations_run(self) -> int:
        """Control iterations run: one per tick before the current time."""
        return round(self.root.get_time() / self.period)

    def advance(self, iterations: int) -> None:
        """Run until `iterations` in all. A target the planner is done with is followed by the
        next one before the loop goes on (so a target done at the end is not counted)."""
        while self.iterations_run() < iterations:
            if self._at_tick(self.root) and self.done_port.Eval(self.planner_context)[0] > 0.5:
                self._next_target()
            self.simulator.AdvanceTo(iterations * self.period)

    def stale_sink_samples(self) -> int:
        """Samples in the VectorLogSinks beyond the current target's iterations."""
        held = max(sink.FindLog(self.root).num_samples() for sink in self._sinks())
        return held - self.loop.planner.plan(self.planner_context).progress.total_iterations

    def _sinks(self):
        loop = self.loop
        return (
            loop.points_log,
            loop.status_log,
            loop.targets_log,
            loop.poses_log,
            loop.commands_log,
            loop.solver_log,
        )

    def _next_target(self) -> None:
        planner, context = self.loop.planner, self.planner_context
        plan = planner.plan(context)
        points = planner.GetInputPort("dlo_points").Eval(context).reshape(-1, 2)
        self.finished += 1
        self.reached += is_converged(points, plan.shapes[-1], plan.settings)
        self.max_iterations_on_target = max(
            self.max_iterations_on_target, plan.progress.total_iterations
        )
        planner.retarget(context, self.shapes[self.next_shape])
        self.next_shape = (self.next_shape + 1) % len(self.shapes)
        if self.clear_sinks:
            for sink in self._sinks():
                sink.FindMutableLog(self.root).Clear()


def check_log(path: Path, iterations: int, period: float) -> LogCheck:
    """Read the soak's log back and check it holds every tick 0..`iterations` and the summary."""
    start = time.perf_counter()
    record = read_run(path)
    soak_summary = read_json_metadata(path, SOAK_METADATA)
    with open(path, "rb") as stream:
        complete = make_reader(stream).get_summary() is not None
    read_time = time.perf_counter() - start
    samples = len(record.times)
    ticks_consecutive = samples == iterations + 1 and np.allclose(
        record.times, np.arange(samples) * period, rtol=0.0, atol=1e-6
    )
    # The metrics' iteration counts the iterations on the current target: +1 a tick, and back
    # to 1 at the first tick of the next target.
    counted = np.array([metrics["iteration"] for metrics in record.metrics], dtype=int)
    restarts = np.flatnonzero((counted[1:] == 1) & (counted[:-1] != 0)) + 1
    every_tick_counted = (
        samples > 0
        and counted[0] == 0
        and bool(np.all((np.diff(counted) == 1) | (counted[1:] == 1)))
    )
    solve_times = [metrics["ocp_solve_time_s"] for metrics in record.metrics[1:]]
    return LogCheck(
        bytes=path.stat().st_size,
        samples=samples,
        complete=complete,
        ticks_consecutive=bool(ticks_consecutive),
        every_tick_counted=every_tick_counted,
        iterations_logged=int(counted[restarts - 1].sum() + counted[-1]) if samples else 0,
        targets_logged=len(restarts) + 1 if samples else 0,
        mean_ocp_solve_time_s=float(np.mean(solve_times)) if solve_times else float("nan"),
        summary=soak_summary,
        read_time_s=read_time,
    )


def run_soak(
    iterations: int,
    log_path: Path,
    *,
    warmup_iterations: int = 500,
    sample_every: int = 500,
    progress: Callable[[str], None] | None = None,
    clear_sinks: bool = True,
) -> SoakResult:
    """Run the soak for `iterations` control iterations, logging to `log_path`.

    The log's summary says how the soak ended ("completed", or "failed"/"interrupted" with the
    error as the reason; the error is raised again).

    Args:
        iterations: control iterations in all (> warmup_iterations).
        log_path: the MCAP log to write.
        warmup_iterations: iterations before the start memory figure.
        sample_every: iterations between memory samples and progress lines.
        progress: called with a one-line report every `sample_every` iterations.
        clear_sinks: clear the diagram's VectorLogSinks at each new target (False shows what
            keeping them costs: about 640 B an iteration).
    """
    if not 0 < warmup_iterations < iterations:
        raise ValueError(f"need 0 < warmup_iterations < iterations, got {warmup_iterations}")
    scenario = load_scenario(MASS_SPRING, SCENARIO)
    period = scenario.controller.period
    initial, _ = task_shapes(scenario, SCENARIO)
    shapes = desired_cycle(scenario)
    loop = build_diagram(scenario, initial, shapes[0], log_path=log_path)
    soak = _Soak(loop, shapes, period, clear_sinks)
    summary = {"scenario": "soak", "iterations_requested": iterations}
    try:
        start = time.perf_counter()
        soak.simulator.Initialize()
        soak.advance(warmup_iterations)
        rss_start = resident_kib()
        measured_start = last_time = time.perf_counter()
        cpu_start = time.process_time()
        samples = [(warmup_iterations, rss_start)]
        stale = soak.stale_sink_samples()
        done = warmup_iterations
        while done < iterations:
            mark = min(iterations, done + sample_every)
            soak.advance(mark)
            now = time.perf_counter()
            samples.append((mark, resident_kib()))
            stale = max(stale, soak.stale_sink_samples())
            if progress is not None:
                progress(
                    f"soak: {mark}/{iterations} iterations, {(mark - done) / (now - last_time):.0f}"
                    f" it/s, {soak.reached} of {soak.finished} targets reached, "
                    f"VmRSS {samples[-1][1] / 1024:.1f} MiB"
                )
            done, last_time = mark, now
        end, cpu_end = time.perf_counter(), time.process_time()
        rss_end, rss_peak = resident_kib(), resident_kib("VmHWM")
        summary |= {
            "outcome": "completed",
            "reason": f"ran {iterations} control iterations through {soak.finished} desired "
            f"shapes ({soak.reached} reached)",
            "rss_start_kib": rss_start,
            "rss_end_kib": rss_end,
            "wall_time_s": end - start,
        }
    except KeyboardInterrupt:
        summary |= {"outcome": "interrupted", "reason": "interrupted by the user"}
        raise
    except Exception as error:
        summary |= {"outcome": "failed", "reason": f"{type(error).__name__}: {error}"}
        raise
    finally:
        summary |= {
            "iterations": soak.iterations_run(),
            "targets_finished": soak.finished,
            "targets_reached": soak.reached,
        }
        loop.logger.write_final(soak.root)
        loop.logger.write_json_metadata(SOAK_METADATA, summary)
        loop.logger.close()
    return SoakResult(
        iterations=iterations,
        warmup_iterations=warmup_iterations,
        targets_finished=soak.finished,
        targets_reached=soak.reached,
        max_iterations_on_target=soak.max_iterations_on_target,
        max_stale_sink_samples=stale,
        rss_start_kib=rss_start,
        rss_end_kib=rss_end,
        rss_peak_kib=rss_peak,
        rss_samples=samples,
        wall_time_s=end - start,
        measured_wall_time_s=end - measured_start,
        measured_cpu_time_s=cpu_end - cpu_start,
        log=check_log(log_path, iterations, period),
    )


def rss_tolerance_kib(iterations: int) -> int:
    """The VmRSS growth a soak of `iterations` may show: 2 MiB (the allocator's own swings,
    about 0.7 MiB here) plus 20 B an iteration (the MCAP writer keeps one ~550 B chunk index per
    ~100 samples, for the file's summary section)."""
    return 2048 + iterations * 20 // 1024


def problems(result: SoakResult) -> list[str]:
    """What is wrong with a soak (empty when it behaved as expected)."""
    log, tolerance = result.log, rss_tolerance_kib(result.iterations)
    checks = (
        (
            result.rss_growth_kib < tolerance,
            f"VmRSS grew up to {result.rss_growth_kib} KiB (tolerance {tolerance})",
        ),
        (
            result.max_stale_sink_samples <= 1,
            f"the VectorLogSinks held {result.max_stale_sink_samples} samples of earlier targets",
        ),
        (
            result.targets_finished > 0 and result.targets_reached == result.targets_finished,
            f"{result.targets_reached} of {result.targets_finished} targets reached",
        ),
        (log.complete, "the log has no summary section (not closed)"),
        (
            log.ticks_consecutive,
            f"the log holds {log.samples} samples, not ticks 0..{result.iterations}",
        ),
        (
            log.every_tick_counted and log.iterations_logged == result.iterations,
            f"the log's metrics count {log.iterations_logged} iterations",
        ),
        (
            log.targets_logged == result.targets_finished + 1,
            f"the log's metrics count {log.targets_logged} targets",
        ),
        (
            log.summary is not None and log.summary.get("outcome") == "completed",
            f"the log's summary is {log.summary}",
        ),
    )
    return [message for ok, message in checks if not ok]


def soak_row(iterations: int, tmp_dir: Path, progress: Callable[[str], None] | None = None) -> dict:
    """The soak as a row of docs/reliability.md: {case, fault, expected, observed, figures,
    passed}; the log goes to `tmp_dir`, `progress` gets a line every 2 % of the run."""
    result = run_soak(
        iterations,
        Path(tmp_dir) / "soak.mcap",
        warmup_iterations=min(1000, iterations // 4),
        sample_every=max(iterations // 50, 100),
        progress=progress,
    )
    found = problems(result)
    mib = 1.0 / 1024.0
    return {
        "case": f"soak, {iterations} iterations",
        "fault": f"{iterations} control iterations on the mass-spring plant, the desired shape "
        "cycling U, mirrored U, S, mirrored S, M, mirrored M",
        "expected": f"VmRSS growth < {rss_tolerance_kib(iterations)} KiB after warm-up, every "
        "target reached, the log complete (every tick, the summary)",
        "observed": (
            f"VmRSS {result.rss_start_kib * mib:.1f} -> {result.rss_end_kib * mib:.1f} MiB "
            f"(at most {result.rss_growth_kib:+d} KiB); "
            f"{result.targets_reached} of {result.targets_finished} targets reached; log "
            f"{result.log.samples} samples, {'complete' if result.log.complete else 'incomplete'}"
            + "".join(f"; {problem}" for problem in found)
        ),
        "figures": (
            f"{result.iterations_per_s:.0f} iterations/s ({1e3 / result.iterations_per_s:.2f} "
            f"ms each; CPU {1e3 * result.cpu_time_per_iteration_s:.2f} ms, of which OCP solve "
            f"{1e3 * result.log.mean_ocp_solve_time_s:.2f} ms); wall "
            f"{result.wall_time_s:.0f} s; log {result.log.bytes / 1e6:.1f} MB"
        ),
        "passed": not found,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=100_000)
    parser.add_argument("--warmup", type=int, default=1000, help="iterations before RSS start")
    parser.add_argument("--out", type=Path, help="keep the log in this directory")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        out = args.out or Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        result = run_soak(
            args.iterations,
            out / "soak.mcap",
            warmup_iterations=args.warmup,
            sample_every=max(args.iterations // 50, 100),
            progress=lambda line: print(line, file=sys.stderr, flush=True),
        )
    print(result.line())


if __name__ == "__main__":
    main()
