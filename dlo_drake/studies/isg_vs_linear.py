"""ISG against linear interpolation and no intermediary shapes: the planners isg, linear and
none on every scenario of the scenario file with each controller (144 runs on
`diagrams/mass_spring.yaml`), the paper's claim (its Fig. 10) that linear interpolation
compresses the DLO and ISG never does, and where ISG changes the outcome against none.
"""

import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.errors import UserError
from dlo_drake.planning.isg import METHODS
from dlo_drake.studies.base import (
    CONTROLLERS,
    RunMaker,
    controller_sections,
    initial_shapes_of,
    is_named_initial_shape,
)
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    CONTROLLER_LABELS,
    controllers_of,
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
    scenario_file_of,
)

NAME = "isg-vs-linear"
TITLE = "ISG vs linear interpolation vs no intermediary shapes, every scenario"
IN_ALL = True
PAPER = True


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Every scenario of the file (with `initial_shapes` K: those of U/L/S/M 1..K and every
    other) with each planner (option `planners`, default all three) and each controller."""
    indices = initial_shapes_of(options)
    planners = tuple(options.get("planners", METHODS))
    if not planners or any(method not in METHODS for method in planners):
        raise UserError(f"--planners must be some of {', '.join(METHODS)}, got {planners!r}")
    return [
        maker.spec(
            scenario,
            {"isg": {"method": method}} | controller_sections(rate),
            f"{controller}/{scenario}/{method}",
            controller=controller,
            planner=method,
        )
        for controller, rate in CONTROLLERS.items()
        for scenario in maker.names
        if is_named_initial_shape(scenario, indices)
        for method in METHODS
        if method in planners
    ]


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figure (written to `out`)."""
    for s in summaries:
        s["min_segment_ratio"] = min_segment_ratio(s)
    controllers = controllers_of(summaries)
    figures = [_isg_figure(summaries, out / "isg-vs-linear.png")]
    lines = report_header(
        "ISG against linear interpolation and no intermediary shapes",
        "isg-vs-linear",
        summaries,
        meta,
    )
    lines += [
        f"Every scenario of `{scenario_file_of(meta)}` with `isg.method` isg, linear and none "
        "(each with the same budget, 20 K of the ISG plan), with this project's controller and "
        "the paper's. The paper's claim (its Fig. 10): "
        "linear interpolation compresses the DLO, ISG never does. We measure it as the smallest "
        "segment length / l_s over the planned shapes (intermediary and desired), planned from "
        "each run's settled initial shape; 1 means no segment is asked to shorten. The figure "
        "shows the first controller's runs.",
        "",
        "![min segment ratio and outcome](isg-vs-linear.png)",
        "",
    ]
    rows = []
    for controller in controllers:
        for method in METHODS:
            runs = matching(summaries, method=method, controller=controller)
            ratios = [s["min_segment_ratio"] for s in runs if s["min_segment_ratio"] is not None]
            errors = [s["e_mean_m"] for s in runs if has_result(s)]
            iterations = [s["iterations"] for s in runs if has_result(s)]
            rows.append(
                [
                    CONTROLLER_LABELS[controller],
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
                "controller",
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
    for controller in controllers:
        runs = matching(summaries, controller=controller)
        lines += [f"### {CONTROLLER_LABELS[controller]}", ""]
        lines += _isg_findings(runs)
        lines += [_scenario_table(runs), ""]
    return "\n".join(lines), figures


def _scenario_table(summaries: list[dict]) -> str:
    """One row per scenario: each planner's e_mean, iterations and min segment ratio."""
    rows = []
    for scenario in dict.fromkeys(s["scenario"] for s in summaries):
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
    return markdown_table(header, rows)


def isg_against_none(summaries: list[dict]) -> dict[str, list[str]]:
    """The scenarios sorted by what ISG did against no intermediary shapes ("none"), one
    controller's runs: "needed" (ISG converged, none did not), "hurt" (none converged, ISG did
    not), "both" and "neither"."""
    verdicts = {"needed": [], "hurt": [], "both": [], "neither": []}
    for scenario in dict.fromkeys(s["scenario"] for s in summaries):
        isg = first_match(summaries, scenario=scenario, method="isg")
        none = first_match(summaries, scenario=scenario, method="none")
        if isg is None or none is None or not (has_result(isg) and has_result(none)):
            continue
        key = {
            (True, False): "needed",
            (False, True): "hurt",
            (True, True): "both",
            (False, False): "neither",
        }[(bool(isg["converged"]), bool(none["converged"]))]
        verdicts[key].append(scenario)
    return verdicts


def _isg_findings(summaries: list[dict]) -> list[str]:
    def runs_of(method):
        return [s for s in matching(summaries, method=method) if has_result(s)]

    isg, linear, none = (runs_of(m) for m in METHODS)
    lines = []
    if linear:
        worst = min(linear, key=lambda s: s["min_segment_ratio"])
        compressing = sum(s["min_segment_ratio"] < 0.999 for s in linear)
        lines.append(
            f"- Compression in the plans: {compressing} of {len(linear)} linear "
            f"plans ask some segment to shorten (worst {worst['min_segment_ratio']:.3f} l_s, "
            f"{worst['scenario']}); "
            + (
                f"the worst ISG plan's shortest segment is "
                f"{min(s['min_segment_ratio'] for s in isg):.3f} l_s."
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
            f"- Linear interpolation: {count_converged(linear)} of {len(linear)} converge "
            f"(ISG: {count_converged(isg)} of {len(isg)}), with {ratio:.1f} times the "
            f"iterations of ISG on average. In {capped} of {len(linear)} linear runs the "
            "iterations are at least 90 % of 20 (K - 1): the loop leaves nearly every "
            "compressed target only at its 20-iteration cap."
        )
    if none:
        failed = [s for s in none if not s["converged"]]
        text = (
            f"- Without intermediary shapes (none), {count_converged(none)} of {len(none)} converge"
        )
        if failed:
            text += "; above the threshold: " + ", ".join(
                f"{s['scenario']} at {mm(s['e_mean_m'])} mm" for s in failed
            )
        lines.append(text + ".")
    verdicts = isg_against_none(summaries)
    if any(verdicts.values()):
        lines.append(
            "- Where ISG matters (against none): "
            + "; ".join(
                f"{label}: {', '.join(verdicts[key]) or 'none'}"
                for key, label in (
                    ("needed", "ISG converges and none does not"),
                    ("hurt", "none converges and ISG does not"),
                    ("neither", "neither converges"),
                )
            )
            + f"; both converge on the other {len(verdicts['both'])}."
        )
    return [*lines, ""]


def _isg_figure(summaries, path: Path) -> Path:
    scenarios = list(dict.fromkeys(s["scenario"] for s in summaries))
    controller = (controllers_of(summaries) or [None])[0]
    x = np.arange(len(scenarios))
    width = 0.8 / len(METHODS)
    colors = {"isg": "tab:blue", "linear": "tab:orange", "none": "0.5"}
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(13, 6.5), sharex=True)
    for k, method in enumerate(METHODS):
        runs = [
            first_match(summaries, scenario=name, method=method, controller=controller)
            for name in scenarios
        ]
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
    lines = []
    for controller in controllers_of(summaries):
        parts = []
        runs_of_controller = matching(summaries, controller=controller)
        for method in METHODS:
            runs = matching(runs_of_controller, method=method)
            if not runs:  # a planner left out (--planners)
                continue
            ratios = [min_segment_ratio(s) for s in runs]
            ratios = [r for r in ratios if r is not None]
            worst = f"{min(ratios):.3f}" if ratios else "-"
            parts.append(
                f"{method} {count_converged(runs)}/{len(runs)} (min segment ratio {worst})"
            )
        needed = isg_against_none(runs_of_controller)["needed"]
        lines.append(
            f"- [isg-vs-linear](isg-vs-linear.md), {CONTROLLER_LABELS[controller]}: converged "
            + ", ".join(parts)
            + f"; ISG converges where none does not: {', '.join(needed) or 'nowhere'}."
        )
    return lines
