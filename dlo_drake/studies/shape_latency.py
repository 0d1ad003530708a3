"""Shape latency and error: U1, L1, S1 and M1 with the loop reading the true points late by 0,
0.5, 1 and 1.5 s (one control period is 1 s) and with a Gaussian error of 0 and 1.5 mm per
coordinate (`shape_source: !GroundTruth {latency, noise}`), with this project's controller
(which predicts the shape now from a late one, docs/method.md 3.5) and the paper's (which does
not) (64 runs): how much of a camera's delay and error the loop tolerates.
"""

from pathlib import Path

import matplotlib.pyplot as plt

from dlo_drake.studies.base import CONTROLLERS, RunMaker, controller_sections
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    COLORS,
    CONTROLLER_LABELS,
    controllers_of,
    count_converged,
    error_cell,
    first_match,
    markdown_table,
    matching,
    report_header,
    save_figure,
)

NAME = "shape-latency"
TITLE = "Shape latency and error (a camera's delay and VFP error)"
IN_ALL = False
PAPER = False
LATENCY_SCENARIOS = ("U1", "L1", "S1", "M1")
LATENCIES_S = (0.0, 0.5, 1.0, 1.5)
NOISES_M = (0.0, 0.0015)


def make_runs(maker: RunMaker, **options) -> list[RunSpec]:
    """Each scenario at each latency and noise, with each controller."""
    return [
        maker.spec(
            scenario,
            _sections(rate) | {"shape_source": {"latency": latency, "noise": noise, "seed": 0}},
            f"{controller}/{scenario}/latency{latency:g}/noise{noise * 1e3:g}mm",
            controller=controller,
            latency_s=latency,
            noise_m=noise,
        )
        for controller, rate in CONTROLLERS.items()
        for scenario in LATENCY_SCENARIOS
        for latency in LATENCIES_S
        for noise in NOISES_M
    ]


def _sections(rate: float | None) -> dict:
    """The controller's override: ours compensates the latency; the paper's does not."""
    sections = controller_sections(rate)
    if rate is not None:
        sections["controller"] = {**sections["controller"], "compensate_latency": False}
    return sections


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figure (written to `out`)."""
    figures = [_figure(summaries, out / "shape_latency.png")]
    lines = report_header(TITLE, NAME, summaries, meta)
    lines += [
        "The loop (planner and controller) reads the plant's true points as they were "
        "`latency` s earlier, plus an independent Gaussian error of standard deviation `noise` "
        "on each coordinate (dlo_drake.perception.late_points), as a camera and the VFP would "
        "give them. The control period is 1 s. The quasi-static mass-spring plant moves the "
        "grippers and settles half a period after each control tick, so on it a latency below "
        "0.5 s changes nothing, and one in [0.5, 1.5) s makes every solve see the shape of the "
        "step before. Ours predicts the shape now from the late one and the gripper motion "
        "since it was measured (docs/method.md 3.5, `controller.compensate_latency`); the "
        "paper's controller uses the late shape as it is. e_mean is measured on the true "
        "points; ✗ marks a run that did not converge (its outcome says why).",
        "",
        "![e_mean against latency](shape_latency.png)",
        "",
    ]
    for noise in NOISES_M:
        rows = []
        for scenario in LATENCY_SCENARIOS:
            for latency in LATENCIES_S:
                row = [scenario, f"{latency:g}"]
                for controller in CONTROLLERS:
                    s = first_match(
                        summaries,
                        scenario=scenario,
                        controller=controller,
                        latency_s=latency,
                        noise_m=noise,
                    )
                    row += ["-", "-"] if s is None else [s["outcome"], error_cell(s)]
                rows.append(row)
        header = ["scenario", "latency (s)"]
        for controller in CONTROLLERS:
            header += [f"{CONTROLLER_LABELS[controller]}: outcome", "e_mean (mm)"]
        lines += [f"## Shape error {noise * 1e3:g} mm", "", markdown_table(header, rows), ""]
    return "\n".join(lines), figures


def _figure(summaries: list[dict], path: Path) -> Path:
    figure, axes_row = plt.subplots(1, len(NOISES_M), figsize=(11, 4), sharey=True)
    for axes, noise in zip(axes_row, NOISES_M, strict=True):
        for controller, style in zip(CONTROLLERS, ("-", "--"), strict=True):
            for scenario in LATENCY_SCENARIOS:
                runs = [
                    first_match(
                        summaries,
                        scenario=scenario,
                        controller=controller,
                        latency_s=latency,
                        noise_m=noise,
                    )
                    for latency in LATENCIES_S
                ]
                points = [
                    (latency, s["e_mean_m"] * 1e3)
                    for latency, s in zip(LATENCIES_S, runs, strict=True)
                    if s is not None and s.get("e_mean_m") is not None
                ]
                if points:
                    axes.plot(
                        *zip(*points, strict=True),
                        style,
                        marker="o",
                        color=COLORS[scenario[0]],
                        label=f"{scenario}, {CONTROLLER_LABELS[controller]}",
                    )
        axes.set_title(f"shape error {noise * 1e3:g} mm")
        axes.set_xlabel("latency (s)")
        axes.set_yscale("log")
        axes.grid(alpha=0.3)
    axes_row[0].set_ylabel("final e_mean (mm, true points)")
    axes_row[-1].legend(
        fontsize=6, loc="upper left", title="solid: ours; dashed: paper's", title_fontsize=6
    )
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of the `all` index (markdown)."""
    lines = []
    for controller in controllers_of(summaries):
        parts = []
        for noise in NOISES_M:
            for latency in LATENCIES_S:
                runs = matching(summaries, controller=controller, latency_s=latency, noise_m=noise)
                if runs:
                    converged = count_converged(runs)
                    parts.append(f"{latency:g} s / {noise * 1e3:g} mm: {converged} of {len(runs)}")
        lines.append(
            f"- [shape-latency](shape-latency.md), {CONTROLLER_LABELS[controller]}: converged "
            "at latency / shape error " + "; ".join(parts) + "."
        )
    return lines
