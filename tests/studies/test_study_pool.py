import io
import json
import os
import sys
import time
from pathlib import Path

import pytest

from dlo_drake.studies.pool import (
    BackendError,
    Progress,
    Runner,
    RunSpec,
    comparable,
    error_summary,
    execute,
)

MASS_SPRING = Path(__file__).parents[2] / "diagrams" / "mass_spring.yaml"


def spec(name, override=None, **params):
    return RunSpec(str(MASS_SPRING), name, override, study="test", params={"run_id": name} | params)


# L1 is the slowest of these (about 160 iterations), so with two workers the fast runs after it
# finish first: completion order differs from submission order.
SPECS = [
    spec("L1"),
    spec("M1"),
    spec("OC4", '{"isg": {"step": 0.03}}'),
    spec("U2", '{"isg": {"method": "linear"}}'),
]


@pytest.fixture(scope="module")
def serial():
    with Runner(1, progress=False) as runner:
        return runner.run(SPECS)


@pytest.fixture(scope="module")
def pool():
    with Runner(2, progress=False) as runner:
        yield runner


def test_pool_matches_serial_run(serial, pool):
    """A two-process pool gives exactly the serial summaries, wall-time fields aside."""
    parallel = pool.run(SPECS)
    assert [comparable(s) for s in parallel] == [comparable(s) for s in serial]
    assert all(s["outcome"] != "error" for s in serial)


def test_pool_returns_results_in_submission_order(pool):
    """Results come back in submission order whatever order the runs finish in."""
    finished = []
    results = pool.run(SPECS, on_result=lambda index, summary: finished.append(index))
    assert [s["run_id"] for s in results] == [s.params["run_id"] for s in SPECS]
    assert sorted(finished) == list(range(len(SPECS)))


def test_failing_run_is_recorded_as_error_without_stopping_the_sweep(pool):
    """A run that raises in its worker becomes an "error" summary with the message."""
    specs = [spec("M1"), spec("NoSuchScenario"), spec("OC4", '{"isg": {"step": 0.05}}')]
    results = pool.run(specs)
    assert [s["outcome"] == "error" for s in results] == [False, True, False]
    assert "NoSuchScenario" in results[1]["reason"]
    assert results[1]["scenario"] == "NoSuchScenario" and results[1]["converged"] is False
    assert results[0]["converged"] and results[2]["e_mean_m"] > 0


def test_dead_worker_is_recorded_as_error_after_a_retry():
    """A worker process that dies (here by os._exit) is retried once, then recorded as an error."""
    with Runner(2, progress=False) as runner:
        results = runner.map(os._exit, [3], on_error=lambda item, message: message)
    assert results[0].startswith("BrokenProcessPool") and "2 times" in results[0]


def test_an_interrupted_sweep_stops_its_running_runs_at_their_next_step():
    """Ctrl-C in the parent (here: KeyboardInterrupt from the first result's callback) cancels
    what has not started and stops a run in flight at its next step, so the sweep ends within
    seconds, not when that run would have (L1 with an unreachable threshold and a budget of
    millions of iterations: tens of minutes)."""
    endless = spec("L1", "{controller: {threshold: 1.0e-12, budget_per_shape: 1000000}}")
    specs = [spec("M1"), endless, spec("OC4"), spec("U2")]

    def interrupt(index, summary):
        raise KeyboardInterrupt

    start = time.monotonic()
    with Runner(2, progress=False) as runner:
        with pytest.raises(KeyboardInterrupt):
            runner.run(specs, on_result=interrupt)
        workers = list(runner._executor._processes.values())
    assert time.monotonic() - start < 120.0
    assert workers and not any(worker.is_alive() for worker in workers)


def test_summary_carries_study_parameters_and_settings():
    """A run's summary holds summary.json's fields, the controller settings and the spec's."""
    summary = execute(spec("M1", '{"controller": {"broyden_rate": 0.0}}', step_mm=10))
    assert summary["scenario"] == "M1" and summary["study"] == "test"
    assert summary["step_mm"] == 10 and summary["broyden_rate"] == 0.0
    assert summary["dlo_diameter_m"] == 0.007 and "final_points" in summary
    json.dumps(summary)  # JSON-serializable as it is


def test_error_summary_has_the_summary_fields():
    """An error summary has the same keys as a run's, with no measurements."""
    summary = error_summary(spec("X"), "RuntimeError: boom")
    assert summary["outcome"] == "error" and summary["reason"] == "RuntimeError: boom"
    assert summary["e_mean_m"] is None and summary["run_id"] == "X"


def test_progress_line_counts_errors_and_estimates_time():
    """The progress line shows done/total, the errors and an ETA."""
    stream = io.StringIO()
    progress = Progress(4, "demo", stream)
    for failed in (False, True, False, False):
        progress.update(failed)
    progress.close()
    lines = stream.getvalue().splitlines()
    assert lines[-1].startswith("demo [") and "4/4 100%" in lines[-1]
    assert "1 error" in lines[-1] and "ETA" in lines[-1]


def test_runner_rejects_bad_options():
    """An unknown backend or a worker count below 1 is a BackendError."""
    with pytest.raises(BackendError, match="--backend"):
        Runner(2, "dask")
    with pytest.raises(BackendError, match="--workers"):
        Runner(0)


def test_ray_backend_without_ray_says_how_to_install(monkeypatch):
    """--backend ray without Ray installed fails with the pip command to fix it."""
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(BackendError, match="pip install"):
        Runner(2, "ray")


def test_ray_backend_matches_local(serial, monkeypatch):
    """A local Ray instance gives exactly the serial summaries, in order."""
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'dlo-drake[cluster]')")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    with Runner(2, "ray", progress=False) as runner:
        results = runner.run(SPECS[1:])
    assert [comparable(s) for s in results] == [comparable(s) for s in serial[1:]]
