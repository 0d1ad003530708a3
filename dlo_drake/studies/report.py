"""The studies' reports: `write_study` writes one study's JSON, figures and markdown (through
its module's `report`), `write_index` the `all` index beside the paper's numbers."""

import json
from pathlib import Path

from dlo_drake.studies.reporting import (
    DIFFERENCES,
    REGENERATE,
    count_converged,
    limits_section,
    markdown_table,
    plant_description,
    scenario_file_of,
    subset_note,
    write_json,
)
from dlo_drake.studies.studies import ALL_STUDIES, STUDY_NAMES, study_module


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
    module = study_module(name)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    text, figures = module.report(summaries, limits, out, meta or {})
    if module.PAPER:
        text += "\n" + limits_section(summaries, limits) + "\n" + DIFFERENCES
    dropped = getattr(module, "DROPPED_FIELDS", ())
    rows = [{k: v for k, v in s.items() if k not in dropped} for s in summaries]
    json_path = write_json(rows, out / f"{name}.json")
    markdown = out / f"{name}.md"
    markdown.write_text(text.rstrip() + "\n")
    return [json_path, *figures, markdown]


def headlines(results: dict[str, list[dict]]) -> list[str]:
    """The acceptance figures of the studies present in `results`, as markdown bullets."""
    lines = []
    for name, summaries in results.items():
        if summaries:
            lines += study_module(name).headlines(summaries)
    return lines


def write_index(results: dict[str, list[dict]], out: Path, meta: dict) -> Path:
    """`out/README.md`: the headline figures of every study, linked to their reports."""
    lines = [
        "# Reproduced simulation studies",
        "",
        "The paper's simulation studies (Almaghout & Klimchik, section 6) "
        f"on the scenarios of `{scenario_file_of(meta)}`, {plant_description(meta)}. "
        "Regenerate everything with",
        "",
        "```sh",
        meta.get("command", REGENERATE),
        "```",
        "",
    ]
    lines += subset_note(meta)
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
        rows.append([f"[{name}]({name}.md)", len(summaries), count_converged(summaries)])
    lines += [markdown_table(["study", "runs", "converged"], rows), ""]
    lines += [
        "Each study's report says what differs from the paper: our own initial shapes, the "
        "online Jacobian correction (table6, concavity and isg-vs-linear run the paper's "
        "controller too), the 1 s control "
        "period, the stop rule, the plant's solver and the machine.",
        "",
    ]
    lines += _other_studies(results, Path(out))
    lines += _other_plants(Path(out))
    path = Path(out) / "README.md"
    path.write_text("\n".join(lines))
    return path


def _other_studies(results: dict[str, list[dict]], out: Path) -> list[str]:
    """Headlines of the studies outside `--study all` whose results are in `out`."""
    lines = []
    for name in STUDY_NAMES:
        path = out / f"{name}.json"
        if name in results or name in ALL_STUDIES or not path.is_file():
            continue
        meta = out / f"{name}_meta.json"
        command = (
            json.loads(meta.read_text()).get("sweep", {}).get("command") if meta.is_file() else None
        )
        lines += [f"### [{name}]({name}.md)", ""]
        if command:
            lines += [f"Made by `{command}`.", ""]
        lines += [*study_module(name).headlines(json.loads(path.read_text())), ""]
    return ["## Other studies (not part of `--study all`)", "", *lines] if lines else []


def _other_plants(out: Path) -> list[str]:
    """Links to the other reports in `out` (markdown files that are no study's report) and in
    its subdirectories (the studies on other scenario files and plants: their index first),
    each with its title."""
    studies = {f"{name}.md" for name in STUDY_NAMES} | {"README.md"}
    paths = [p for p in sorted(out.glob("*.md")) if p.name not in studies]
    for folder in sorted(p for p in out.iterdir() if p.is_dir()):
        index = folder / "README.md"
        others = [p for p in sorted(folder.glob("*.md")) if p.name not in studies]
        paths += ([index] if index.is_file() else []) + (others if index.is_file() else [])
    lines = []
    for path in paths:
        title = next(
            (line[2:] for line in path.read_text().splitlines() if line.startswith("# ")), ""
        )
        relative = path.relative_to(out).as_posix()
        if path.name == "README.md":  # its title, then its first sentence
            first = next((line for line in path.read_text().splitlines()[1:] if line.strip()), "")
            title = f"{title}: {first.split('. ')[0].rstrip('.')}."
        lines.append(f"- [{relative}]({relative}): {title}")
    return ["## Other reports and plants", "", *lines, ""] if lines else []
