"""Parallel sweeps of closed-loop runs: in process, on a local process pool, or on Ray.

A run is described by a `RunSpec`, plain strings and numbers (the scenario file's path, the
scenario's name, an override string and the study's parameters), never by Drake objects: every
Drake object of a run is built in the process that runs it. `Runner.run(specs)` returns one
summary per spec, in submission order whatever order the runs finish in; the simulation is
deterministic, so a parallel sweep gives the summaries of a serial one (up to the wall-time
fields, `WALL_TIME_FIELDS`).

A run that raises is recorded as a summary with outcome "error" and the message in `reason`
(the traceback in `traceback`); the sweep goes on. A worker process that dies (a crash, the
out-of-memory killer) breaks a local pool: the pool is restarted and the runs it held are run
again, and a run that was in flight at two such breaks is recorded as an error.

Backends:

- "local" (the default): `concurrent.futures.ProcessPoolExecutor` with the "spawn" start
  method, `workers` processes; with `workers == 1`, in this process, one run after another.
- "ray": Ray tasks (one CPU each). Connects to the cluster at `RAY_ADDRESS` when that variable
  is set, else starts a local Ray instance with `num_cpus=workers` (and stops it at the end).
  The nodes need this package installed (`pip install 'dlo-drake[cluster]'`); a scenario file
  that is not at the same path on a node is sent along with the spec.

Progress: a one-line bar with the count, the errors, the elapsed time and an ETA on stderr
(redrawn in place on a terminal, a line every 5 % otherwise).

Ctrl-C (or SIGTERM turned into KeyboardInterrupt, as the command line does) stops a sweep: the
runs not started are cancelled, the local pool's running ones are asked to stop (SIGTERM to its
workers: a simulation ends at its next step, interrupted, its log closed), and
KeyboardInterrupt propagates. Workers ignore SIGINT and leave it to the parent. A script that
runs a local pool needs the usual `if __name__ == "__main__":` guard, as every "spawn" pool
does.
"""

import concurrent.futures
import dataclasses
import hashlib
import multiprocessing
import os
import signal
import sys
import tempfile
import time
import traceback
import typing
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from dlo_drake import stop
from dlo_drake.errors import UserError

BACKENDS = ("local", "ray")
# Summary fields that measure the machine, not the run: left out when runs are compared.
WALL_TIME_FIELDS = ("wall_time_s", "realtime_factor")
# Attempts of one item on a local pool whose worker processes died while it was in flight.
_MAX_ATTEMPTS = 2


class BackendError(UserError):
    """A backend that cannot be used here (Ray not installed, a bad worker count)."""


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One closed-loop run of a sweep: what a worker needs to build and run it.

    Args:
        scenario_file: path of the scenario YAML file.
        name: the scenario's name in that file.
        override: a YAML/JSON mapping applied over the scenario (`load_scenario`), or None.
        study: the study this run belongs to (copied into its summary).
        params: the study's parameters of this run (copied into its summary), e.g.
            {"run_id": "lambda/U1/12", "step_mm": 12}; JSON-serializable values.
        scenario_text: the scenario file's text, used only by a worker on which
            `scenario_file` does not exist (a remote Ray node).
        label: the run's `scenario` in its summary when not `name` (a study that runs one
            scenario with many overrides names each, e.g. "T007").
    """

    scenario_file: str
    name: str
    override: str | None = None
    study: str = ""
    params: dict = dataclasses.field(default_factory=dict)
    scenario_text: str | None = None
    label: str | None = None


def execute(spec: RunSpec) -> dict:
    """Run one spec in this process: its summary (the fields of summary.json), then the
    scenario's controller and DLO settings, then `study`, `override` and `spec.params`.

    Never raises for a failing run (except KeyboardInterrupt): an exception becomes a summary
    with outcome "error" (`error_summary`).
    """
    try:
        # Imported here so that a spawned worker loads Drake only when it runs something.
        from dlo_drake.scenario import load_scenario
        from dlo_drake.simulation import run

        scenario = load_scenario(_scenario_path(spec), spec.name, spec.override)
        summary = run(scenario, name=spec.label or spec.name).summary.to_dict()
        settings = {
            "broyden_rate": scenario.controller.broyden_rate,
            "stop": scenario.controller.stop,
            "controller_period_s": scenario.controller.period,
            "dlo_diameter_m": scenario.dlo.diameter,
            "dlo_youngs_modulus_pa": scenario.dlo.youngs_modulus,
        }
    except Exception as error:
        return error_summary(
            spec, f"{type(error).__name__}: {error}", traceback.format_exc(limit=8)
        )
    if summary["outcome"] == "interrupted":
        # The simulation turns Ctrl-C into a summary; a sweep stops instead.
        raise KeyboardInterrupt
    return {**summary, **settings, **spec_fields(spec)}


def error_summary(spec: RunSpec, message: str, trace: str = "") -> dict:
    """The summary of a run that failed with `message`: outcome "error", no measurements."""
    return {
        "scenario": spec.label or spec.name,
        "method": None,
        "outcome": "error",
        "reason": message,
        "interrupted": False,
        "converged": False,
        "iterations": None,
        "iteration_budget": None,
        "num_shapes": None,
        "e_mean_m": None,
        "e_std_m": None,
        "threshold_m": None,
        "wall_time_s": None,
        "traceback": trace,
        **spec_fields(spec),
    }


def spec_fields(spec: RunSpec) -> dict:
    """The fields a run's summary takes from its spec: study, override and params."""
    return {"study": spec.study, "override": spec.override, **spec.params}


def _scenario_path(spec: RunSpec) -> str:
    """The spec's scenario file, written to a temporary file from its text on a node that does
    not have it."""
    if Path(spec.scenario_file).is_file() or spec.scenario_text is None:
        return spec.scenario_file
    folder = Path(tempfile.gettempdir()) / "dlo_drake_scenarios"
    folder.mkdir(exist_ok=True)
    digest = hashlib.sha256(spec.scenario_text.encode()).hexdigest()[:16]
    path = folder / f"{digest}_{Path(spec.scenario_file).name}"
    if not path.is_file():
        path.write_text(spec.scenario_text)
    return str(path)


def comparable(summary: dict) -> dict:
    """A summary without its wall-time fields, for comparing runs across machines or loads."""
    return {key: value for key, value in summary.items() if key not in WALL_TIME_FIELDS}


def _worker_init() -> None:
    """Spawned workers leave Ctrl-C to the parent, which stops the sweep cleanly; the parent's
    SIGTERM asks a worker's running simulation to stop at its next step (`dlo_drake.stop`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_worker)


def _stop_worker(signum, frame) -> None:
    """A worker's SIGTERM: stop the running simulation cleanly; with none running, exit."""
    if not stop.request():
        raise SystemExit(128 + signum)


class Progress:
    """A progress line on a stream: done / total, errors, elapsed time and ETA."""

    def __init__(self, total: int, label: str, stream=None, enabled: bool = True):
        self.total = total
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and total > 0
        self.tty = self.enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self.errors = 0
        self.start = time.perf_counter()
        self._last_draw = 0.0
        self._last_step = -1

    def update(self, failed: bool = False) -> None:
        """Count one finished item."""
        self.done += 1
        self.errors += bool(failed)
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            if now - self._last_draw > 0.1 or self.done == self.total:
                self._last_draw = now
                self.stream.write("\r\x1b[K" + self.line())
                self.stream.flush()
        else:
            step = (20 * self.done) // self.total  # a line every 5 %
            if step != self._last_step:
                self._last_step = step
                self.stream.write(self.line() + "\n")
                self.stream.flush()

    def line(self) -> str:
        """The progress line."""
        elapsed = time.perf_counter() - self.start
        fraction = self.done / self.total if self.total else 1.0
        width = 24
        filled = int(round(width * fraction))
        bar = "#" * filled + "." * (width - filled)
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        errors = f"  {self.errors} error{'s' * (self.errors != 1)}" if self.errors else ""
        return (
            f"{self.label} [{bar}] {self.done}/{self.total} {100 * fraction:3.0f}%  "
            f"elapsed {_clock(elapsed)}  ETA {_clock(eta)}{errors}"
        )

    def close(self) -> None:
        """End the line on a terminal."""
        if self.enabled and self.tty and self.done:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    if seconds != seconds:  # NaN: no estimate yet
        return "--:--"
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"


class Runner:
    """Runs sweeps on one backend; a context manager that owns its pool or Ray instance.

    Args:
        workers: number of parallel runs (default: the machine's CPU count).
        backend: "local" or "ray".
        progress: draw a progress line on stderr (or on `stream`).
        stream: where the progress line goes (default sys.stderr).

    Raises:
        BackendError: an unknown backend, workers < 1, or Ray asked for but not installed.
    """

    def __init__(
        self,
        workers: int | None = None,
        backend: str = "local",
        *,
        progress: bool = True,
        stream=None,
    ):
        if backend not in BACKENDS:
            raise BackendError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        workers = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise BackendError(f"--workers must be an integer >= 1, got {workers!r}")
        self.workers = workers
        self.backend = backend
        self.progress = progress
        self.stream = stream
        self._executor: concurrent.futures.ProcessPoolExecutor | None = None
        self._ray = None
        self._started_ray = False
        if backend == "ray":
            self._ray = _import_ray()

    def __enter__(self) -> "Runner":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Stop the pool (cancelling what has not started) or the Ray instance it started."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None
        if self._started_ray and self._ray is not None and self._ray.is_initialized():
            self._ray.shutdown()
        self._started_ray = False

    @property
    def description(self) -> str:
        """The backend and worker count, for reports."""
        if self.backend == "ray":
            where = os.environ.get("RAY_ADDRESS") or f"a local Ray instance, {self.workers} CPUs"
            return f"ray ({where})"
        if self.workers == 1:
            return "local (in process, serial)"
        return f"local (process pool, {self.workers} workers, spawn)"

    def run(
        self,
        specs: typing.Sequence[RunSpec],
        label: str = "runs",
        on_result: typing.Callable[[int, dict], None] | None = None,
    ) -> list[dict]:
        """The summaries of `specs`, in their order (see `execute`).

        Args:
            specs: the runs.
            label: the progress line's label.
            on_result: called as on_result(index, summary) as each run finishes (in completion
                order).
        """
        return self.map(
            execute,
            specs,
            label=label,
            on_error=lambda spec, message: error_summary(spec, message),
            is_error=lambda summary: summary.get("outcome") == "error",
            on_result=on_result,
        )

    def map(
        self,
        function: typing.Callable,
        items: typing.Sequence,
        *,
        label: str = "tasks",
        on_error: typing.Callable[[typing.Any, str], typing.Any],
        is_error: typing.Callable[[typing.Any], bool] = lambda result: False,
        on_result: typing.Callable[[int, typing.Any], None] | None = None,
    ) -> list:
        """`[function(item) for item in items]` on the backend, in order.

        `function` must be a module-level function and the items and results picklable. An
        exception that reaches the pool (a worker that died, an unpicklable result) becomes
        `on_error(item, message)` in that item's place.
        """
        items = list(items)
        progress = Progress(len(items), label, self.stream, self.progress)
        results: list = [None] * len(items)
        finished = [False] * len(items)

        def record(index: int, result) -> None:
            results[index] = result
            finished[index] = True
            progress.update(is_error(result))
            if on_result is not None:
                on_result(index, result)

        try:
            if self.backend == "ray":
                self._map_ray(function, items, on_error, record)
            elif self.workers == 1:
                for index, item in enumerate(items):
                    try:
                        result = function(item)
                    except Exception as error:
                        result = on_error(item, f"{type(error).__name__}: {error}")
                    record(index, result)
            else:
                self._map_pool(function, items, on_error, record, finished)
        finally:
            progress.close()
        return results

    # ----------------------------------------------------------------------------------------

    def _pool(self) -> concurrent.futures.ProcessPoolExecutor:
        if self._executor is None:
            self._executor = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_init,
            )
        return self._executor

    def _map_pool(self, function, items, on_error, record, finished) -> None:
        attempts = [0] * len(items)
        pending = list(range(len(items)))
        while pending:
            pool = self._pool()
            futures = {pool.submit(function, items[index]): index for index in pending}
            broken = []
            try:
                for future in concurrent.futures.as_completed(futures):
                    index = futures[future]
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        attempts[index] += 1
                        broken.append(index)
                        continue
                    except Exception as error:
                        result = on_error(items[index], f"{type(error).__name__}: {error}")
                    record(index, result)
            except BaseException:
                for future in futures:
                    future.cancel()
                self._stop_workers()
                raise
            if broken:
                # The pool is unusable: start a new one for the runs it held.
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None
                for index in sorted(broken):
                    if attempts[index] >= _MAX_ATTEMPTS:
                        message = (
                            f"BrokenProcessPool: a worker process died (a crash or the "
                            f"out-of-memory killer) while this run was in flight, "
                            f"{attempts[index]} times"
                        )
                        record(index, on_error(items[index], message))
            pending = sorted(index for index in broken if not finished[index])

    def _stop_workers(self) -> None:
        """SIGTERM to the local pool's worker processes (their runs end at the next step)."""
        # ProcessPoolExecutor has no public handle on its processes before Python 3.14.
        for process in list(getattr(self._executor, "_processes", {}).values()):
            if process.is_alive():
                process.terminate()

    def _start_ray(self):
        ray = self._ray
        if ray.is_initialized():
            return ray
        # ray.init replaces the SIGTERM handler; keep the command line's (stop like Ctrl-C).
        previous = signal.getsignal(signal.SIGTERM)
        address = os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(
                address="local",
                num_cpus=self.workers,
                include_dashboard=False,
                log_to_driver=False,
            )
        if previous is not None:
            try:
                signal.signal(signal.SIGTERM, previous)
            except ValueError:  # not the main thread
                pass
        self._started_ray = True
        return ray

    def _map_ray(self, function, items, on_error, record) -> None:
        ray = self._start_ray()
        remote = ray.remote(num_cpus=1)(function)
        references = {remote.remote(item): index for index, item in enumerate(items)}
        waiting = list(references)
        try:
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=len(waiting), timeout=0.2)
                for reference in ready:
                    index = references[reference]
                    try:
                        result = ray.get(reference)
                    except Exception as error:
                        result = on_error(items[index], f"{type(error).__name__}: {error}")
                    record(index, result)
        except BaseException:
            for reference in waiting:
                ray.cancel(reference)
            raise


def _import_ray():
    try:
        import ray
    except ImportError:
        raise BackendError(
            "--backend ray needs Ray, which is not installed in this environment "
            f"({sys.executable}): pip install 'dlo-drake[cluster]' (or 'ray>=2.9'), "
            "or use --backend local"
        ) from None
    return ray
