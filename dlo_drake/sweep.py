"""Run every scenario of a file (optionally with one override) and tabulate the outcomes."""

import typing
from pathlib import Path

from dlo_drake.io.run_summary import RunSummary
from dlo_drake.scenario import load_scenario, scenario_names
from dlo_drake.simulation import run

COLUMNS = (
    "scenario",
    "method",
    "K",
    "iterations",
    "budget",
    "e_mean (mm)",
    "e_std (mm)",
    "converged",
    "wall (s)",
)


def sweep(
    path: Path,
    override: str | None = None,
    names: list[str] | None = None,
    progress: typing.Callable[[str, RunSummary], None] | None = None,
) -> list[RunSummary]:
    """The summaries of the named scenarios of `path` (all when None), in order.

    Args:
        path: a scenario file.
        override: a YAML mapping applied over every scenario.
        names: the scenarios to run.
        progress: called as progress(name, summary) after each run.
    """
    names = names or scenario_names(path)
    scenarios = [(name, load_scenario(path, name, override)) for name in names]  # fail early
    summaries = []
    for name, scenario in scenarios:
        summary = run(scenario, name=name).summary
        if summary.interrupted:
            raise KeyboardInterrupt  # A stop request ends the sweep, not only this run.
        summaries.append(summary)
        if progress is not None:
            progress(name, summary)
    return summaries


def markdown_table(summaries: list[RunSummary]) -> str:
    """A markdown table of run summaries, one row each."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for s in summaries:
        cells = (
            s.scenario,
            s.method,
            s.num_shapes,
            s.iterations,
            s.iteration_budget,
            f"{s.e_mean_m * 1e3:.2f}",
            f"{s.e_std_m * 1e3:.2f}",
            "yes" if s.converged else "**no**",
            f"{s.wall_time_s:.2f}",
        )
        lines.append("| " + " | ".join(map(str, cells)) + " |")
    converged = sum(s.converged for s in summaries)
    lines.append(f"\n{converged} of {len(summaries)} converged.")
    return "\n".join(lines)
