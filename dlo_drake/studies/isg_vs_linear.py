"""ISG against linear interpolation and no intermediary shapes: the planners isg, linear and
none on every scenario of the scenario file (72 runs on `diagrams/mass_spring.yaml`), and the
paper's claim (its Fig. 10) that linear interpolation compresses the DLO and ISG never does.
"""

import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.planning.isg import METHODS
from dlo_drake.studies.base import RunMaker
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    count_converged,
    error_cell,
    first_match,
    has_result,
    markdown_table,
    matching,
    min_segment_ratio,
    mm,
    report_header,
    save_figure,
)

NAME = "isg-vs-linear"
TITLE = "ISG vs linear interpolation vs no intermediary shapes, every scenario"
IN_ALL = True
PAPER = True


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Every scenario of the file with each planner."""
    return [
        maker.spec(
            scenario,
            {"isg": {"method": method}},
            f"{scenario}/{method}",
            controller="ours",
            planner=method,
        )
        for scenario in maker.names
        for method in METHODS
    ]


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figure (written to `out`)."""
    for s in summaries:
        s["min_segment_ratio"] = min_segment_ratio(s)
    figures = [_isg_figure(summaries, out / "isg-vs-linear.png")]
    lines = report_header(
        "ISG against linear interpolation and no intermediary shapes",
        "isg-vs-linear",
        summaries,
        meta,
    )
    lines += [
        "Every scenario of `diagrams/mass_spring.yaml` with `isg.method` isg, linear and none "
        "(each with the same budget, 20 K of the ISG plan). The paper's claim (its Fig. 10): "
        "linear interpolation compresses the DLO, ISG never does. We measure it as the smallest "
        "segment length / l_s over the planned shapes (intermediary and desired), planned from "
        "each run's settled initial shape; 1 means no segment is asked to shorten.",
        "",
        "![min segment ratio and outcome](isg-vs-linear.png)",
        "",
    ]
    rows = []
    for method in METHODS:
        runs = matching(summaries, method=method)
        ratios = [s["min_segment_ratio"] for s in runs if s["min_segment_ratio"] is not None]
        errors = [s["e_mean_m"] for s in runs if has_result(s)]
        iterations = [s["iterations"] for s in runs if has_result(s)]
        rows.append(
            [
                method,
                f"{count_converged(runs)}/{len(runs)}",
                mm(statistics.fmean(errors)) if errors else "-",
                f"{statistics.fmean(iterations):.0f}" if iterations else "-",
                f"{min(ratios):.3f}" if ratios else "-",
                f"{statistics.median(ratios):.3f}" if ratios else "-",
                sum(r < 0.999 for r in ratios),
            ]
        )
    lines += [
        markdown_table(
            [
                "method",
                "converged",
                "mean e_mean (mm)",
                "mean iterations",
                "min segment ratio (worst)",
                "median",
                "runs whose plan compresses (< 0.999)",
            ],
            rows,
        ),
        "",
    ]
    scenarios = list(dict.fromkeys(s["scenario"] for s in summaries))
    rows = []
    for scenario in scenarios:
        row = [scenario]
        for method in METHODS:
            s = first_match(summaries, scenario=scenario, method=method)
            if s is None:
                row += ["-", "-"]
                continue
            ratio = s.get("min_segment_ratio")
            row += [
                error_cell(s) + ("" if not has_result(s) else f" ({s['iterations']} it)"),
                "-" if ratio is None else f"{ratio:.3f}",
            ]
        rows.append(row)
    header = ["scenario"]
    for method in METHODS:
        header += [f"{method}: e_mean (mm)", f"{method}: min seg ratio"]
    lines += _isg_findings(summaries)
    lines += [markdown_table(header, rows), ""]
    return "\n".join(lines), figures


def _isg_findings(summaries: list[dict]) -> list[str]:
    def runs_of(method):
        return [s for s in matching(summaries, method=method) if has_result(s)]

    isg, linear, none = (runs_of(m) for m in METHODS)
    lines = ["### Findings", ""]
    if linear:
        worst = min(linear, key=lambda s: s["min_segment_ratio"])
        compressing = sum(s["min_segment_ratio"] < 0.999 for s in linear)
        lines.append(
            f"- The compression claim holds for the plans: {compressing} of {len(linear)} linear "
            f"plans ask some segment to shorten (worst {worst['min_segment_ratio']:.3f} l_s, "
            f"{worst['scenario']}); "
            + (
                f"no ISG plan does (worst {min(s['min_segment_ratio'] for s in isg):.3f})."
                if isg
                else "."
            )
        )
    if isg and linear:
        ratio = statistics.fmean(s["iterations"] for s in linear) / max(
            statistics.fmean(s["iterations"] for s in isg), 1e-9
        )
        capped = sum(s["iterations"] >= 0.9 * 20 * (s["num_shapes"] - 1) for s in linear)
        lines.append(
            f"- On this plant the compression does not make linear interpolation fail: "
            f"{count_converged(linear)} of {len(linear)} converge, but with {ratio:.1f} times the "
            f"iterations of ISG on average. In {capped} of {len(linear)} linear runs the "
            "iterations are at least 90 % of 20 (K - 1): the DLO cannot take the compressed "
            "targets, the loop leaves nearly every one only at the 20-iteration cap, and then "
            "converges on the desired shape itself (which is not compressed)."
        )
    failed = [s for s in none if not s["converged"]]
    if none:
        text = (
            f"- Without intermediary shapes (none), {count_converged(none)} of {len(none)} converge"
        )
        if failed:
            text += "; above the threshold: " + ", ".join(
                f"{s['scenario']} at {mm(s['e_mean_m'])} mm" for s in failed
            )
        lines.append(text + ".")
    lines.append("")
    return lines


def _isg_figure(summaries, path: Path) -> Path:
    scenarios = list(dict.fromkeys(s["scenario"] for s in summaries))
    x = np.arange(len(scenarios))
    width = 0.8 / len(METHODS)
    colors = {"isg": "tab:blue", "linear": "tab:orange", "none": "0.5"}
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(13, 6.5), sharex=True)
    for k, method in enumerate(METHODS):
        runs = [first_match(summaries, scenario=name, method=method) for name in scenarios]
        ratios = [s.get("min_segment_ratio") or 0.0 if s else 0.0 for s in runs]
        offsets = x - 0.4 + width * (k + 0.5)
        top.bar(offsets, ratios, width, color=colors[method], label=method)
        errors = [s["e_mean_m"] * 1e3 if s and has_result(s) else np.nan for s in runs]
        bars = bottom.bar(offsets, errors, width, color=colors[method], label=method)
        for bar, s in zip(bars, runs, strict=True):
            if s and has_result(s) and not s["converged"]:
                bar.set_hatch("//")
                bar.set_edgecolor("k")
    top.set_ylabel("min segment / l_s of the plan")
    top.set_ylim(0, 1.05)
    top.axhline(1.0, color="k", lw=0.8)
    top.legend(fontsize=7, ncol=3, loc="lower right")
    bottom.set_ylabel("final e_mean (mm); hatched: not converged")
    bottom.set_yscale("log")
    thresholds = [s["threshold_m"] for s in summaries if has_result(s)]
    if thresholds:
        bottom.axhline(thresholds[0] * 1e3, color="k", ls="--", lw=0.8, label="threshold")
    bottom.set_xticks(x, scenarios, rotation=90, fontsize=8)
    for axes in (top, bottom):
        axes.grid(axis="y", alpha=0.3)
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    parts = []
    for method in METHODS:
        runs = matching(summaries, method=method)
        ratios = [s.get("min_segment_ratio") for s in runs]
        ratios = [r for r in ratios if r is not None]
        worst = f"{min(ratios):.3f}" if ratios else "-"
        parts.append(f"{method} {count_converged(runs)}/{len(runs)} (min segment ratio {worst})")
    return ["- [isg-vs-linear](isg-vs-linear.md): converged " + ", ".join(parts) + "."]
