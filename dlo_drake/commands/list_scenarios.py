"""`dlo-drake list FILE`: the names of the scenarios in a file, one a line."""

from pathlib import Path

from dlo_drake.scenario import scenario_names


def add_parser(commands) -> None:
    parser = commands.add_parser("list", help="list the scenarios in a file")
    parser.add_argument("file", type=Path)
    parser.set_defaults(func=run)


def run(args) -> int:
    print("\n".join(scenario_names(args.file)))
    return 0
