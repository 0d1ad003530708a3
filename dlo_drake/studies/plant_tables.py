"""The same scenarios on several plants, side by side: a markdown report from the
`summaries.json` files that `dlo-drake table FILE --out DIR` writes, and the paper's hardware
experiment (its section 7) beside the bounds its text gives for its Tables 7 and 8.

    python -m dlo_drake.studies.plant_tables --plant mass-spring=DIR1 --plant cable=DIR2
        [--hardware LABEL=DIR ...] --out FILE.md

Each `--plant` directory holds the runs of one scenario file; rows are matched by scenario
name. Each `--hardware` directory holds runs of the section-7 scenarios (P7_U, ..., P7_OC4).
Every number in the report is read from those files.
"""

import argparse
import itertools
import json
import os
import shlex
import statistics
import sys
from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.studies.reporting import markdown_table, mm

# What the paper's text says of its hardware runs (section 7): the U, L, S, M cases (Table 7)
# ended between 5.2 and 11.7 mm, the opposite-concavity cases (Table 8) below 12.5 mm.
PAPER_TABLE7_RANGE_MM = (5.2, 11.7)
PAPER_TABLE8_MAX_MM = 12.5


class TableFileError(UserError):
    """A summaries.json that cannot be read; the message names the file."""


def load_runs(directory: str | Path) -> list[dict]:
    """The run summaries in `directory/summaries.json` (written by `dlo-drake table --out`).

    Raises:
        TableFileError: the file is missing or is not a JSON list of summaries.
    """
    path = Path(directory) / "summaries.json"
    try:
        rows = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise TableFileError(f"{path}: cannot read the run summaries: {error}") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) and "scenario" in r for r in rows):
        raise TableFileError(f"{path}: expected a JSON list of run summaries with a scenario")
    return rows


def _cell(run: dict | None) -> list[str]:
    """Outcome, e_mean (mm), iterations and real-time factor of one run."""
    if run is None:
        return ["-", "-", "-", "-"]
    factor = run.get("realtime_factor")
    return [
        run["outcome"],
        mm(run.get("e_mean_m")),
        str(run.get("iterations", "-")),
        "-" if factor is None else f"{factor:.1f}",
    ]


def _totals(runs: list[dict]) -> list[str]:
    """Converged count, mean e_mean of the converged runs (mm), total iterations and overall
    real-time factor."""
    errors = [r["e_mean_m"] for r in runs if r.get("converged") and r.get("e_mean_m") is not None]
    simulated = sum(r.get("simulated_time_s", 0.0) for r in runs)
    wall = sum(r.get("wall_time_s", 0.0) for r in runs)
    return [
        f"{sum(bool(r.get('converged')) for r in runs)}/{len(runs)} converged",
        mm(statistics.fmean(errors)) if errors else "-",
        str(sum(r.get("iterations", 0) for r in runs)),
        f"{simulated / wall:.1f}" if wall > 0 else "-",
    ]


def side_by_side(plants: dict[str, list[dict]]) -> str:
    """A markdown table: one row per scenario (in the first plant's order), per plant its
    outcome, final e_mean, iterations and real-time factor (simulated over wall time, the
    whole closed loop); the last row totals each plant (converged, the converged runs' mean
    e_mean, iterations, the simulated time of all its runs over their wall time)."""
    by_name = {label: {r["scenario"]: r for r in runs} for label, runs in plants.items()}
    names = list(dict.fromkeys(r["scenario"] for runs in plants.values() for r in runs))
    header = ["scenario"]
    for label in plants:
        header += [f"{label}: outcome", "e_mean (mm)", "iterations", "real-time factor"]
    rows = [
        [name, *itertools.chain.from_iterable(_cell(by_name[label].get(name)) for label in plants)]
        for name in names
    ]
    rows.append(["**all**", *itertools.chain.from_iterable(map(_totals, plants.values()))])
    return markdown_table(header, rows)


def _differences(plants: dict[str, list[dict]]) -> list[str]:
    """Bullets comparing the second plant (and any after it) with the first, scenario by
    scenario: outcome changes and the e_mean and iteration differences."""
    labels = list(plants)
    if len(labels) < 2:
        return []
    base = {r["scenario"]: r for r in plants[labels[0]]}
    lines = []
    for label in labels[1:]:
        pairs = [(base[r["scenario"]], r) for r in plants[label] if r["scenario"] in base]
        changed = [
            f"{b['scenario']} ({b['outcome']} -> {r['outcome']})"
            for b, r in pairs
            if b["outcome"] != r["outcome"]
        ]
        both = [(b, r) for b, r in pairs if b.get("converged") and r.get("converged")]
        if both:
            delta = [(r["e_mean_m"] - b["e_mean_m"]) * 1e3 for b, r in both]
            iterations = [r["iterations"] - b["iterations"] for b, r in both]
            lines.append(
                f"- {label} against {labels[0]}, the {len(both)} scenarios both converge: "
                f"e_mean differs by {statistics.fmean(delta):+.2f} mm on average "
                f"({min(delta):+.2f} to {max(delta):+.2f}), iterations by "
                f"{statistics.fmean(iterations):+.1f} on average "
                f"({min(iterations):+d} to {max(iterations):+d})."
            )
        lines.append(
            f"- Outcome changed from {labels[0]} to {label}: "
            + (", ".join(changed) if changed else "none")
            + "."
        )
    return lines


def hardware_table(runs: dict[str, list[dict]]) -> str:
    """The section-7 scenarios of each run set (label -> runs) beside the paper's bounds."""
    names = list(dict.fromkeys(r["scenario"] for rows in runs.values() for r in rows))
    by_name = {label: {r["scenario"]: r for r in rows} for label, rows in runs.items()}
    header = ["scenario", "paper"]
    for label in runs:
        header += [f"{label}: outcome", "e_mean (mm)", "e_std (mm)", "iterations", "VFP error"]
    rows = []
    for name in names:
        opposite = "OC" in name
        paper = (
            f"< {PAPER_TABLE8_MAX_MM} (Table 8)"
            if opposite
            else f"{PAPER_TABLE7_RANGE_MM[0]}-{PAPER_TABLE7_RANGE_MM[1]} (Table 7)"
        )
        row = [name, paper]
        for label in runs:
            run = by_name[label].get(name)
            if run is None:
                row += ["-"] * 5
                continue
            vfp = run.get("vfp_error_mean_m")
            row += [
                run["outcome"],
                mm(run.get("e_mean_m")),
                mm(run.get("e_std_m")),
                str(run.get("iterations", "-")),
                "ground truth" if vfp is None else f"{mm(vfp)} mm mean",
            ]
        rows.append(row)
    return markdown_table(header, rows)


def _hardware_findings(runs: dict[str, list[dict]]) -> list[str]:
    lines = []
    low, high = PAPER_TABLE7_RANGE_MM
    for label, rows in runs.items():
        shapes = [r for r in rows if "OC" not in r["scenario"] and r.get("e_mean_m") is not None]
        opposite = [r for r in rows if "OC" in r["scenario"] and r.get("e_mean_m") is not None]
        text = f"- {label}: {sum(bool(r.get('converged')) for r in rows)} of {len(rows)} converged"
        if shapes:
            values = [r["e_mean_m"] * 1e3 for r in shapes]
            text += (
                f"; U, L, S, M e_mean {min(values):.2f} to {max(values):.2f} mm "
                f"(paper {low} to {high} mm)"
            )
        if opposite:
            values = [r["e_mean_m"] * 1e3 for r in opposite]
            below = sum(v < PAPER_TABLE8_MAX_MM for v in values)
            text += (
                f"; opposite concavity {min(values):.2f} to {max(values):.2f} mm, {below} of "
                f"{len(values)} below the paper's {PAPER_TABLE8_MAX_MM} mm"
            )
        lines.append(text + ".")
    return lines


def report(
    plants: dict[str, list[dict]],
    hardware: dict[str, list[dict]],
    sources: dict[str, str],
    commands: list[str],
) -> str:
    """The markdown report: the scenarios on every plant, then the hardware experiment."""
    lines = [
        "# The scenarios on each plant",
        "",
        "Written by `python -m dlo_drake.studies.plant_tables` from the run summaries of "
        + ", ".join(f"[`{label}`]({path})" for label, path in sources.items())
        + ". Regenerate with",
        "",
        "```sh",
        *commands,
        "```",
        "",
    ]
    if plants:
        lines += [
            "## The named scenarios",
            "",
            "Outcome, final e_mean, iterations and real-time factor (simulated time over the "
            "closed loop's wall time, OCP solves included, on a shared machine) of each "
            "scenario; the default controller (Broyden 0.5) and ISG planner. The last row: "
            "the runs converged, the mean e_mean of those, the iterations of all runs and their "
            "simulated time over their wall time. The machine's load changed during the runs, "
            "and with it the real-time factor; benchmarks/multibody_cost.md measures the "
            "plants' cost on their own.",
            "",
            side_by_side(plants),
            "",
            *_differences(plants),
            "",
        ]
    if hardware:
        lines += [
            "## The paper's hardware experiment (its section 7) in simulation",
            "",
            "L = 350 mm, d = 9 mm, N = 10, lambda = 10 mm, threshold 10 mm. The paper's text "
            f"gives its Table 7 (U, L, S, M) as e_mean between {PAPER_TABLE7_RANGE_MM[0]} and "
            f"{PAPER_TABLE7_RANGE_MM[1]} mm and its Table 8 (opposite concavity) as below "
            f"{PAPER_TABLE8_MAX_MM} mm; its initial shapes exist only as figures, so ours are "
            "the straight cable for U, L, S, M and the mirrored desired shape for OC1..OC4. "
            "e_mean is measured on the plant's true shape; the VFP error is how far the "
            "camera's estimate was from it.",
            "",
            hardware_table(hardware),
            "",
            *_hardware_findings(hardware),
            "",
        ]
    return "\n".join(lines)


def _labelled(values: list[str], option: str) -> list[tuple[str, Path]]:
    pairs = []
    for value in values:
        label, sep, path = value.partition("=")
        if not sep or not label or not path:
            raise TableFileError(f"{option}: expected LABEL=DIR, got {value!r}")
        pairs.append((label, Path(path)))
    return pairs


def _joined(pairs: list[tuple[str, Path]]) -> dict[str, list[dict]]:
    """The runs of each label: a label given more than once joins its directories' runs (one
    scenario file run in parts)."""
    runs: dict[str, list[dict]] = {}
    for label, path in pairs:
        runs.setdefault(label, []).extend(load_runs(path))
    return runs


def main(argv: list[str] | None = None) -> int:
    """Write the report; exit 0, or 2 for a missing or malformed summaries file."""
    parser = argparse.ArgumentParser(prog="python -m dlo_drake.studies.plant_tables")
    parser.add_argument("--plant", action="append", default=[], metavar="LABEL=DIR")
    parser.add_argument("--hardware", action="append", default=[], metavar="LABEL=DIR")
    parser.add_argument("--command", action="append", default=[], help="a regenerating command")
    parser.add_argument("--out", type=Path, required=True, help="the markdown file to write")
    args = parser.parse_args(argv)
    try:
        plant_dirs = _labelled(args.plant, "--plant")
        hardware_dirs = _labelled(args.hardware, "--hardware")
        plants = _joined(plant_dirs)
        hardware = _joined(hardware_dirs)
    except TableFileError as error:
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return 2
    pairs = plant_dirs + hardware_dirs
    labels = [label for label, _ in pairs]
    sources = {}
    for label, path in pairs:
        name = label if labels.count(label) == 1 else f"{label}: {path.name}"
        sources[name] = os.path.relpath((path / "table.md").resolve(), args.out.resolve().parent)
    command = "python -m dlo_drake.studies.plant_tables " + " ".join(
        [f"--plant {shlex.quote(f'{label}={path}')}" for label, path in plant_dirs]
        + [f"--hardware {shlex.quote(f'{label}={path}')}" for label, path in hardware_dirs]
        + [f"--out {args.out}"]
    )
    args.out.write_text(report(plants, hardware, sources, [*args.command, command]) + "\n")
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
