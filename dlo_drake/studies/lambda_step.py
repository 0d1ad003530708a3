"""The ISG step lambda = 1..100 mm in 1 mm steps x U1, U2, L1, L2, S1, S2, M1, M2 (the paper's
Figs. 22-23): 800 runs with this project's controller; where e_mean starts to fail and how the
iterations fall as lambda grows.
"""

import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.studies.base import RunMaker
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    COLORS,
    converged_of,
    count_converged,
    has_result,
    limit_of,
    markdown_table,
    matching,
    mm,
    report_header,
    save_figure,
)

NAME = "lambda"
TITLE = "ISG step lambda = 1..100 mm (Figs. 22-23)"
IN_ALL = True
PAPER = True
LAMBDA_SCENARIOS = ("U1", "U2", "L1", "L2", "S1", "S2", "M1", "M2")
LAMBDA_STEPS_MM = tuple(range(1, 101))
PAPER_LAMBDA_STEADY_MM = 50


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Each scenario at each step."""
    return [
        maker.spec(
            scenario,
            {"isg": {"step": step_mm / 1000.0}},
            f"{scenario}/{step_mm}mm",
            controller="ours",
            initial=int(scenario[1:]),
            step_mm=step_mm,
        )
        for scenario in LAMBDA_SCENARIOS
        for step_mm in LAMBDA_STEPS_MM
    ]


def lambda_failures(summaries: list[dict]) -> dict:
    """Where e_mean starts to fail as lambda grows: per scenario the smallest lambda (mm) that
    did not converge and the number that did, and overall counts per 10 mm band."""
    per_scenario = {}
    for scenario in LAMBDA_SCENARIOS:
        runs = sorted(matching(summaries, scenario=scenario), key=lambda s: s["step_mm"])
        failed = [s["step_mm"] for s in runs if not s.get("converged")]
        per_scenario[scenario] = {
            "runs": len(runs),
            "converged": count_converged(runs),
            "first_failure_mm": failed[0] if failed else None,
            "failures_mm": failed,
            "converged_up_to_50": count_converged([s for s in runs if s["step_mm"] <= 50]),
            "converged_above_50": count_converged([s for s in runs if s["step_mm"] > 50]),
        }
    bands = {}
    band_errors = {}
    for low in range(1, 101, 10):
        runs = [s for s in summaries if low <= s.get("step_mm", 0) <= low + 9]
        bands[f"{low}-{low + 9}"] = (count_converged(runs), len(runs))
        errors = [s["e_mean_m"] for s in runs if has_result(s)]
        band_errors[f"{low}-{low + 9}"] = statistics.fmean(errors) if errors else None
    halves = {
        "up_to_50": converged_of([s for s in summaries if s.get("step_mm", 0) <= 50]),
        "above_50": converged_of([s for s in summaries if s.get("step_mm", 0) > 50]),
    }
    return {
        "per_scenario": per_scenario,
        "bands": bands,
        "band_errors": band_errors,
        "halves": halves,
    }


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figures (written to `out`)."""
    figures = [
        _lambda_error_figure(summaries, limits, out / "lambda_error.png"),
        _lambda_iterations_figure(summaries, out / "lambda_iterations.png"),
    ]
    failures = lambda_failures(summaries)
    lines = report_header("The ISG step lambda (Figs. 22-23)", "lambda", summaries, meta)
    first = [v["first_failure_mm"] for v in failures["per_scenario"].values()]
    first_any = min((v for v in first if v is not None), default=None)
    lines += [
        "lambda = 1..100 mm in 1 mm steps on U1, U2, L1, L2, S1, S2, M1, M2 (our initial shapes "
        "1 and 2), DLO1, N = 10. Paper: e_mean steady for lambda < "
        f"{PAPER_LAMBDA_STEADY_MM} mm and failures beyond; iterations fall as lambda grows; M1 "
        "above 1400 iterations for lambda < 10 mm.",
        "",
        f"Ours: the first non-converged run is at lambda = {first_any} mm"
        if first_any is not None
        else "Ours: every run converged",
        "",
    ]
    (low_ok, low_n), (high_ok, high_n) = failures["halves"].values()
    lines[-2] += (
        f" ({low_ok} of {low_n} runs converged for lambda <= 50 mm, {high_ok} of {high_n} above)"
    )
    lines[-2] += "."
    heavy = sorted(
        (s for s in summaries if has_result(s) and s["iterations"] > 1400),
        key=lambda s: (s["scenario"], s["step_mm"]),
    )
    lines += [
        "Iterations fall as lambda grows (figure below). Runs above 1400 iterations (the paper's "
        "M1 exceeded 1400 for lambda < 10 mm): "
        + (
            ", ".join(f"{s['scenario']} at {s['step_mm']} mm ({s['iterations']})" for s in heavy)
            if heavy
            else "none"
        )
        + ".",
        "",
    ]
    lines += [
        "![e_mean against lambda](lambda_error.png)",
        "",
        "![iterations against lambda](lambda_iterations.png)",
        "",
        "Converged runs per 10 mm band of lambda (8 scenarios x 10 steps):",
        "",
        markdown_table(
            ["lambda (mm)", *failures["bands"]],
            [
                ["converged", *(f"{c}/{n}" for c, n in failures["bands"].values())],
                ["mean e_mean (mm)", *(mm(v) for v in failures["band_errors"].values())],
            ],
        ),
        "",
    ]
    rows = []
    for scenario, info in failures["per_scenario"].items():
        runs = {s["step_mm"]: s for s in matching(summaries, scenario=scenario)}

        def iterations(step, runs=runs):
            s = runs.get(step)
            return s["iterations"] if s and has_result(s) else "-"

        some = next(iter(runs.values()), None)
        limit = limit_of(limits, some) if some else None
        shown = info["failures_mm"][:8]
        more = len(info["failures_mm"]) - len(shown)
        rows.append(
            [
                scenario,
                f"{info['converged_up_to_50']}/50",
                f"{info['converged_above_50']}/50",
                ", ".join(map(str, shown)) + (f" (+{more} more)" if more > 0 else "") or "none",
                iterations(1),
                iterations(10),
                iterations(50),
                iterations(100),
                mm(limit) if limit is not None else "-",
            ]
        )
    lines += [
        markdown_table(
            [
                "scenario",
                "converged 1-50 mm",
                "converged 51-100 mm",
                "lambdas that failed (mm)",
                "iterations at 1 mm",
                "10 mm",
                "50 mm",
                "100 mm",
                "limit (mm)",
            ],
            rows,
        ),
        "",
    ]
    return "\n".join(lines), figures


def _lambda_error_figure(summaries, limits, path: Path) -> Path:
    figure, grid = plt.subplots(2, 4, figsize=(13, 5.2), sharex=True, sharey=True)
    for axes, scenario in zip(grid.T.reshape(-1), LAMBDA_SCENARIOS, strict=True):
        runs = sorted(
            (s for s in matching(summaries, scenario=scenario) if has_result(s)),
            key=lambda s: s["step_mm"],
        )
        if not runs:
            continue
        steps = np.array([s["step_mm"] for s in runs])
        errors = np.array([s["e_mean_m"] * 1e3 for s in runs])
        failed = np.array([not s["converged"] for s in runs])
        axes.plot(steps, errors, color=COLORS[scenario[0]], lw=1)
        axes.plot(steps[failed], errors[failed], "x", color="k", ms=4, label="not converged")
        axes.axhline(runs[0]["threshold_m"] * 1e3, color="k", ls="--", lw=0.8)
        limit = limit_of(limits, runs[0])
        if limit is not None:
            axes.axhline(limit * 1e3, color="tab:green", ls=":", lw=1.2)
        axes.set_title(scenario, fontsize=9)
        axes.grid(alpha=0.3)
    for axes in grid[-1]:
        axes.set_xlabel("lambda (mm)")
    for axes in grid[:, 0]:
        axes.set_ylabel("final e_mean (mm)")
    grid[0, 0].legend(fontsize=7, title="-- threshold, : limit", title_fontsize=7)
    return save_figure(figure, path)


def _lambda_iterations_figure(summaries, path: Path) -> Path:
    figure, axes = plt.subplots(figsize=(8, 3.8))
    for scenario in LAMBDA_SCENARIOS:
        runs = sorted(
            (s for s in matching(summaries, scenario=scenario) if has_result(s)),
            key=lambda s: s["step_mm"],
        )
        axes.semilogy(
            [s["step_mm"] for s in runs],
            [max(s["iterations"], 1) for s in runs],
            color=COLORS[scenario[0]],
            ls="-" if scenario.endswith("1") else "--",
            lw=1,
            label=scenario,
        )
    axes.set_xlabel("lambda (mm)")
    axes.set_ylabel("iterations")
    axes.grid(alpha=0.3, which="both")
    axes.legend(fontsize=7, ncol=4)
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    failures = lambda_failures(summaries)
    first = [v["first_failure_mm"] for v in failures["per_scenario"].values()]
    first = [v for v in first if v is not None]
    text = (
        f"- [lambda](lambda.md): {count_converged(summaries)} of {len(summaries)} runs "
        "converged; "
        + (f"the first failure at lambda = {min(first)} mm" if first else "no failure")
    )
    text += " ({} of {} converged up to 50 mm, {} of {} above)".format(
        *failures["halves"]["up_to_50"], *failures["halves"]["above_50"]
    )
    return [text + f" (paper: steady below {PAPER_LAMBDA_STEADY_MM} mm, failures beyond)."]
