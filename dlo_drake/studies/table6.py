"""Table 6 of the paper: the four desired shapes U, L, S, M x our five initial shapes (U1..M5),
DLO1, N = 10, lambda = 10 mm, from the scenario file (default `diagrams/mass_spring.yaml`), run
twice: with this project's controller (controller "ours": the online Jacobian correction at its
default rate) and with the paper's (controller "paper": `broyden_rate: 0`), 20 runs each (4 K
with the option `initial_shapes` K). The report puts the paper's Table 6 beside ours and each
shape's reachable limit.
"""

import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.studies.base import (
    CONTROLLERS,
    SHAPES,
    RunMaker,
    controller_sections,
    initial_shapes_of,
)
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    CONTROLLER_LABELS,
    CONTROLLER_SHORT,
    controllers_of,
    count_converged,
    error_cell,
    first_match,
    has_result,
    limit_of,
    markdown_table,
    matching,
    mean_sd,
    mm,
    report_header,
    save_figure,
)

NAME = "table6"
TITLE = "Table 6: four desired shapes x five initial shapes (DLO1, N = 10, 10 mm)"
IN_ALL = True
PAPER = True
# The paper's Table 6, e_mean in mm per initial shape, and its mean and sd per desired shape.
PAPER_TABLE6_MM = {
    "U": (4.05, 4.02, 4.43, 5.34, 4.18),
    "L": (6.55, 6.64, 6.78, 8.07, 8.20),
    "S": (3.79, 4.22, 4.11, 3.56, 3.56),
    "M": (2.75, 4.59, 4.08, 3.46, 1.45),
}
PAPER_TABLE6_STATS_MM = {"U": (4.40, 0.54), "L": (7.24, 0.81), "S": (3.84, 0.30), "M": (3.26, 1.22)}


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Every desired shape from every initial shape (1..K: `initial_shapes`), with each
    controller."""
    specs = []
    indices = initial_shapes_of(options)
    for controller, rate in CONTROLLERS.items():
        sections = controller_sections(rate)
        for shape in SHAPES:
            for index in indices:
                scenario = f"{shape}{index}"
                specs.append(
                    maker.spec(
                        scenario,
                        sections,
                        f"{controller}/{scenario}",
                        controller=controller,
                        initial=index,
                    )
                )
    return specs


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figure (written to `out`)."""
    controllers = controllers_of(summaries)
    labels = CONTROLLER_LABELS
    figures = [_table6_figure(summaries, limits, controllers, out / "table6.png")]
    lines = report_header(
        "Table 6: e_mean for four desired shapes and five initial shapes",
        "table6",
        summaries,
        meta,
    )
    lines += [
        "DLO1 (L = 0.7 m, d = 7 mm, E = 126 MPa), N = 10, lambda = 10 mm, threshold 7 mm. "
        "e_mean in mm; ✗ marks a run that ended above the threshold.",
        "",
        "![e_mean per initial shape](table6.png)",
        "",
    ]
    rows = []
    for shape in SHAPES:
        paper = PAPER_TABLE6_MM[shape]
        mean, sd = PAPER_TABLE6_STATS_MM[shape]
        rows.append(
            [
                shape,
                "paper (Table 6)",
                *(f"{v:.2f}" for v in paper),
                f"{mean:.2f}",
                f"{sd:.2f}",
                "-",
            ]
        )
        for controller in controllers:
            runs = [
                first_match(summaries, controller=controller, desired_shape=shape, initial=i)
                for i in range(1, 6)
            ]
            values = [s["e_mean_m"] * 1e3 for s in runs if s is not None and has_result(s)]
            mean, sd = mean_sd(values)
            present = [s for s in runs if s is not None]
            rows.append(
                [
                    shape,
                    labels[controller],
                    *(error_cell(s) for s in runs),
                    f"{mean:.2f}",
                    f"{sd:.2f}",
                    f"{count_converged(present)}/{len(present)}",
                ]
            )
    lines += [
        markdown_table(
            ["shape", "controller", "1", "2", "3", "4", "5", "mean", "sd", "converged"], rows
        ),
        "",
    ]
    lines += ["### Against the reachable limit", ""]
    rows = []
    for shape in SHAPES:
        some = next((s for s in matching(summaries, desired_shape=shape) if has_result(s)), None)
        limit = limit_of(limits, some) if some else None
        threshold = some["threshold_m"] if some else None
        row = [
            shape,
            f"{PAPER_TABLE6_STATS_MM[shape][0]:.2f}",
            mm(limit) if limit is not None else "-",
            mm(threshold) if threshold else "-",
        ]
        for controller in controllers:
            runs = [s for s in matching(summaries, controller=controller, desired_shape=shape)]
            values = [s["e_mean_m"] for s in runs if has_result(s)]
            row += [
                mm(statistics.fmean(values)) if values else "-",
                f"{statistics.fmean(s['iterations'] for s in runs if has_result(s)):.0f}"
                if values
                else "-",
            ]
        verdict = (
            "-"
            if limit is None or threshold is None
            else ("reachable" if limit < threshold else "**unreachable for any controller**")
        )
        rows.append([*row, verdict])
    header = ["shape", "paper mean", "limit (best any poses)", "threshold"]
    for controller in controllers:
        short = CONTROLLER_SHORT[controller]
        header += [f"{short}: mean e_mean", f"{short}: mean iterations"]
    lines += [
        "The limit is the best e_mean any pair of gripper poses reaches through the plant's "
        "equilibria (offline search, see below); no controller can end below it.",
        "",
        markdown_table([*header, "verdict"], rows),
        "",
    ]
    lines += _table6_findings(summaries, limits, controllers)
    return "\n".join(lines), figures


def _table6_findings(summaries, limits, controllers) -> list[str]:
    lines = ["### Findings", ""]
    for controller in controllers:
        runs = matching(summaries, controller=controller)
        misses = [s for s in runs if has_result(s) and not s["converged"]]
        text = (
            f"- {CONTROLLER_LABELS[controller]}: {count_converged(runs)} of {len(runs)} converged"
        )
        if misses:
            gaps = ", ".join(
                f"{s['scenario']} {mm(s['e_mean_m'])} mm (limit {mm(limit_of(limits, s))})"
                for s in misses
            )
            text += f"; above the threshold: {gaps}"
        lines.append(text + ".")
    for shape in SHAPES:
        misses = [
            s
            for s in matching(summaries, desired_shape=shape)
            if has_result(s) and not s["converged"]
        ]
        if not misses:
            continue
        limit = limit_of(limits, misses[0])
        threshold = misses[0]["threshold_m"]
        if limit is None:
            continue
        paper_above = sum(v > threshold * 1e3 for v in PAPER_TABLE6_MM[shape])
        verdict = (
            f"its limit, {mm(limit)} mm, is {mm(threshold - limit)} mm under the threshold, so "
            "the misses are the controller's, not the plant's: some pair of gripper poses does "
            "reach the threshold"
            if limit < threshold
            else f"its limit, {mm(limit)} mm, is above the threshold: unreachable for any "
            "controller on this plant"
        )
        lines.append(
            f"- {shape}: {len(misses)} run(s) ended above the threshold, at "
            + ", ".join(sorted({mm(s["e_mean_m"]) for s in misses}))
            + f" mm; {verdict}. The paper's own {shape} runs have {paper_above} of 5 above "
            f"{mm(threshold)} mm."
        )
    lines.append("")
    return lines


def _table6_figure(summaries, limits, controllers, path: Path) -> Path:
    figure, axes_row = plt.subplots(1, 4, figsize=(13, 3.4), sharey=True)
    width = 0.8 / (1 + len(controllers))
    x = np.arange(1, 6)
    for axes, shape in zip(axes_row, SHAPES, strict=True):
        axes.bar(
            x - 0.4 + width / 2, PAPER_TABLE6_MM[shape], width, color="0.7", label="paper's Table 6"
        )
        for k, controller in enumerate(controllers, start=1):
            runs = [
                first_match(summaries, controller=controller, desired_shape=shape, initial=i)
                for i in x
            ]
            means = [s["e_mean_m"] * 1e3 if s and has_result(s) else 0.0 for s in runs]
            stds = [s["e_std_m"] * 1e3 if s and has_result(s) else 0.0 for s in runs]
            axes.bar(
                x - 0.4 + width * (k + 0.5),
                means,
                width,
                yerr=stds,
                capsize=2,
                color="tab:blue" if controller == "ours" else "tab:orange",
                label=(
                    "ours (Broyden 0.5)"
                    if controller == "ours"
                    else "paper's controller (Broyden 0)"
                )
                + ": e_mean, e_std whisker",
            )
        some = next((s for s in matching(summaries, desired_shape=shape) if has_result(s)), None)
        if some:
            axes.axhline(some["threshold_m"] * 1e3, color="k", ls="--", lw=1, label="threshold")
            limit = limit_of(limits, some)
            if limit is not None:
                axes.axhline(limit * 1e3, color="tab:green", ls=":", lw=1.5, label="limit")
        axes.set_title(f"{shape} shape")
        axes.set_xticks(x)
        axes.set_xlabel("initial shape")
        axes.grid(axis="y", alpha=0.3)
    axes_row[0].set_ylabel("error (mm)")
    axes_row[-1].legend(fontsize=7, loc="upper right")
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    lines = []
    for controller in ("ours", "paper"):
        runs_of = matching(summaries, controller=controller)
        if not runs_of:
            continue
        means = []
        for shape in SHAPES:
            values = [
                s["e_mean_m"] for s in matching(runs_of, desired_shape=shape) if has_result(s)
            ]
            means.append(
                f"{shape} {mm(statistics.fmean(values)) if values else '-'}"
                f" (paper {PAPER_TABLE6_STATS_MM[shape][0]:.2f})"
            )
        lines.append(
            f"- [table6](table6.md), {CONTROLLER_LABELS[controller]}: mean e_mean per "
            "desired shape "
            + ", ".join(means)
            + f" mm; {count_converged(runs_of)} of {len(runs_of)} converged."
        )
    return lines
