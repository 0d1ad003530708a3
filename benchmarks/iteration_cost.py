"""Cost of one closed-loop control iteration, by stage, as N grows.

Each stage's pure function is wrapped with a timer while a whole scenario runs in Drake's
Simulator; the rest of the per-iteration wall time is the diagram and Simulator overhead (event
dispatch, port evaluation, the LeafSystem callbacks' own Python). All figures are medians over
repeats, in microseconds per control iteration, measured side by side in one process.

    .venv/bin/python benchmarks/iteration_cost.py [--num-points 10 80] [--repeats 3]
"""

import argparse
import contextlib
import json
import statistics
import time
from pathlib import Path

from dlo_drake.control import controller as controller_module
from dlo_drake.control.ocp import ShapeControlProblem
from dlo_drake.planning import isg_system
from dlo_drake.plants.mass_spring import MassSpringModel
from dlo_drake.scenario import load_scenario
from dlo_drake.simulation import run

ROOT = Path(__file__).parents[1]
STAGES = {
    "plant_equilibrium": (MassSpringModel, "equilibrium"),
    "ocp_solve": (ShapeControlProblem, "solve"),
    "jacobian": (controller_module, "diminishing_rigidity_jacobian"),
    "planner_scheme": (isg_system, "advance"),
}


@contextlib.contextmanager
def timed_stages(totals: dict):
    """Wrap each stage's function so that its calls add their wall time to totals[stage]."""
    originals = {}
    for stage, (owner, attribute) in STAGES.items():
        original = getattr(owner, attribute)
        originals[stage] = original

        def wrapper(*args, _original=original, _stage=stage, **kwargs):
            start = time.perf_counter()
            try:
                return _original(*args, **kwargs)
            finally:
                totals[_stage] += time.perf_counter() - start

        setattr(owner, attribute, wrapper)
    try:
        yield
    finally:
        for stage, (owner, attribute) in STAGES.items():
            setattr(owner, attribute, originals[stage])


def measure(num_points: int, scenario_name: str, repeats: int) -> dict:
    """Per-iteration stage costs (us) for one scenario at N points, medians over repeats."""
    scenario = load_scenario(
        ROOT / "diagrams" / "mass_spring.yaml",
        scenario_name,
        "{dlo: {num_points: %d}}" % num_points,
    )
    samples = []
    for _ in range(repeats):
        totals = dict.fromkeys(STAGES, 0.0)
        with timed_stages(totals):
            summary = run(scenario, name=scenario_name).summary
        iterations = max(summary["iterations"], 1)
        row = {stage: 1e6 * total / iterations for stage, total in totals.items()}
        row["total"] = 1e6 * summary["wall_time_s"] / iterations
        row["diagram_overhead"] = row["total"] - sum(row[stage] for stage in STAGES)
        row["iterations"] = summary["iterations"]
        samples.append(row)
    result = {key: statistics.median(sample[key] for sample in samples) for key in samples[0]}
    result["spread_total"] = max(s["total"] for s in samples) - min(s["total"] for s in samples)
    result["num_points"] = num_points
    result["scenario"] = scenario_name
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-points", type=int, nargs="+", default=[10, 20, 40, 80])
    parser.add_argument("--scenario", default="L1")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "iteration_cost.json")
    args = parser.parse_args()
    rows = [measure(n, args.scenario, args.repeats) for n in args.num_points]
    args.out.write_text(json.dumps(rows, indent=2) + "\n")
    columns = [
        "num_points",
        "iterations",
        "total",
        "plant_equilibrium",
        "ocp_solve",
        "jacobian",
        "planner_scheme",
        "diagram_overhead",
    ]
    print("| " + " | ".join(columns) + " |  (us per control iteration, median)")
    print("|" + "---|" * len(columns))
    for row in rows:
        print(
            "| "
            + " | ".join(
                f"{row[c]:.0f}" if isinstance(row[c], float) else str(row[c]) for c in columns
            )
            + " |"
        )


if __name__ == "__main__":
    main()
