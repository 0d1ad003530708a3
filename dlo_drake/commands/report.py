"""`dlo-drake report RUN.mcap [--out DIR]`: a run's figures and table, remade from its log."""

from pathlib import Path

from dlo_drake.commands.arguments import make_dir, read_log


def add_parser(commands) -> None:
    parser = commands.add_parser("report", help="figures and a table from a run's log")
    parser.add_argument("log", type=Path, help="a run.mcap")
    parser.add_argument("--out", type=Path, help="output directory (default: the log's)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from dlo_drake.io.report import write_camera_overlay, write_report

    record = read_log(args.log)
    out = make_dir(args.out or args.log.parent, "--out")
    for path in write_report(record, out):
        print(path)
    if write_camera_overlay(args.log, out / "camera.png"):
        print(out / "camera.png")
    return 0
