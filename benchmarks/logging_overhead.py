"""Cost of the MCAP run log per control iteration: the same scenario with and without it.

Runs alternate (without, with, without, ...) so that both see the same machine load; the
figure is the median per-iteration wall time of each and their ratio.

    .venv/bin/python benchmarks/logging_overhead.py [--scenario L1] [--num-points 10 80]
"""

import argparse
import statistics
import tempfile
from pathlib import Path

from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

ROOT = Path(__file__).parents[1]


def per_iteration(scenario, name: str, log_path: Path | None) -> float:
    """Wall time of the closed loop per iteration, in s."""
    summary = run(scenario, name=name, log_path=log_path).summary
    return summary["wall_time_s"] / max(summary["iterations"], 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="L1")
    parser.add_argument("--num-points", type=int, nargs="+", default=[10, 80])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print("| N | without log (us/it) | with log (us/it) | overhead |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as directory:
        log = Path(directory) / "run.mcap"
        for n in args.num_points:
            scenario = load_scenario(
                ROOT / "diagrams" / "mass_spring.yaml",
                args.scenario,
                "{dlo: {num_points: %d}}" % n,
            )
            per_iteration(scenario, args.scenario, None)  # warm-up
            without, with_log = [], []
            for _ in range(args.repeats):
                without.append(per_iteration(scenario, args.scenario, None))
                with_log.append(per_iteration(scenario, args.scenario, log))
            a, b = statistics.median(without), statistics.median(with_log)
            print(f"| {n} | {a * 1e6:.0f} | {b * 1e6:.0f} | {100 * (b / a - 1):+.1f} % |")


if __name__ == "__main__":
    main()
