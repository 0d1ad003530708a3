"""Opposite concavity: the scenarios OC1..OC4, each starting from its desired shape mirrored
across its chord, with this project's controller and the paper's (8 runs)."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.planning.isg import generate_intermediary_shapes
from dlo_drake.studies.base import CONTROLLERS, RunMaker, controller_sections
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    CONTROLLER_LABELS,
    controllers_of,
    count_converged,
    error_cell,
    first_match,
    has_result,
    limit_of,
    markdown_table,
    matching,
    min_segment_ratio,
    mm,
    report_header,
    save_figure,
)

NAME = "concavity"
TITLE = "Opposite concavity OC1..OC4"
IN_ALL = True
PAPER = True
CONCAVITY_SCENARIOS = ("OC1", "OC2", "OC3", "OC4")


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """One run per opposite-concavity scenario and controller."""
    return [
        maker.spec(
            scenario, controller_sections(rate), f"{controller}/{scenario}", controller=controller
        )
        for controller, rate in CONTROLLERS.items()
        for scenario in CONCAVITY_SCENARIOS
    ]


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figure (written to `out`)."""
    figures = [_concavity_figure(summaries, out / "concavity_shapes.png")]
    lines = report_header("Opposite concavity: OC1..OC4", "concavity", summaries, meta)
    lines += [
        "Each starts from its desired shape mirrored across its chord (U, S, L and a half sine "
        "wave), DLO1, N = 10, lambda = 10 mm. The paper shows one such case in simulation (its "
        "Fig. 12a) without a number, and reports hardware cases (its real cable, 10 mm "
        "threshold) below 12.5 mm; there is no simulated figure to compare with. Each runs with "
        "this project's controller and the paper's; the figure shows ours.",
        "",
        "![shapes](concavity_shapes.png)",
        "",
    ]
    rows = []
    for s in summaries:
        ok = has_result(s)
        limit = limit_of(limits, s)
        rows.append(
            [
                s["scenario"],
                CONTROLLER_LABELS.get(s.get("controller"), "?"),
                s.get("desired_shape", "?"),
                s["outcome"],
                error_cell(s),
                mm(s["e_std_m"]) if ok else "-",
                mm(limit) if limit is not None else "-",
                s["iterations"] if ok else "-",
                s["num_shapes"] if ok else "-",
                f"{min_segment_ratio(s):.3f}" if ok else "-",
            ]
        )
    lines += [
        markdown_table(
            [
                "scenario",
                "controller",
                "desired",
                "outcome",
                "e_mean (mm)",
                "e_std (mm)",
                "limit (mm)",
                "iterations",
                "K",
                "min segment / l_s of the plan",
            ],
            rows,
        ),
        "",
    ]
    return "\n".join(lines), figures


def _concavity_figure(summaries, path: Path) -> Path:
    figure, grid = plt.subplots(2, 2, figsize=(10, 8))
    for axes, scenario in zip(grid.reshape(-1), CONCAVITY_SCENARIOS, strict=True):
        s = first_match(summaries, scenario=scenario, controller="ours")
        axes.set_title(scenario if s is None else f"{scenario}: {s['outcome']}", fontsize=9)
        if s is None or not has_result(s):
            continue
        settled = np.asarray(s["settled_initial_points"])
        desired = np.asarray(s["desired_points"])
        shapes = generate_intermediary_shapes(settled, desired, s["step_m"], method=s["method"])
        for index, shape in enumerate(shapes[:-1]):
            axes.plot(
                *shape.T,
                color="tab:blue",
                lw=0.6,
                alpha=0.35,
                label="intermediary (ISG)" if index == 0 else None,
            )
        axes.plot(*settled.T, "o-", color="red", ms=3, label="initial (settled)")
        axes.plot(*desired.T, "s-", color="green", ms=3, label="desired")
        axes.plot(*np.asarray(s["final_points"]).T, ".-", color="black", ms=4, label="final")
        axes.set_aspect("equal")
        axes.grid(alpha=0.3)
        axes.set_xlabel("x (m)")
        axes.set_ylabel("y (m)")
        axes.text(
            0.02,
            0.02,
            f"e_mean {mm(s['e_mean_m'])} mm, {s['iterations']} iterations",
            transform=axes.transAxes,
            fontsize=8,
        )
    grid[0, 0].legend(fontsize=7, loc="best")
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    lines = []
    for controller in controllers_of(summaries):
        runs = matching(summaries, controller=controller)
        lines.append(
            f"- [concavity](concavity.md), {CONTROLLER_LABELS[controller]}: "
            f"{count_converged(runs)} of {len(runs)} opposite-concavity runs converged: "
            + ", ".join(f"{s['scenario']} {error_cell(s)} mm" for s in runs)
            + "."
        )
    return lines
