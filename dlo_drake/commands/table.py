"""`dlo-drake table FILE [--scenario NAME ...] [--override YAML] [--out DIR]`: run several
scenarios and print a markdown table of their outcomes."""

import json
import sys
from pathlib import Path

from dlo_drake.commands.arguments import make_dir
from dlo_drake.models import resolve_scenario_file


def add_parser(commands) -> None:
    parser = commands.add_parser("table", help="run several scenarios and tabulate them")
    parser.add_argument("file", help="scenario YAML file, or a shipped file's name")
    parser.add_argument("--scenario", nargs="+", help="scenario names (default: all)")
    parser.add_argument("--override", help="YAML/JSON mapping applied over every scenario")
    parser.add_argument("--out", type=Path, help="also write summaries.json and table.md here")
    parser.set_defaults(func=run)


def run(args) -> int:
    from dlo_drake.sweep import markdown_table, sweep

    def progress(name: str, summary) -> None:
        print(
            f"  {name}: {summary.outcome} e_mean={summary.e_mean_m * 1e3:.2f} mm", file=sys.stderr
        )

    summaries = sweep(resolve_scenario_file(args.file), args.override, args.scenario, progress)
    table = markdown_table(summaries)
    print(table)
    if args.out:
        make_dir(args.out, "--out")
        rows = [summary.to_dict() for summary in summaries]
        (args.out / "summaries.json").write_text(json.dumps(rows, indent=2) + "\n")
        (args.out / "table.md").write_text(table + "\n")
    return 0
