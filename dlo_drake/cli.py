"""The `dlo-drake` command line.

    dlo-drake run FILE [--scenario NAME] [--override YAML] [--out DIR]
    dlo-drake table FILE [--scenario NAME ...] [--override YAML] [--out DIR]
    dlo-drake list FILE

`run` simulates one scenario's closed loop, prints one result line and writes DIR/summary.json
and DIR/shapes.png. `table` runs several (all by default) and prints a markdown table, writing
DIR/summaries.json and DIR/table.md.

Exit status: 0 when the runs completed (converged or not), 2 for a user mistake (the message
names the file and field), 130 when interrupted.
"""

import argparse
import json
import signal
import sys
from pathlib import Path

from dlo_drake.scenario import ScenarioError, load_scenario, scenario_names


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dlo-drake", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate one scenario's closed loop")
    run.add_argument("file", type=Path, help="scenario YAML file, e.g. diagrams/mass_spring.yaml")
    run.add_argument("--scenario", help="scenario name in FILE (needed when it holds several)")
    run.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    run.add_argument("--out", type=Path, help="output directory (default runs/<scenario>)")
    run.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    table = commands.add_parser("table", help="run several scenarios and tabulate them")
    table.add_argument("file", type=Path, help="scenario YAML file")
    table.add_argument("--scenario", nargs="+", help="scenario names (default: all)")
    table.add_argument("--override", help="YAML/JSON mapping applied over every scenario")
    table.add_argument("--out", type=Path, help="also write summaries.json and table.md here")
    listing = commands.add_parser("list", help="list the scenarios in a file")
    listing.add_argument("file", type=Path)
    return parser


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # A stop request ends a run like Ctrl-C.
    try:
        if args.command == "list":
            print("\n".join(scenario_names(args.file)))
            return 0
        if args.command == "table":
            return _table(args)
        return _run(args)
    except ScenarioError as error:
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dlo-drake: interrupted", file=sys.stderr)
        return 130


def _run(args) -> int:
    scenario = load_scenario(args.file, args.scenario, args.override)
    name = args.scenario or scenario_names(args.file)[0]
    out = args.out or Path("runs") / name
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ScenarioError(f"--out {out}: cannot create the directory: {error}") from None

    # Imported here so that `list` and scenario errors answer without loading Drake systems.
    from dlo_drake.io.report import write_report
    from dlo_drake.simulation import run

    def progress(iteration: int, budget: int) -> None:
        if not args.quiet:
            print(f"  {name}: iteration {iteration} / {budget}", file=sys.stderr)

    result = run(scenario, name=name, progress=progress)
    summary = result.summary
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_report(result.record, out)
    print(
        f"{name}: {summary['outcome']} "
        f"e_mean={summary['e_mean_m'] * 1e3:.2f} mm e_std={summary['e_std_m'] * 1e3:.2f} mm "
        f"(threshold {summary['threshold_m'] * 1e3:.1f} mm) iterations={summary['iterations']} "
        f"K={summary['num_shapes']} wall={summary['wall_time_s']:.2f} s -> {out}"
    )
    if summary["interrupted"]:
        print("dlo-drake: interrupted; the summary holds the state reached", file=sys.stderr)
        return 130
    return 0


def _table(args) -> int:
    from dlo_drake.sweep import markdown_table, sweep

    def progress(name: str, summary: dict) -> None:
        verdict = "converged" if summary["converged"] else "NOT converged"
        print(f"  {name}: {verdict} e_mean={summary['e_mean_m'] * 1e3:.2f} mm", file=sys.stderr)

    summaries = sweep(args.file, args.override, args.scenario, progress)
    table = markdown_table(summaries)
    print(table)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summaries.json").write_text(json.dumps(summaries, indent=2) + "\n")
        (args.out / "table.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
