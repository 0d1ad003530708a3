"""Cost of one closed-loop control iteration, by stage, as N grows.

Each stage's pure function is wrapped with a timer while a whole scenario runs in Drake's
Simulator; the timers only count while `Simulator.AdvanceTo` runs, so the plant's initial
settling and the planner's initial plan (both before the loop starts) are left out. The rest of
the per-iteration wall time is the diagram and Simulator overhead (event dispatch, port
evaluation, the LeafSystem callbacks' own Python, the loggers). Each repeat runs the scenario
twice, side by side: once with the timers (the breakdown) and once without (the total, which
the timers would inflate slightly). Figures are medians over repeats, in microseconds per
control iteration, with their min-max over repeats.

    .venv/bin/python benchmarks/iteration_cost.py [--num-points 8 10 ... 200] [--repeats 3]
"""

import argparse
import contextlib
import json
import math
import time
from pathlib import Path

import numpy as np
from common import ROOT, SCENARIO_FILE, load, log, recorded_run, summarize

from dlo_drake import simulation as simulation_module
from dlo_drake.control import controller as controller_module
from dlo_drake.control.ocp import ShapeControlProblem
from dlo_drake.planning import isg_system
from dlo_drake.plants.mass_spring import MassSpringModel
from dlo_drake.scenario import scenario_names
from dlo_drake.shapes import FAMILIES, ShapeError, family_shape
from dlo_drake.task import task_shapes

NUM_POINTS = [8, 10, 14, 20, 40, 80, 140, 200]
STAGES = {
    "plant_equilibrium": (MassSpringModel, "equilibrium"),
    "ocp_solve": (ShapeControlProblem, "solve"),
    "jacobian": (controller_module, "diminishing_rigidity_jacobian"),
    "jacobian_correction": (controller_module, "broyden_update"),
    "planner_scheme": (isg_system, "advance"),
}


class _GatedSimulator:
    """A Simulator whose AdvanceTo opens the stage timers' gate while it runs."""

    def __init__(self, simulator, gate: list):
        self._simulator = simulator
        self._gate = gate

    def __getattr__(self, name):
        return getattr(self._simulator, name)

    def AdvanceTo(self, time):
        self._gate[0] = True
        try:
            return self._simulator.AdvanceTo(time)
        finally:
            self._gate[0] = False


@contextlib.contextmanager
def timed_stages(totals: dict, calls: dict, stages: dict | None = None):
    """Wrap each stage's function (`stages`: name -> (owner, attribute), STAGES by default) so
    that its calls inside AdvanceTo add their wall time to totals[stage] (and count in
    calls[stage])."""
    stages = STAGES if stages is None else stages
    gate = [False]
    originals = {}
    for stage, (owner, attribute) in stages.items():
        original = getattr(owner, attribute, None)
        if original is None:  # renamed by a refactor: leave it in the overhead
            log(f"iteration_cost: {owner.__name__}.{attribute} not found, not timed")
            continue
        originals[stage] = original

        def wrapper(*args, _original=original, _stage=stage, **kwargs):
            if not gate[0]:
                return _original(*args, **kwargs)
            start = time.perf_counter()
            try:
                return _original(*args, **kwargs)
            finally:
                totals[_stage] += time.perf_counter() - start
                calls[_stage] += 1

        setattr(owner, attribute, wrapper)
    real_simulator = getattr(simulation_module, "Simulator", None)
    if real_simulator is not None:
        simulation_module.Simulator = lambda diagram: _GatedSimulator(real_simulator(diagram), gate)
    else:  # no Simulator to gate: time every call (includes the initial settling)
        gate[0] = True
    try:
        yield
    finally:
        for stage, original in originals.items():
            owner, attribute = stages[stage]
            setattr(owner, attribute, original)
        if real_simulator is not None:
            simulation_module.Simulator = real_simulator


def measure(num_points: int, scenario_name: str, repeats: int) -> dict:
    """Per-iteration stage costs (s) for one scenario at N points, over repeats."""
    plain, instrumented = [], []
    summary = None
    for _ in range(repeats):
        _, result = recorded_run(scenario_name, num_points)
        summary = result.summary
        plain.append(summary.wall_time_s / max(summary.iterations, 1))
        totals = dict.fromkeys(STAGES, 0.0)
        calls = dict.fromkeys(STAGES, 0)
        with timed_stages(totals, calls):
            _, timed = recorded_run(scenario_name, num_points)
        iterations = max(timed.summary.iterations, 1)
        row = {stage: total / iterations for stage, total in totals.items()}
        row["calls"] = {stage: count / iterations for stage, count in calls.items()}
        row["total_instrumented"] = timed.summary.wall_time_s / iterations
        row["diagram_overhead"] = row["total_instrumented"] - sum(row[s] for s in STAGES)
        instrumented.append(row)
    result = {
        "scenario": scenario_name,
        "num_points": num_points,
        "iterations": summary.iterations,
        "outcome": summary.outcome,
        "e_mean_mm": 1e3 * summary.e_mean_m,
        "total": summarize(plain),
        "total_instrumented": summarize(r["total_instrumented"] for r in instrumented),
        "diagram_overhead": summarize(r["diagram_overhead"] for r in instrumented),
        "calls_per_iteration": instrumented[-1]["calls"],
    }
    for stage in STAGES:
        result[stage] = summarize(r[stage] for r in instrumented)
    return result


def fit_exponent(ns, values) -> float:
    """Least-squares slope of log(value) against log(N)."""
    ns, values = np.asarray(ns, float), np.asarray(values, float)
    keep = values > 0
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns[keep]), np.log(values[keep]), 1)[0])


def growth(rows: list[dict]) -> dict:
    """Fitted growth of each figure with N: the log-log exponent over all N and over N >= 40,
    and the affine fit total = a + b N (s, s per point)."""
    ns = [r["num_points"] for r in rows]
    out = {}
    for key in ["total", "diagram_overhead", *STAGES]:
        values = [r[key]["median"] for r in rows]
        large = [(n, v) for n, v in zip(ns, values, strict=True) if n >= 40]
        out[key] = {
            "exponent_all": fit_exponent(ns, values),
            "exponent_n_ge_40": fit_exponent(*zip(*large, strict=True)) if len(large) > 1 else None,
        }
    slope, intercept = np.polyfit(ns, [r["total"]["median"] for r in rows], 1)
    out["affine_total"] = {"fixed_s": float(intercept), "per_point_s": float(slope)}
    return out


def shape_fit_check(num_points: list[int]) -> dict:
    """Whether every shape family, and every scenario of diagrams/mass_spring.yaml, can be
    sampled with N points (a curve holds N points only if it is long enough)."""
    failures = []
    for n in num_points:
        for family in FAMILIES:
            for length in (0.7, 0.5, 0.35):  # DLO1, DLO2, the hardware cable
                try:
                    family_shape(family, length, n)
                except ShapeError as error:
                    failures.append({"N": n, "family": family, "L": length, "error": str(error)})
        for name in scenario_names(SCENARIO_FILE):
            try:
                task_shapes(load(name, n), name)
            except ValueError as error:
                failures.append({"N": n, "scenario": name, "error": str(error)[:200]})
    return {
        "num_points": num_points,
        "families": list(FAMILIES),
        "lengths_m": [0.7, 0.5, 0.35],
        "scenarios": scenario_names(SCENARIO_FILE),
        "failures": failures,
    }


def _exponents(fit: dict) -> str:
    text = f"{fit['exponent_all']:.2f}"
    if fit.get("exponent_n_ge_40") is not None:
        text += f", {fit['exponent_n_ge_40']:.2f} for N>=40"
    return text


def plot(rows_by_scenario: dict, fits: dict, path: Path) -> None:
    """Log-log plot of the per-iteration cost against N, with the fitted exponents."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(10.5, 5.0))
    for index, (name, rows) in enumerate(rows_by_scenario.items()):
        ns = [r["num_points"] for r in rows]
        total = np.array([[r["total"][k] for k in ("median", "min", "max")] for r in rows]) * 1e6
        axis.errorbar(
            ns,
            total[:, 0],
            yerr=[total[:, 0] - total[:, 1], total[:, 2] - total[:, 0]],
            marker="o",
            linewidth=2,
            capsize=3,
            label=f"{name} total (exponent {_exponents(fits[name]['total'])})",
        )
        if index == 0:
            for stage in ["plant_equilibrium", "ocp_solve", "diagram_overhead", "planner_scheme"]:
                axis.plot(
                    ns,
                    [r[stage]["median"] * 1e6 for r in rows],
                    linestyle="--",
                    marker=".",
                    label=f"{name} {stage} ({fits[name][stage]['exponent_all']:.2f})",
                )
    first = next(iter(rows_by_scenario.values()))
    ns = np.array([r["num_points"] for r in first], float)
    anchor = first[-1]["total"]["median"] * 1e6
    axis.plot(ns, anchor * ns / ns[-1], color="grey", linewidth=0.8, label="linear in N (ref.)")
    axis.set_xscale("log")
    axis.set_yscale("log")
    axis.set_xlabel("N (points)")
    axis.set_ylabel("wall time per control iteration (us)")
    axis.set_title("Closed-loop iteration cost (median of repeats, min-max bars)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def benchmark(scenarios: list[str], num_points: list[int], repeats: int) -> dict:
    """All of section 1: the rows per scenario and N, fits and the shape check."""
    rows = {}
    for name in scenarios:
        rows[name] = []
        for n in num_points:
            rows[name].append(measure(n, name, repeats))
            r = rows[name][-1]
            log(f"iteration cost {name} N={n}: {r['total']['median'] * 1e6:.0f} us/it")
    fits = {name: growth(r) for name, r in rows.items()}
    return {
        "scenarios": scenarios,
        "repeats": repeats,
        "rows": rows,
        "growth": fits,
        "shape_fit": shape_fit_check(num_points),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-points", type=int, nargs="+", default=NUM_POINTS)
    parser.add_argument("--scenario", nargs="+", default=["L1"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "iteration_cost.json")
    parser.add_argument("--plot", type=Path, default=None, help="also write a log-log PNG")
    args = parser.parse_args()
    result = benchmark(args.scenario, args.num_points, args.repeats)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    if args.plot:
        plot(result["rows"], result["growth"], args.plot)
    columns = ["total", "plant_equilibrium", "ocp_solve", "jacobian", "jacobian_correction"]
    columns += ["planner_scheme", "diagram_overhead"]
    print("| scenario | N | iterations | " + " | ".join(columns) + " |  (us per iteration)")
    print("|" + "---|" * (len(columns) + 3))
    for name, rows in result["rows"].items():
        for row in rows:
            cells = [f"{row[c]['median'] * 1e6:.0f}" for c in columns]
            print(f"| {name} | {row['num_points']} | {row['iterations']} | " + " | ".join(cells))
        exponent = result["growth"][name]["total"]["exponent_all"]
        if math.isfinite(exponent):
            print(f"\n{name}: total grows as N^{exponent:.2f}")


if __name__ == "__main__":
    main()
