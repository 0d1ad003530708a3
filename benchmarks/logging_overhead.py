"""Cost of the MCAP run log per control iteration, measured two ways.

- Difference: the same scenario with and without the log, runs alternating (without, with,
  without, ...) so that both see the same machine load; the median per-iteration wall time of
  each and the median (min-max) of the ratio of each pair, minus 1. On a loaded machine this
  difference of two noisy totals is noisy itself.
- Direct: in a third run of each repeat, the logger's publish callback (port evaluation,
  metrics, encoding, writing) is timed inside `Simulator.AdvanceTo`: its share x of that run's
  loop wall time, the overhead x / (1 - x) over the rest of the loop, and its time per sample.
  All come from one run, so load mostly cancels out.

    .venv/bin/python benchmarks/logging_overhead.py [--scenario L1] [--num-points 10 80]
"""

import argparse
import tempfile
from pathlib import Path

from common import load, summarize
from iteration_cost import timed_stages

from dlo_drake.io.mcap_log import McapLogger
from dlo_drake.simulation import run


def per_iteration(scenario, name: str, log_path: Path | None) -> float:
    """Wall time of the closed loop per iteration, in s."""
    summary = run(scenario, name=name, log_path=log_path).summary
    return summary.wall_time_s / max(summary.iterations, 1)


def measure(scenario_name: str, num_points: int, repeats: int) -> dict:
    """Per-iteration wall time without and with the MCAP log, over interleaved pairs."""
    scenario = load(scenario_name, num_points)
    with tempfile.TemporaryDirectory() as directory:
        log_path = Path(directory) / "run.mcap"
        per_iteration(scenario, scenario_name, None)  # warm-up
        without, with_log, share, per_sample = [], [], [], []
        for _ in range(repeats):
            without.append(per_iteration(scenario, scenario_name, None))
            with_log.append(per_iteration(scenario, scenario_name, log_path))
            totals, calls = {"logger": 0.0}, {"logger": 0}
            with timed_stages(totals, calls, {"logger": (McapLogger, "_publish")}):
                summary = run(scenario, name=scenario_name, log_path=log_path).summary
            share.append(totals["logger"] / summary.wall_time_s)
            per_sample.append(totals["logger"] / max(calls["logger"], 1))
        size = log_path.stat().st_size
    iterations = run(scenario, name=scenario_name).summary.iterations
    return {
        "scenario": scenario_name,
        "num_points": num_points,
        "repeats": repeats,
        "iterations": iterations,
        "without_log": summarize(without),
        "with_log": summarize(with_log),
        "overhead": summarize(b / a - 1.0 for a, b in zip(without, with_log, strict=True)),
        "logger_share_direct": summarize(share),
        # The logger's time over the rest of the loop: comparable to the difference's overhead.
        "overhead_direct": summarize(x / (1.0 - x) for x in share),
        "logger_per_sample_direct": summarize(per_sample),
        "log_bytes_per_iteration": size / max(iterations, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="L1")
    parser.add_argument("--num-points", type=int, nargs="+", default=[10, 80])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print("| N | without log (us/it) | with log (us/it) | overhead | overhead (direct) |")
    print("|---|---|---|---|---|")
    for n in args.num_points:
        r = measure(args.scenario, n, args.repeats)
        a, b = r["without_log"]["median"], r["with_log"]["median"]
        direct = 100 * r["overhead_direct"]["median"]
        print(
            f"| {n} | {a * 1e6:.0f} | {b * 1e6:.0f} | {100 * r['overhead']['median']:+.1f} % | "
            f"{direct:.1f} % |"
        )


if __name__ == "__main__":
    main()
