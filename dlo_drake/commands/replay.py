"""`dlo-drake replay RUN.mcap --html OUT.html`: a self-contained Meshcat replay of a run's log."""

from pathlib import Path

from dlo_drake.commands.arguments import make_dir, read_log


def add_parser(commands) -> None:
    parser = commands.add_parser("replay", help="a self-contained HTML replay of a run's log")
    parser.add_argument("log", type=Path, help="a run.mcap")
    parser.add_argument("--html", type=Path, required=True, help="the HTML file to write")
    parser.set_defaults(func=run)


def run(args) -> int:
    from dlo_drake.viz import replay_html

    record = read_log(args.log)
    make_dir(args.html.parent, "--html")
    print(replay_html(record, args.html))
    return 0
