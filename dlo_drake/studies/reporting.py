"""Shared pieces of the studies' reports: selection and formatting of run summaries, markdown
tables, compact JSON, palette PNGs and the sections every paper study ends with.

Lengths are in mm in the reports and figures, in m in the JSON.
"""

import io
import json
import math
import statistics
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # Headless: reports are written to files, never shown.
import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.planning.isg import generate_intermediary_shapes

REGENERATE = ".venv/bin/dlo-drake reproduce --study all --out docs/results --workers 2"
_DPI = 80
COLORS = {
    "U": "tab:blue",
    "L": "tab:orange",
    "S": "tab:green",
    "M": "tab:red",
    "HSW": "tab:purple",
}
CONTROLLER_LABELS = {"ours": "ours (Broyden 0.5)", "paper": "paper's controller (Broyden 0)"}
CONTROLLER_SHORT = {"ours": "ours", "paper": "paper's ctl"}


def mm(value, digits: int = 2) -> str:
    """A length in m as mm text; "error" for None."""
    return "error" if value is None else f"{value * 1e3:.{digits}f}"


def has_result(summary: dict) -> bool:
    """The run ran (no error) and measured e_mean."""
    return summary.get("outcome") != "error" and summary.get("e_mean_m") is not None


def error_cell(summary: dict | None) -> str:
    """e_mean in mm, marked when the run did not converge."""
    if summary is None:
        return "-"
    if not has_result(summary):
        return "error"
    return mm(summary["e_mean_m"]) + ("" if summary["converged"] else " ✗")


def matching(summaries: list[dict], **fields) -> list[dict]:
    """The summaries whose fields equal `fields`."""
    return [s for s in summaries if all(s.get(k) == v for k, v in fields.items())]


def first_match(summaries: list[dict], **fields) -> dict | None:
    """The first summary whose fields equal `fields`, or None."""
    found = matching(summaries, **fields)
    return found[0] if found else None


def mean_sd(values: list[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (NaN for no values, sd 0 for one)."""
    if not values:
        return math.nan, math.nan
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def count_converged(summaries: list[dict]) -> int:
    """The number of converged runs."""
    return sum(bool(s.get("converged")) for s in summaries)


def converged_of(summaries: list[dict]) -> tuple[int, int]:
    """(converged runs, runs)."""
    return count_converged(summaries), len(summaries)


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def save_figure(figure, path: Path) -> Path:
    """Save a figure as a palette PNG (a quarter of the size of an RGBA one, same look)."""
    from PIL import Image

    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=_DPI, format="png")
    plt.close(figure)
    buffer.seek(0)
    with Image.open(buffer) as image:
        image.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(
            path, optimize=True
        )
    return path


# Fields holding point coordinates: rounded to 1 um in the JSON files.
_POINT_FIELDS = ("shape",)


def _compact(value, points: bool = False):
    """Floats to 7 significant digits, point coordinates to 1 um: the committed JSON stays
    small (the reports print mm to 0.01)."""
    if isinstance(value, dict):
        return {
            k: _compact(v, k.endswith("_points") or k in _POINT_FIELDS) for k, v in value.items()
        }
    if isinstance(value, list):
        return [_compact(v, points) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        return round(value, 6) if points else float(f"{value:.7g}")
    return value


def write_json(data, path: Path) -> Path:
    """Summaries (or any JSON data) as compact JSON: floats to 7 significant digits, point
    coordinates (`*_points`, `shape`) to 1 um."""
    path.write_text(json.dumps(_compact(data), separators=(",", ":")) + "\n")
    return path


def min_segment_ratio(summary: dict) -> float | None:
    """The smallest segment length / l_s over the run's planned shapes (intermediary and
    desired), planned from its settled initial shape with its method and step."""
    if not has_result(summary):
        return None
    shapes = generate_intermediary_shapes(
        np.asarray(summary["settled_initial_points"]),
        np.asarray(summary["desired_points"]),
        summary["step_m"],
        method=summary["method"],
    )
    segment_length = summary["dlo_length_m"] / (summary["num_points"] - 1)
    lengths = np.linalg.norm(np.diff(shapes, axis=1), axis=2)
    return float(lengths.min() / segment_length)


def limit_of(limits: dict, summary: dict) -> float | None:
    """The reachable limit (m) of the run's desired shape, or None."""
    from dlo_drake.studies.optimality import summary_key

    key = summary_key(summary) if has_result(summary) else None
    found = limits.get(key) if key is not None else None
    return None if found is None else found.get("limit_e_mean_m")


# How the reports name the plant a study ran on (the `plant` of its sweep's meta).
PLANT_DESCRIPTIONS = {
    "MassSpring": "the quasi-static mass-spring plant",
    "MultibodyCable": "the MultibodyPlant cable plant (rigid links on a table, gravity, "
    'friction; docs/method.md, "5.1 The MultibodyPlant cable")',
    "IiwaSim": "the simulated arms",
}


def plant_description(meta: dict) -> str:
    """The plant of a study's runs, in words (meta without a plant: the mass-spring plant)."""
    plant = meta.get("plant", "MassSpring")
    return PLANT_DESCRIPTIONS.get(plant, f"the plant !{plant}")


def scenario_file_of(meta: dict) -> str:
    """The scenario file of a study's runs, as the reports name it."""
    return meta.get("scenarios", "diagrams/mass_spring.yaml")


def subset_note(meta: dict) -> list[str]:
    """The line that says a sweep ran a subset of the studies (`--initial-shapes`,
    `--planners`), or nothing."""
    parts = []
    count = meta.get("initial_shapes", 5)
    if count < 5:
        parts.append(
            f"table6 and isg-vs-linear run initial shape{'s 1..' if count > 1 else ' '}{count} "
            "of each desired shape only (of five)"
        )
    planners = meta.get("planners")
    if planners and len(planners) < 3:
        parts.append(f"isg-vs-linear compares {', '.join(planners)} only")
    reused = meta.get("reused_runs")
    note = ["**A subset of the studies**: " + "; ".join(parts) + "."] if parts else []
    if reused:
        note.append(
            f"{reused} of these runs were made by an earlier study of the same command (the same "
            "scenario after its override) and are reused."
        )
    return [" ".join(note), ""] if note else []


def report_header(title: str, study: str, summaries: list[dict], meta: dict) -> list[str]:
    """The title, run counts, regeneration command and timing lines of a paper study."""
    errors = sum(not has_result(s) for s in summaries)
    lines = [
        f"# {title}",
        "",
        f"Study `{study}`: {len(summaries)} closed-loop runs of `{scenario_file_of(meta)}` on "
        f"{plant_description(meta)}, {count_converged(summaries)} converged "
        "(e_mean below the threshold)"
        + (f", **{errors} failed with an error**" if errors else "")
        + ". Regenerate with `"
        + meta.get("command", REGENERATE)
        + "`; the runs' summaries are in "
        + f"[`{study}.json`]({study}.json).",
        "",
    ]
    lines += subset_note(meta)
    if "wall_time_s" in meta:
        lines += [
            f"Measured: {len(summaries)} runs in {meta['wall_time_s']:.1f} s of wall time on "
            f"{meta.get('backend', '?')}; {meta.get('cpus', '?')} CPUs, load average "
            f"{meta.get('load_before', '?')} before and {meta.get('load_after', '?')} after "
            "(the machine is shared; per-run times below are closed-loop wall times under that "
            "load).",
            "",
        ]
    return lines


DIFFERENCES = """## What differs from the paper

- **Initial shapes are ours.** The paper's initial shapes (its Figs. 18-21) exist only as
  figures; `diagrams/mass_spring.yaml` names five of our own, the same five for every desired
  shape: 1 straight, 2 mirrored quarter sine wave, 3 half sine wave, 4 straight rotated -15 deg
  and raised 50 mm, 5 quarter sine wave rotated +20 deg. Column k of our tables is therefore not
  the paper's column k; only per-shape means and trends compare.
- **The controller.** This project's default controller corrects the diminishing-rigidity
  Jacobian online (Broyden, `controller.broyden_rate: 0.5`, docs/method.md); the paper's is the
  same controller without it (`broyden_rate: 0`). Table 6, concavity and isg-vs-linear are run
  both ways; the other studies use the default.
- **The control period.** One OCP solve per `controller.period = 1 s`, so an iteration moves a
  gripper by at most 30 mm and 0.08 rad. The paper gives the speed limits, not its period, so
  iteration counts compare only if its period was also about 1 s.
- **The stop rule.** A run stops at the first iteration with e_mean < 0.01 L (7 mm for DLO1,
  5 mm for DLO2), so a converged e_mean is whatever that iteration reached, often just under the
  threshold; it is not minimized further. The paper states the same threshold and budget
  (20 K iterations).
- **The plant and the solvers.** Our quasi-static mass-spring model (ks = E A / l_s,
  kb = 3 E I / l_s) is solved by Newton's method warm-started along the branch (on
  `diagrams/multibody.yaml` the plant is instead a MultibodyPlant cable with gravity and
  friction, docs/method.md), the OCP by Clarabel through Drake's MathematicalProgram; the paper
  used MATLAB R2020b. Equilibrium branches and solver tolerances can differ.
- **Time.** Python + Drake on a shared 2-core machine, several runs in parallel, against the
  paper's MATLAB on an i7-10510U; only trends in time compare.
- **The optimality limit is ours.** For each desired shape we estimate offline the best e_mean
  that any pair of gripper poses reaches through the mass-spring plant's equilibria
  (`dlo_drake/studies/optimality.py`); a shape whose limit is above the threshold is unreachable
  for any controller on this plant. The paper reports no such limit.
"""


def controllers_of(summaries: list[dict]) -> list[str]:
    """The controllers ("ours", "paper") present in the summaries, in that order."""
    return [c for c in ("ours", "paper") if matching(summaries, controller=c)]


def limits_section(summaries: list[dict], limits: dict) -> str:
    """The "Optimality gap" section: each desired shape's limit beside the runs' errors."""
    keys = []
    for s in summaries:
        from dlo_drake.studies.optimality import summary_key

        key = summary_key(s) if has_result(s) else None
        if key is not None and key in limits and key not in keys:
            keys.append(key)
    if not keys:
        return ""
    rows = []
    for key in keys:
        limit = limits[key]
        runs = [s for s in summaries if has_result(s) and limit_of(limits, s) is not None]
        runs = [s for s in runs if _same_key(s, key)]
        finals = [s["e_mean_m"] for s in runs]
        value = limit.get("limit_e_mean_m")
        rows.append(
            [
                limit["label"],
                mm(limit.get("at_clamp_poses_e_mean_m")),
                mm(value),
                mm(limit.get("threshold_m")),
                "-" if value is None else ("yes" if limit["reachable"] else "**no**"),
                len(runs),
                mm(min(finals)) if finals else "-",
                mm(statistics.fmean(finals)) if finals else "-",
                mm(statistics.fmean(finals) - value) if finals and value is not None else "-",
            ]
        )
    return "\n".join(
        [
            "## Optimality gap",
            "",
            "For each desired shape: the equilibrium at the shape's own clamp poses, the best "
            "e_mean found by a multi-start Nelder-Mead / Powell search over the six gripper-pose "
            "variables through the plant's equilibria (each warm-started from the best shape so "
            "far, so the branch stays physical), and the controller's final e_mean over this "
            "study's runs of that shape. A limit above the threshold makes the shape "
            "unreachable for any controller on this plant. The search gives the best it found: "
            "the true limit is at most that.",
            "",
            markdown_table(
                [
                    "desired shape",
                    "at its clamp poses (mm)",
                    "limit (mm)",
                    "threshold (mm)",
                    "reachable",
                    "runs",
                    "best final (mm)",
                    "mean final (mm)",
                    "mean gap (mm)",
                ],
                rows,
            ),
            "",
        ]
    )


def _same_key(summary: dict, key: tuple) -> bool:
    from dlo_drake.studies.optimality import summary_key

    return summary_key(summary) == key
