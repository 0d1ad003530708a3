"""`dlo-drake reproduce --study STUDY [...]`: the paper's simulation studies (dlo_drake.studies)."""

from dlo_drake.studies.cli import add_reproduce_parser, reproduce_command


def add_parser(commands) -> None:
    add_reproduce_parser(commands).set_defaults(func=run)


def run(args) -> int:
    return reproduce_command(args)
