"""Figures (PNG, matplotlib Agg) and markdown reports of the studies, beside the paper's numbers.

`write_study(name, summaries, limits, out, meta)` writes `out/NAME.json` (the run summaries),
the study's figures `out/NAME_*.png` and `out/NAME.md`; `write_index` writes the `all` index.
Lengths are in mm in the reports and figures, in m in the JSON.
"""

import io
import json
import math
import statistics
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # Headless: reports are written to files, never shown.
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dlo_drake.planning.isg import METHODS, generate_intermediary_shapes  # noqa: E402
from dlo_drake.studies.studies import (  # noqa: E402
    CONCAVITY_SCENARIOS,
    DLOS,
    LAMBDA_SCENARIOS,
    N_VALUES,
    SHAPES,
)

# REFERENCE.md section 8: the paper's simulation results.
PAPER_TABLE6_MM = {
    "U": (4.05, 4.02, 4.43, 5.34, 4.18),
    "L": (6.55, 6.64, 6.78, 8.07, 8.20),
    "S": (3.79, 4.22, 4.11, 3.56, 3.56),
    "M": (2.75, 4.59, 4.08, 3.46, 1.45),
}
PAPER_TABLE6_STATS_MM = {"U": (4.40, 0.54), "L": (7.24, 0.81), "S": (3.84, 0.30), "M": (3.26, 1.22)}
PAPER_N_CONVERGED = (26, 32)
PAPER_N_MISSES = {8: 0, 10: 1, 12: 2, 14: 3}  # runs above the threshold, out of 8 per N
PAPER_LAMBDA_STEADY_MM = 50
REGENERATE = ".venv/bin/dlo-drake reproduce --study all --out docs/results --workers 2"
_DPI = 80
_COLORS = {
    "U": "tab:blue",
    "L": "tab:orange",
    "S": "tab:green",
    "M": "tab:red",
    "HSW": "tab:purple",
}


# ------------------------------------------------------------------------------------------
# Small helpers.


def _mm(value, digits: int = 2) -> str:
    return "error" if value is None else f"{value * 1e3:.{digits}f}"


def _ok(summary: dict) -> bool:
    return summary.get("outcome") != "error" and summary.get("e_mean_m") is not None


def _cell(summary: dict | None) -> str:
    """e_mean in mm, marked when the run did not converge."""
    if summary is None:
        return "-"
    if not _ok(summary):
        return "error"
    return _mm(summary["e_mean_m"]) + ("" if summary["converged"] else " ✗")


def _select(summaries: list[dict], **fields) -> list[dict]:
    return [s for s in summaries if all(s.get(k) == v for k, v in fields.items())]


def _one(summaries: list[dict], **fields) -> dict | None:
    found = _select(summaries, **fields)
    return found[0] if found else None


def _mean_sd(values: list[float]) -> tuple[float, float]:
    if not values:
        return math.nan, math.nan
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def _converged(summaries: list[dict]) -> int:
    return sum(bool(s.get("converged")) for s in summaries)


def _count(summaries: list[dict]) -> tuple[int, int]:
    return _converged(summaries), len(summaries)


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _save(figure, path: Path) -> Path:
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
    if not _ok(summary):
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


def _limit_of(limits: dict, summary: dict) -> float | None:
    from dlo_drake.studies.optimality import summary_key

    key = summary_key(summary) if _ok(summary) else None
    found = limits.get(key) if key is not None else None
    return None if found is None else found.get("limit_e_mean_m")


def _header(title: str, study: str, summaries: list[dict], meta: dict) -> list[str]:
    errors = sum(not _ok(s) for s in summaries)
    lines = [
        f"# {title}",
        "",
        f"Study `{study}`: {len(summaries)} closed-loop runs on the quasi-static mass-spring "
        f"plant, {_converged(summaries)} converged (e_mean < 0.01 L)"
        + (f", **{errors} failed with an error**" if errors else "")
        + ". Regenerate with `"
        + meta.get("command", REGENERATE)
        + "`; the runs' summaries are in "
        + f"[`{study}.json`]({study}.json).",
        "",
    ]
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
  same controller without it (`broyden_rate: 0`). Table 6 is run both ways; the other studies use
  the default.
- **The control period.** One OCP solve per `controller.period = 1 s`, so an iteration moves a
  gripper by at most 30 mm and 0.08 rad. The paper gives the speed limits, not its period, so
  iteration counts compare only if its period was also about 1 s.
- **The stop rule.** A run stops at the first iteration with e_mean < 0.01 L (7 mm for DLO1,
  5 mm for DLO2), so a converged e_mean is whatever that iteration reached, often just under the
  threshold; it is not minimized further. The paper states the same threshold and budget
  (20 K iterations).
- **The plant and the solvers.** Our quasi-static mass-spring model (ks = E A / l_s,
  kb = 3 E I / l_s) is solved by Newton's method warm-started along the branch, the OCP by
  Clarabel through Drake's MathematicalProgram; the paper used MATLAB R2020b. Equilibrium
  branches and solver tolerances can differ.
- **Time.** Python + Drake on a shared 2-core machine, several runs in parallel, against the
  paper's MATLAB on an i7-10510U; only trends in time compare.
- **The optimality limit is ours.** For each desired shape we estimate offline the best e_mean
  that any pair of gripper poses reaches through the plant's equilibria
  (`dlo_drake/studies/optimality.py`); a shape whose limit is above the threshold is unreachable
  for any controller on this plant. The paper reports no such limit.
"""


# ------------------------------------------------------------------------------------------
# table6


def _table6(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    controllers = _controllers(summaries)
    labels = _CONTROLLER_LABELS
    figures = [_table6_figure(summaries, limits, controllers, out / "table6.png")]
    lines = _header(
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
                _one(summaries, controller=controller, desired_shape=shape, initial=i)
                for i in range(1, 6)
            ]
            values = [s["e_mean_m"] * 1e3 for s in runs if s is not None and _ok(s)]
            mean, sd = _mean_sd(values)
            present = [s for s in runs if s is not None]
            rows.append(
                [
                    shape,
                    labels[controller],
                    *(_cell(s) for s in runs),
                    f"{mean:.2f}",
                    f"{sd:.2f}",
                    f"{_converged(present)}/{len(present)}",
                ]
            )
    lines += [
        _table(["shape", "controller", "1", "2", "3", "4", "5", "mean", "sd", "converged"], rows),
        "",
    ]
    lines += ["### Against the reachable limit", ""]
    rows = []
    for shape in SHAPES:
        some = next((s for s in _select(summaries, desired_shape=shape) if _ok(s)), None)
        limit = _limit_of(limits, some) if some else None
        threshold = some["threshold_m"] if some else None
        row = [
            shape,
            f"{PAPER_TABLE6_STATS_MM[shape][0]:.2f}",
            _mm(limit) if limit is not None else "-",
            _mm(threshold) if threshold else "-",
        ]
        for controller in controllers:
            runs = [s for s in _select(summaries, controller=controller, desired_shape=shape)]
            values = [s["e_mean_m"] for s in runs if _ok(s)]
            row += [
                _mm(statistics.fmean(values)) if values else "-",
                f"{statistics.fmean(s['iterations'] for s in runs if _ok(s)):.0f}"
                if values
                else "-",
            ]
        verdict = (
            "-"
            if limit is None or threshold is None
            else ("reachable" if limit < threshold else "**unreachable for any controller**")
        )
        rows.append(row + [verdict])
    header = ["shape", "paper mean", "limit (best any poses)", "threshold"]
    for controller in controllers:
        short = _CONTROLLER_SHORT[controller]
        header += [f"{short}: mean e_mean", f"{short}: mean iterations"]
    lines += [
        "The limit is the best e_mean any pair of gripper poses reaches through the plant's "
        "equilibria (offline search, see below); no controller can end below it.",
        "",
        _table(header + ["verdict"], rows),
        "",
    ]
    lines += _table6_findings(summaries, limits, controllers)
    return "\n".join(lines), figures


def _table6_findings(summaries, limits, controllers) -> list[str]:
    lines = ["### Findings", ""]
    for controller in controllers:
        runs = _select(summaries, controller=controller)
        misses = [s for s in runs if _ok(s) and not s["converged"]]
        text = f"- {_CONTROLLER_LABELS[controller]}: {_converged(runs)} of {len(runs)} converged"
        if misses:
            gaps = ", ".join(
                f"{s['scenario']} {_mm(s['e_mean_m'])} mm (limit {_mm(_limit_of(limits, s))})"
                for s in misses
            )
            text += f"; above the threshold: {gaps}"
        lines.append(text + ".")
    for shape in SHAPES:
        misses = [
            s for s in _select(summaries, desired_shape=shape) if _ok(s) and not s["converged"]
        ]
        if not misses:
            continue
        limit = _limit_of(limits, misses[0])
        threshold = misses[0]["threshold_m"]
        if limit is None:
            continue
        paper_above = sum(v > threshold * 1e3 for v in PAPER_TABLE6_MM[shape])
        verdict = (
            f"its limit, {_mm(limit)} mm, is {_mm(threshold - limit)} mm under the threshold, so "
            "the misses are the controller's, not the plant's: some pair of gripper poses does "
            "reach the threshold"
            if limit < threshold
            else f"its limit, {_mm(limit)} mm, is above the threshold: unreachable for any "
            "controller on this plant"
        )
        lines.append(
            f"- {shape}: {len(misses)} run(s) ended above the threshold, at "
            + ", ".join(sorted({_mm(s["e_mean_m"]) for s in misses}))
            + f" mm; {verdict}. The paper's own {shape} runs have {paper_above} of 5 above "
            f"{_mm(threshold)} mm."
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
                _one(summaries, controller=controller, desired_shape=shape, initial=i) for i in x
            ]
            means = [s["e_mean_m"] * 1e3 if s and _ok(s) else 0.0 for s in runs]
            stds = [s["e_std_m"] * 1e3 if s and _ok(s) else 0.0 for s in runs]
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
        some = next((s for s in _select(summaries, desired_shape=shape) if _ok(s)), None)
        if some:
            axes.axhline(some["threshold_m"] * 1e3, color="k", ls="--", lw=1, label="threshold")
            limit = _limit_of(limits, some)
            if limit is not None:
                axes.axhline(limit * 1e3, color="tab:green", ls=":", lw=1.5, label="limit")
        axes.set_title(f"{shape} shape")
        axes.set_xticks(x)
        axes.set_xlabel("initial shape")
        axes.grid(axis="y", alpha=0.3)
    axes_row[0].set_ylabel("error (mm)")
    axes_row[-1].legend(fontsize=7, loc="upper right")
    return _save(figure, path)


# ------------------------------------------------------------------------------------------
# n


_CONTROLLER_LABELS = {"ours": "ours (Broyden 0.5)", "paper": "paper's controller (Broyden 0)"}
_CONTROLLER_SHORT = {"ours": "ours", "paper": "paper's ctl"}


def _controllers(summaries: list[dict]) -> list[str]:
    return [c for c in ("ours", "paper") if _select(summaries, controller=c)]


def _n(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    controllers = _controllers(summaries)
    figures = [
        _n_error_figure(summaries, controllers, out / "n_error.png"),
        _n_cost_figure(summaries, controllers, out / "n_cost.png"),
    ]
    lines = _header(
        "Number of points N: error, iterations and time (Figs. 15-17)", "n", summaries, meta
    )
    counts = "; ".join(
        f"**{_CONTROLLER_LABELS[c]}: {_converged(_select(summaries, controller=c))} of "
        f"{len(_select(summaries, controller=c))} converged**"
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
            runs = _select(summaries, num_points=num_points, controller=controller)
            row.append(f"{len(runs) - _converged(runs)} of {len(runs)}")
        rows.append(row + [f"{PAPER_N_MISSES[num_points]} of 8"])
    lines += [
        "Runs above the threshold per N:",
        "",
        _table(["N", *(_CONTROLLER_LABELS[c] for c in controllers), "paper"], rows),
        "",
    ]
    for dlo in DLOS:
        rows = []
        for shape in SHAPES:
            for num_points in N_VALUES:
                row = [shape, num_points]
                for controller in controllers:
                    s = _one(
                        summaries,
                        controller=controller,
                        dlo=dlo,
                        desired_shape=shape,
                        num_points=num_points,
                    )
                    ok = s is not None and _ok(s)
                    row += [
                        _cell(s),
                        _mm(s["e_std_m"]) if ok else "-",
                        s["iterations"] if ok else "-",
                        f"{s['wall_time_s']:.2f}" if ok else "-",
                    ]
                    if controller == controllers[0]:
                        limit = _limit_of(limits, s) if ok else None
                        row.insert(2, _mm(limit) if limit is not None else "-")
                        row.insert(3, s["num_shapes"] if ok else "-")
                rows.append(row)
        header = ["shape", "N", "limit (mm)", "K"]
        for controller in controllers:
            short = _CONTROLLER_SHORT[controller]
            header += [
                f"{short}: e_mean (mm)",
                f"{short}: e_std (mm)",
                f"{short}: iterations",
                f"{short}: wall (s)",
            ]
        lines += [f"### {dlo}", "", _table(header, rows), ""]
    lines += _n_findings(summaries, limits, controllers)
    return "\n".join(lines), figures


def _n_findings(summaries, limits, controllers) -> list[str]:
    lines = ["### Findings", ""]
    for controller in controllers:
        runs = _select(summaries, controller=controller)
        misses = [s for s in runs if _ok(s) and not s["converged"]]
        parts = []
        for s in misses:
            limit = _limit_of(limits, s)
            verdict = (
                ""
                if limit is None
                else (
                    ", unreachable: its limit is above the threshold"
                    if limit >= s["threshold_m"]
                    else f", reachable: limit {_mm(limit)}"
                )
            )
            parts.append(
                f"{s['dlo']} {s['scenario']} N = {s['num_points']} at {_mm(s['e_mean_m'])} mm "
                f"(threshold {_mm(s['threshold_m'])}{verdict})"
            )
        lines.append(
            f"- {_CONTROLLER_LABELS[controller]}: {_converged(runs)} of {len(runs)} converged"
            + ("; above the threshold: " + "; ".join(parts) if parts else "")
            + "."
        )
        for dlo in DLOS:
            its = []
            for n in N_VALUES:
                done = [s for s in _select(runs, dlo=dlo, num_points=n) if _ok(s)]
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
                    _one(
                        summaries,
                        controller=controller,
                        dlo=dlo,
                        desired_shape=shape,
                        num_points=num_points,
                    )
                    for shape in SHAPES
                ]
                means = [s["e_mean_m"] * 1e3 if s and _ok(s) else 0.0 for s in runs]
                stds = [s["e_std_m"] * 1e3 if s and _ok(s) else 0.0 for s in runs]
                bars = axes.bar(
                    x - 0.4 + width * (k + 0.5),
                    means,
                    width,
                    yerr=stds,
                    capsize=2,
                    label=f"N={num_points}",
                )
                for bar, s in zip(bars, runs, strict=True):
                    if s and _ok(s) and not s["converged"]:
                        bar.set_hatch("//")
                        bar.set_edgecolor("k")
            threshold = 0.01 * DLOS[dlo]["length"] * 1e3
            axes.axhline(threshold, color="k", ls="--", lw=1, label="threshold")
            axes.set_xticks(x, SHAPES)
            axes.set_title(f"{dlo}, {_CONTROLLER_LABELS[controller]}", fontsize=9)
            axes.set_ylabel("error (mm)")
            axes.set_ylim(bottom=0)
            axes.grid(axis="y", alpha=0.3)
    grid[0, 0].legend(fontsize=7)
    figure.suptitle(
        "e_mean (bars) and e_std (whiskers) per desired shape; hatched: above the threshold",
        fontsize=9,
    )
    return _save(figure, path)


def _n_cost_figure(summaries, controllers, path: Path) -> Path:
    figure, grid = plt.subplots(
        len(controllers), 2, figsize=(11, 3.3 * len(controllers)), squeeze=False
    )
    for (left, right), controller in zip(grid, controllers, strict=True):
        for dlo, style in zip(DLOS, ("-", "--"), strict=True):
            for shape in SHAPES:
                runs = [
                    _one(
                        summaries, controller=controller, dlo=dlo, desired_shape=shape, num_points=n
                    )
                    for n in N_VALUES
                ]
                pairs = [(n, s) for n, s in zip(N_VALUES, runs, strict=True) if s and _ok(s)]
                if not pairs:
                    continue
                ns = [n for n, _ in pairs]
                kwargs = {"color": _COLORS[shape], "ls": style, "marker": "o", "ms": 3}
                left.plot(ns, [s["iterations"] for _, s in pairs], label=f"{shape} {dlo}", **kwargs)
                right.plot(ns, [s["wall_time_s"] for _, s in pairs], **kwargs)
        left.set_ylabel("iterations")
        right.set_ylabel("closed-loop wall time (s)")
        for axes in (left, right):
            axes.set_xlabel("N")
            axes.set_xticks(N_VALUES)
            axes.grid(alpha=0.3)
            axes.set_title(_CONTROLLER_LABELS[controller], fontsize=8)
        left.set_yscale("log")
    grid[0, 0].legend(fontsize=7, ncol=2)
    return _save(figure, path)


# ------------------------------------------------------------------------------------------
# lambda


def lambda_failures(summaries: list[dict]) -> dict:
    """Where e_mean starts to fail as lambda grows: per scenario the smallest lambda (mm) that
    did not converge and the number that did, and overall counts per 10 mm band."""
    per_scenario = {}
    for scenario in LAMBDA_SCENARIOS:
        runs = sorted(_select(summaries, scenario=scenario), key=lambda s: s["step_mm"])
        failed = [s["step_mm"] for s in runs if not s.get("converged")]
        per_scenario[scenario] = {
            "runs": len(runs),
            "converged": _converged(runs),
            "first_failure_mm": failed[0] if failed else None,
            "failures_mm": failed,
            "converged_up_to_50": _converged([s for s in runs if s["step_mm"] <= 50]),
            "converged_above_50": _converged([s for s in runs if s["step_mm"] > 50]),
        }
    bands = {}
    band_errors = {}
    for low in range(1, 101, 10):
        runs = [s for s in summaries if low <= s.get("step_mm", 0) <= low + 9]
        bands[f"{low}-{low + 9}"] = (_converged(runs), len(runs))
        errors = [s["e_mean_m"] for s in runs if _ok(s)]
        band_errors[f"{low}-{low + 9}"] = statistics.fmean(errors) if errors else None
    halves = {
        "up_to_50": _count([s for s in summaries if s.get("step_mm", 0) <= 50]),
        "above_50": _count([s for s in summaries if s.get("step_mm", 0) > 50]),
    }
    return {
        "per_scenario": per_scenario,
        "bands": bands,
        "band_errors": band_errors,
        "halves": halves,
    }


def _lambda(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    figures = [
        _lambda_error_figure(summaries, limits, out / "lambda_error.png"),
        _lambda_iterations_figure(summaries, out / "lambda_iterations.png"),
    ]
    failures = lambda_failures(summaries)
    lines = _header("The ISG step lambda (Figs. 22-23)", "lambda", summaries, meta)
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
        (s for s in summaries if _ok(s) and s["iterations"] > 1400),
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
        _table(
            ["lambda (mm)", *failures["bands"]],
            [
                ["converged", *(f"{c}/{n}" for c, n in failures["bands"].values())],
                ["mean e_mean (mm)", *(_mm(v) for v in failures["band_errors"].values())],
            ],
        ),
        "",
    ]
    rows = []
    for scenario, info in failures["per_scenario"].items():
        runs = {s["step_mm"]: s for s in _select(summaries, scenario=scenario)}

        def iterations(step, runs=runs):
            s = runs.get(step)
            return s["iterations"] if s and _ok(s) else "-"

        some = next(iter(runs.values()), None)
        limit = _limit_of(limits, some) if some else None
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
                _mm(limit) if limit is not None else "-",
            ]
        )
    lines += [
        _table(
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
            (s for s in _select(summaries, scenario=scenario) if _ok(s)), key=lambda s: s["step_mm"]
        )
        if not runs:
            continue
        steps = np.array([s["step_mm"] for s in runs])
        errors = np.array([s["e_mean_m"] * 1e3 for s in runs])
        failed = np.array([not s["converged"] for s in runs])
        axes.plot(steps, errors, color=_COLORS[scenario[0]], lw=1)
        axes.plot(steps[failed], errors[failed], "x", color="k", ms=4, label="not converged")
        axes.axhline(runs[0]["threshold_m"] * 1e3, color="k", ls="--", lw=0.8)
        limit = _limit_of(limits, runs[0])
        if limit is not None:
            axes.axhline(limit * 1e3, color="tab:green", ls=":", lw=1.2)
        axes.set_title(scenario, fontsize=9)
        axes.grid(alpha=0.3)
    for axes in grid[-1]:
        axes.set_xlabel("lambda (mm)")
    for axes in grid[:, 0]:
        axes.set_ylabel("final e_mean (mm)")
    grid[0, 0].legend(fontsize=7, title="-- threshold, : limit", title_fontsize=7)
    return _save(figure, path)


def _lambda_iterations_figure(summaries, path: Path) -> Path:
    figure, axes = plt.subplots(figsize=(8, 3.8))
    for scenario in LAMBDA_SCENARIOS:
        runs = sorted(
            (s for s in _select(summaries, scenario=scenario) if _ok(s)), key=lambda s: s["step_mm"]
        )
        axes.semilogy(
            [s["step_mm"] for s in runs],
            [max(s["iterations"], 1) for s in runs],
            color=_COLORS[scenario[0]],
            ls="-" if scenario.endswith("1") else "--",
            lw=1,
            label=scenario,
        )
    axes.set_xlabel("lambda (mm)")
    axes.set_ylabel("iterations")
    axes.grid(alpha=0.3, which="both")
    axes.legend(fontsize=7, ncol=4)
    return _save(figure, path)


# ------------------------------------------------------------------------------------------
# concavity


def _concavity(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    figures = [_concavity_figure(summaries, out / "concavity_shapes.png")]
    lines = _header("Opposite concavity: OC1..OC4", "concavity", summaries, meta)
    lines += [
        "Each starts from its desired shape mirrored across its chord (U, S, L and a half sine "
        "wave), DLO1, N = 10, lambda = 10 mm. The paper shows one such case in simulation (its "
        "Fig. 12a) without a number, and reports hardware cases (its real cable, 10 mm "
        "threshold) below 12.5 mm; there is no simulated figure to compare with.",
        "",
        "![shapes](concavity_shapes.png)",
        "",
    ]
    rows = []
    for s in summaries:
        ok = _ok(s)
        limit = _limit_of(limits, s)
        rows.append(
            [
                s["scenario"],
                s.get("desired_shape", "?"),
                s["outcome"],
                _cell(s),
                _mm(s["e_std_m"]) if ok else "-",
                _mm(limit) if limit is not None else "-",
                s["iterations"] if ok else "-",
                s["num_shapes"] if ok else "-",
                f"{min_segment_ratio(s):.3f}" if ok else "-",
            ]
        )
    lines += [
        _table(
            [
                "scenario",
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
        s = _one(summaries, scenario=scenario)
        axes.set_title(scenario if s is None else f"{scenario}: {s['outcome']}", fontsize=9)
        if s is None or not _ok(s):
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
            f"e_mean {_mm(s['e_mean_m'])} mm, {s['iterations']} iterations",
            transform=axes.transAxes,
            fontsize=8,
        )
    grid[0, 0].legend(fontsize=7, loc="best")
    return _save(figure, path)


# ------------------------------------------------------------------------------------------
# isg-vs-linear


def _isg_vs_linear(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    for s in summaries:
        s["min_segment_ratio"] = min_segment_ratio(s)
    figures = [_isg_figure(summaries, out / "isg-vs-linear.png")]
    lines = _header(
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
        runs = _select(summaries, method=method)
        ratios = [s["min_segment_ratio"] for s in runs if s["min_segment_ratio"] is not None]
        errors = [s["e_mean_m"] for s in runs if _ok(s)]
        iterations = [s["iterations"] for s in runs if _ok(s)]
        rows.append(
            [
                method,
                f"{_converged(runs)}/{len(runs)}",
                _mm(statistics.fmean(errors)) if errors else "-",
                f"{statistics.fmean(iterations):.0f}" if iterations else "-",
                f"{min(ratios):.3f}" if ratios else "-",
                f"{statistics.median(ratios):.3f}" if ratios else "-",
                sum(r < 0.999 for r in ratios),
            ]
        )
    lines += [
        _table(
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
            s = _one(summaries, scenario=scenario, method=method)
            if s is None:
                row += ["-", "-"]
                continue
            ratio = s.get("min_segment_ratio")
            row += [
                _cell(s) + ("" if not _ok(s) else f" ({s['iterations']} it)"),
                "-" if ratio is None else f"{ratio:.3f}",
            ]
        rows.append(row)
    header = ["scenario"]
    for method in METHODS:
        header += [f"{method}: e_mean (mm)", f"{method}: min seg ratio"]
    lines += _isg_findings(summaries)
    lines += [_table(header, rows), ""]
    return "\n".join(lines), figures


def _isg_findings(summaries: list[dict]) -> list[str]:
    def runs_of(method):
        return [s for s in _select(summaries, method=method) if _ok(s)]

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
            f"{_converged(linear)} of {len(linear)} converge, but with {ratio:.1f} times the "
            f"iterations of ISG on average. In {capped} of {len(linear)} linear runs the "
            "iterations are at least 90 % of 20 (K - 1): the DLO cannot take the compressed "
            "targets, the loop leaves nearly every one only at the 20-iteration cap, and then "
            "converges on the desired shape itself (which is not compressed)."
        )
    failed = [s for s in none if not s["converged"]]
    if none:
        text = f"- Without intermediary shapes (none), {_converged(none)} of {len(none)} converge"
        if failed:
            text += "; above the threshold: " + ", ".join(
                f"{s['scenario']} at {_mm(s['e_mean_m'])} mm" for s in failed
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
        runs = [_one(summaries, scenario=name, method=method) for name in scenarios]
        ratios = [s.get("min_segment_ratio") or 0.0 if s else 0.0 for s in runs]
        offsets = x - 0.4 + width * (k + 0.5)
        top.bar(offsets, ratios, width, color=colors[method], label=method)
        errors = [s["e_mean_m"] * 1e3 if s and _ok(s) else np.nan for s in runs]
        bars = bottom.bar(offsets, errors, width, color=colors[method], label=method)
        for bar, s in zip(bars, runs, strict=True):
            if s and _ok(s) and not s["converged"]:
                bar.set_hatch("//")
                bar.set_edgecolor("k")
    top.set_ylabel("min segment / l_s of the plan")
    top.set_ylim(0, 1.05)
    top.axhline(1.0, color="k", lw=0.8)
    top.legend(fontsize=7, ncol=3, loc="lower right")
    bottom.set_ylabel("final e_mean (mm); hatched: not converged")
    bottom.set_yscale("log")
    thresholds = [s["threshold_m"] for s in summaries if _ok(s)]
    if thresholds:
        bottom.axhline(thresholds[0] * 1e3, color="k", ls="--", lw=0.8, label="threshold")
    bottom.set_xticks(x, scenarios, rotation=90, fontsize=8)
    for axes in (top, bottom):
        axes.grid(axis="y", alpha=0.3)
    return _save(figure, path)


# ------------------------------------------------------------------------------------------
# Optimality section and entry points.


def _limits_section(summaries: list[dict], limits: dict) -> str:
    keys = []
    for s in summaries:
        from dlo_drake.studies.optimality import summary_key

        key = summary_key(s) if _ok(s) else None
        if key is not None and key in limits and key not in keys:
            keys.append(key)
    if not keys:
        return ""
    rows = []
    for key in keys:
        limit = limits[key]
        runs = [s for s in summaries if _ok(s) and _limit_of(limits, s) is not None]
        runs = [s for s in runs if _same_key(s, key)]
        finals = [s["e_mean_m"] for s in runs]
        value = limit.get("limit_e_mean_m")
        rows.append(
            [
                limit["label"],
                _mm(limit.get("at_clamp_poses_e_mean_m")),
                _mm(value),
                _mm(limit.get("threshold_m")),
                "-" if value is None else ("yes" if limit["reachable"] else "**no**"),
                len(runs),
                _mm(min(finals)) if finals else "-",
                _mm(statistics.fmean(finals)) if finals else "-",
                _mm(statistics.fmean(finals) - value) if finals and value is not None else "-",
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
            _table(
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


_WRITERS = {
    "table6": _table6,
    "n": _n,
    "lambda": _lambda,
    "concavity": _concavity,
    "isg-vs-linear": _isg_vs_linear,
}


def write_study(
    name: str, summaries: list[dict], limits: dict, out: Path, meta: dict | None = None
) -> list[Path]:
    """Write `out/NAME.json`, the study's PNG figures and `out/NAME.md`; return the paths.

    Args:
        name: the study.
        summaries: its runs' summaries (with the study's parameters).
        limits: reachable limits by `optimality.summary_key` (may be empty).
        out: the output directory (created).
        meta: the sweep's measurements for the header: wall_time_s, backend, cpus,
            load_before, load_after, command.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    text, figures = _WRITERS[name](summaries, limits, out, meta or {})
    text += "\n" + _limits_section(summaries, limits) + "\n" + DIFFERENCES
    json_path = write_json(summaries, out / f"{name}.json")
    markdown = out / f"{name}.md"
    markdown.write_text(text.rstrip() + "\n")
    return [json_path, *figures, markdown]


def headlines(results: dict[str, list[dict]]) -> list[str]:
    """The acceptance figures of the studies present in `results`, as markdown bullets."""
    lines = []
    table6 = results.get("table6")
    if table6:
        for controller in ("ours", "paper"):
            runs = _select(table6, controller=controller)
            if not runs:
                continue
            means = []
            for shape in SHAPES:
                values = [s["e_mean_m"] for s in _select(runs, desired_shape=shape) if _ok(s)]
                means.append(
                    f"{shape} {_mm(statistics.fmean(values)) if values else '-'}"
                    f" (paper {PAPER_TABLE6_STATS_MM[shape][0]:.2f})"
                )
            lines.append(
                f"- [table6](table6.md), {_CONTROLLER_LABELS[controller]}: mean e_mean per "
                "desired shape "
                + ", ".join(means)
                + f" mm; {_converged(runs)} of {len(runs)} converged."
            )
    n_runs = results.get("n")
    if n_runs:
        counts = ", ".join(
            f"{_CONTROLLER_LABELS[c]} {_converged(_select(n_runs, controller=c))} of "
            f"{len(_select(n_runs, controller=c))}"
            for c in _controllers(n_runs)
        )
        lines.append(
            f"- [n](n.md): converged: {counts} (paper {PAPER_N_CONVERGED[0]} of "
            f"{PAPER_N_CONVERGED[1]})."
        )
    lambda_runs = results.get("lambda")
    if lambda_runs:
        failures = lambda_failures(lambda_runs)
        first = [v["first_failure_mm"] for v in failures["per_scenario"].values()]
        first = [v for v in first if v is not None]
        text = (
            f"- [lambda](lambda.md): {_converged(lambda_runs)} of {len(lambda_runs)} runs "
            "converged; "
            + (f"the first failure at lambda = {min(first)} mm" if first else "no failure")
        )
        text += " ({} of {} converged up to 50 mm, {} of {} above)".format(
            *failures["halves"]["up_to_50"], *failures["halves"]["above_50"]
        )
        lines.append(text + f" (paper: steady below {PAPER_LAMBDA_STEADY_MM} mm, failures beyond).")
    concavity = results.get("concavity")
    if concavity:
        lines.append(
            f"- [concavity](concavity.md): {_converged(concavity)} of {len(concavity)} "
            "opposite-concavity runs converged: "
            + ", ".join(f"{s['scenario']} {_cell(s)} mm" for s in concavity)
            + "."
        )
    isg = results.get("isg-vs-linear")
    if isg:
        parts = []
        for method in METHODS:
            runs = _select(isg, method=method)
            ratios = [s.get("min_segment_ratio") for s in runs]
            ratios = [r for r in ratios if r is not None]
            worst = f"{min(ratios):.3f}" if ratios else "-"
            parts.append(f"{method} {_converged(runs)}/{len(runs)} (min segment ratio {worst})")
        lines.append("- [isg-vs-linear](isg-vs-linear.md): converged " + ", ".join(parts) + ".")
    return lines


def write_index(results: dict[str, list[dict]], out: Path, meta: dict) -> Path:
    """`out/README.md`: the headline figures of every study, linked to their reports."""
    lines = [
        "# Reproduced simulation studies",
        "",
        "The paper's simulation studies (Almaghout & Klimchik, section 6; REFERENCE.md section 8) "
        "on this project's quasi-static mass-spring plant. Regenerate everything with",
        "",
        "```sh",
        meta.get("command", REGENERATE),
        "```",
        "",
    ]
    if "wall_time_s" in meta:
        lines += [
            f"Last run: {meta['wall_time_s']:.0f} s of wall time for everything (runs and "
            f"optimality searches) on {meta.get('backend', '?')}, load average "
            f"{meta.get('load_before', '?')} before.",
            "",
        ]
    lines += ["## Headlines", "", *headlines(results), ""]
    rows = []
    for name, summaries in results.items():
        rows.append([f"[{name}]({name}.md)", len(summaries), _converged(summaries)])
    lines += [_table(["study", "runs", "converged"], rows), ""]
    lines += [
        "Each study's report says what differs from the paper: our own initial shapes, the "
        "online Jacobian correction (table6 runs the paper's controller too), the 1 s control "
        "period, the stop rule, the plant's solver and the machine.",
        "",
    ]
    path = Path(out) / "README.md"
    path.write_text("\n".join(lines))
    return path
