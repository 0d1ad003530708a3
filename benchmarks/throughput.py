"""Throughput: simulated control iterations per second and whole scenarios per minute, running
every scenario of diagrams/mass_spring.yaml with `dlo_drake.simulation.run`, serially in this
process and on a pool of worker processes (concurrent.futures.ProcessPoolExecutor).

A scenario's time is everything `run` does: building the diagram (the plant settles its
initial shape, the planner plans), the closed loop, and the summary and record. Serial and pool
passes alternate. The pool is started and warmed (each worker imports Drake and runs one short
scenario) before its passes are timed; its start-up is reported apart.

    .venv/bin/python benchmarks/throughput.py [--workers 2] [--repeats 2]
"""

import argparse
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

from common import SCENARIO_FILE, load, log, summarize


def run_named(name: str, num_points: int | None = None) -> dict:
    """Run one scenario of diagrams/mass_spring.yaml; the few fields throughput needs."""
    from dlo_drake.simulation import run

    start = time.perf_counter()
    summary = run(load(name, num_points), name=name).summary
    return {
        "scenario": name,
        "iterations": summary.iterations,
        "outcome": summary.outcome,
        "loop_wall_s": summary.wall_time_s,
        "run_wall_s": time.perf_counter() - start,
    }


def _warm(delay: float) -> int:
    import os

    run_named("U1")
    time.sleep(delay)  # so that every worker takes one warm-up task
    return os.getpid()


def _pass(names, executor=None) -> dict:
    start = time.perf_counter()
    if executor is None:
        results = [run_named(name) for name in names]
    else:
        results = list(executor.map(run_named, names))
    wall = time.perf_counter() - start
    iterations = sum(r["iterations"] for r in results)
    return {
        "wall_s": wall,
        "iterations": iterations,
        "iterations_per_s": iterations / wall,
        "scenarios_per_min": 60.0 * len(names) / wall,
        "outcomes": {r["scenario"]: r["outcome"] for r in results},
    }


def measure(repeats: int, workers: int = 2, names=None) -> dict:
    from dlo_drake.scenario import scenario_names

    names = list(names or scenario_names(SCENARIO_FILE))
    run_named("U1")  # warm this process too
    start = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as executor:
        pids = set(executor.map(_warm, [0.5] * workers))
        startup = time.perf_counter() - start
        serial, pool = [], []
        for repeat in range(repeats):
            serial.append(_pass(names))
            pool.append(_pass(names, executor))
            log(
                f"throughput pass {repeat + 1}/{repeats}: serial {serial[-1]['wall_s']:.1f} s, "
                f"pool {pool[-1]['wall_s']:.1f} s"
            )
    return {
        "scenarios": names,
        "workers": workers,
        "distinct_worker_pids": len(pids),
        "repeats": repeats,
        "pool_startup_s": startup,
        "iterations_per_pass": serial[0]["iterations"],
        "serial": {
            "wall_s": summarize(p["wall_s"] for p in serial),
            "iterations_per_s": summarize(p["iterations_per_s"] for p in serial),
            "scenarios_per_min": summarize(p["scenarios_per_min"] for p in serial),
        },
        "pool": {
            "wall_s": summarize(p["wall_s"] for p in pool),
            "iterations_per_s": summarize(p["iterations_per_s"] for p in pool),
            "scenarios_per_min": summarize(p["scenarios_per_min"] for p in pool),
        },
        "speedup": summarize(s["wall_s"] / p["wall_s"] for s, p in zip(serial, pool, strict=True)),
        "outcomes": serial[0]["outcomes"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    print(json.dumps(measure(args.repeats, args.workers), indent=2))


if __name__ == "__main__":
    main()
