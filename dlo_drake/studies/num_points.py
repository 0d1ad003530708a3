"""The number of points N = 8, 10, 12, 14 x U1, L1, S1, M1 x DLO1, DLO2 (the paper's Figs.
15-17): 32 runs, run twice (controllers "ours" and "paper"); error, iterations and time
against N.
"""

import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.studies.base import CONTROLLERS, DLOS, SHAPES, RunMaker
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    COLORS,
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
    mm,
    report_header,
    save_figure,
)

NAME = "n"
TITLE = "Number of points N = 8..14, DLO1 and DLO2 (Figs. 15-17)"
IN_ALL = True
PAPER = True
N_VALUES = (8, 10, 12, 14)
PAPER_N_CONVERGED = (26, 32)
PAPER_N_MISSES = {8: 0, 10: 1, 12: 2, 14: 3}  # runs above the threshold, out of 8 per N


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Each N, DLO and desired shape from initial shape 1, with each controller."""
    specs = []
    for controller, rate in CONTROLLERS.items():
        for dlo, fields in DLOS.items():
            for num_points in N_VALUES:
                for shape in SHAPES:
                    scenario = f"{shape}1"
                    sections = {"dlo": fields | {"num_points": num_points}}
                    if rate is not None:
                        sections["controller"] = {"broyden_rate": rate}
                    specs.append(
                        maker.spec(
                            scenario,
                            sections,
                            f"{controller}/{dlo}/N{num_points}/{scenario}",
                            controller=controller,
                            dlo=dlo,
                            initial=1,
                        )
                    )
    return specs


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figures (written to `out`)."""
    controllers = controllers_of(summaries)
    figures = [
        _n_error_figure(summaries, controllers, out / "n_error.png"),
        _n_cost_figure(summaries, controllers, out / "n_cost.png"),
    ]
    lines = report_header(
        "Number of points N: error, iterations and time (Figs. 15-17)", "n", summaries, meta
    )
    counts = "; ".join(
        f"**{CONTROLLER_LABELS[c]}: {count_converged(matching(summaries, controller=c))} of "
        f"{len(matching(summaries, controller=c))} converged**"
        for c in controllers
    )
    lines += [
        f"{counts} (paper: {PAPER_N_CONVERGED[0]} of {PAPER_N_CONVERGED[1]}; it adds that all "
        "32 reached the shape). U1, L1, S1, M1 (initial shape 1, straight), lambda = 10 mm; "
        "DLO1 (threshold 7 mm) and DLO2 (L = 0.5 m, d = 4 mm, E = 100 MPa, threshold 5 mm).",
        "",
        "![e_mean and e_std per shape and N](n_error.png)",
        "",
        "![iterations and time against N](n_cost.png)",
        "",
    ]
    rows = []
    for num_points in N_VALUES:
        row = [num_points]
        for controller in controllers:
            runs = matching(summaries, num_points=num_points, controller=controller)
            row.append(f"{len(runs) - count_converged(runs)} of {len(runs)}")
        rows.append([*row, f"{PAPER_N_MISSES[num_points]} of 8"])
    lines += [
        "Runs above the threshold per N:",
        "",
        markdown_table(["N", *(CONTROLLER_LABELS[c] for c in controllers), "paper"], rows),
        "",
    ]
    for dlo in DLOS:
        rows = []
        for shape in SHAPES:
            for num_points in N_VALUES:
                row = [shape, num_points]
                for controller in controllers:
                    s = first_match(
                        summaries,
                        controller=controller,
                        dlo=dlo,
                        desired_shape=shape,
                        num_points=num_points,
                    )
                    ok = s is not None and has_result(s)
                    row += [
                        error_cell(s),
                        mm(s["e_std_m"]) if ok else "-",
                        s["iterations"] if ok else "-",
                        f"{s['wall_time_s']:.2f}" if ok else "-",
                    ]
                    if controller == controllers[0]:
                        limit = limit_of(limits, s) if ok else None
                        row.insert(2, mm(limit) if limit is not None else "-")
                        row.insert(3, s["num_shapes"] if ok else "-")
                rows.append(row)
        header = ["shape", "N", "limit (mm)", "K"]
        for controller in controllers:
            short = CONTROLLER_SHORT[controller]
            header += [
                f"{short}: e_mean (mm)",
                f"{short}: e_std (mm)",
                f"{short}: iterations",
                f"{short}: wall (s)",
            ]
        lines += [f"### {dlo}", "", markdown_table(header, rows), ""]
    lines += _n_findings(summaries, limits, controllers)
    return "\n".join(lines), figures


def _n_findings(summaries, limits, controllers) -> list[str]:
    lines = ["### Findings", ""]
    for controller in controllers:
        runs = matching(summaries, controller=controller)
        misses = [s for s in runs if has_result(s) and not s["converged"]]
        parts = []
        for s in misses:
            limit = limit_of(limits, s)
            verdict = (
                ""
                if limit is None
                else (
                    ", unreachable: its limit is above the threshold"
                    if limit >= s["threshold_m"]
                    else f", reachable: limit {mm(limit)}"
                )
            )
            parts.append(
                f"{s['dlo']} {s['scenario']} N = {s['num_points']} at {mm(s['e_mean_m'])} mm "
                f"(threshold {mm(s['threshold_m'])}{verdict})"
            )
        lines.append(
            f"- {CONTROLLER_LABELS[controller]}: {count_converged(runs)} of {len(runs)} converged"
            + ("; above the threshold: " + "; ".join(parts) if parts else "")
            + "."
        )
        for dlo in DLOS:
            its = []
            for n in N_VALUES:
                done = [s for s in matching(runs, dlo=dlo, num_points=n) if has_result(s)]
                if done:
                    its.append(f"{statistics.fmean(s['iterations'] for s in done):.0f}")
            if its:
                lines.append(
                    f"  - {dlo}: mean iterations {', '.join(its)} for N = "
                    f"{', '.join(map(str, N_VALUES))}."
                )
    lines.append(
        "- The paper's misses are one at N = 10, two at N = 12 and three at N = 14: error "
        "growing with N. Compare the per-N table above."
    )
    lines.append("")
    return lines


def _n_error_figure(summaries, controllers, path: Path) -> Path:
    figure, grid = plt.subplots(
        len(controllers), 2, figsize=(11, 3.3 * len(controllers)), squeeze=False
    )
    width = 0.8 / len(N_VALUES)
    x = np.arange(len(SHAPES))
    for row, controller in zip(grid, controllers, strict=True):
        for axes, dlo in zip(row, DLOS, strict=True):
            for k, num_points in enumerate(N_VALUES):
                runs = [
                    first_match(
                        summaries,
                        controller=controller,
                        dlo=dlo,
                        desired_shape=shape,
                        num_points=num_points,
                    )
                    for shape in SHAPES
                ]
                means = [s["e_mean_m"] * 1e3 if s and has_result(s) else 0.0 for s in runs]
                stds = [s["e_std_m"] * 1e3 if s and has_result(s) else 0.0 for s in runs]
                bars = axes.bar(
                    x - 0.4 + width * (k + 0.5),
                    means,
                    width,
                    yerr=stds,
                    capsize=2,
                    label=f"N={num_points}",
                )
                for bar, s in zip(bars, runs, strict=True):
                    if s and has_result(s) and not s["converged"]:
                        bar.set_hatch("//")
                        bar.set_edgecolor("k")
            threshold = 0.01 * DLOS[dlo]["length"] * 1e3
            axes.axhline(threshold, color="k", ls="--", lw=1, label="threshold")
            axes.set_xticks(x, SHAPES)
            axes.set_title(f"{dlo}, {CONTROLLER_LABELS[controller]}", fontsize=9)
            axes.set_ylabel("error (mm)")
            axes.set_ylim(bottom=0)
            axes.grid(axis="y", alpha=0.3)
    grid[0, 0].legend(fontsize=7)
    figure.suptitle(
        "e_mean (bars) and e_std (whiskers) per desired shape; hatched: above the threshold",
        fontsize=9,
    )
    return save_figure(figure, path)


def _n_cost_figure(summaries, controllers, path: Path) -> Path:
    figure, grid = plt.subplots(
        len(controllers), 2, figsize=(11, 3.3 * len(controllers)), squeeze=False
    )
    for (left, right), controller in zip(grid, controllers, strict=True):
        for dlo, style in zip(DLOS, ("-", "--"), strict=True):
            for shape in SHAPES:
                runs = [
                    first_match(
                        summaries, controller=controller, dlo=dlo, desired_shape=shape, num_points=n
                    )
                    for n in N_VALUES
                ]
                pairs = [(n, s) for n, s in zip(N_VALUES, runs, strict=True) if s and has_result(s)]
                if not pairs:
                    continue
                ns = [n for n, _ in pairs]
                kwargs = {"color": COLORS[shape], "ls": style, "marker": "o", "ms": 3}
                left.plot(ns, [s["iterations"] for _, s in pairs], label=f"{shape} {dlo}", **kwargs)
                right.plot(ns, [s["wall_time_s"] for _, s in pairs], **kwargs)
        left.set_ylabel("iterations")
        right.set_ylabel("closed-loop wall time (s)")
        for axes in (left, right):
            axes.set_xlabel("N")
            axes.set_xticks(N_VALUES)
            axes.grid(alpha=0.3)
            axes.set_title(CONTROLLER_LABELS[controller], fontsize=8)
        left.set_yscale("log")
    grid[0, 0].legend(fontsize=7, ncol=2)
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    counts = ", ".join(
        f"{CONTROLLER_LABELS[c]} {count_converged(matching(summaries, controller=c))} of "
        f"{len(matching(summaries, controller=c))}"
        for c in controllers_of(summaries)
    )
    return [
        f"- [n](n.md): converged: {counts} (paper {PAPER_N_CONVERGED[0]} of "
        f"{PAPER_N_CONVERGED[1]})."
    ]
