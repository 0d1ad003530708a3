"""The `dlo-drake` subcommands, one module each.

Each module defines `add_parser(commands)`, which adds its subparser to the `argparse`
sub-parsers `commands` and sets `run` as the subparser's `func` default, and
`run(args) -> int`, which returns the exit status. `dlo_drake.cli` lists the modules.
"""
