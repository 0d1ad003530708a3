"""`dlo-drake list [FILE]`: the names of the scenarios in a file, one a line; without FILE,
the scenario files that ship with the package."""

from dlo_drake.models import resolve_scenario_file, shipped_scenario_files
from dlo_drake.scenario import scenario_names


def add_parser(commands) -> None:
    parser = commands.add_parser("list", help="list the scenarios in a file, or the shipped files")
    parser.add_argument("file", nargs="?", help="a scenario file, or a shipped file's name")
    parser.set_defaults(func=run)


def run(args) -> int:
    if args.file is None:
        print("\n".join(str(path) for path in shipped_scenario_files()))
    else:
        print("\n".join(scenario_names(resolve_scenario_file(args.file))))
    return 0
