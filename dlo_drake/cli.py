"""The `dlo-drake` command line.

    dlo-drake run FILE [--scenario NAME] [--override YAML] [--out DIR] [--meshcat]
                       [--meshcat-host HOST] [--html] [--lcm-url URL]
    dlo-drake fake-station FILE --scenario NAME [--lcm-url URL] [--realtime-rate R]
                           [--camera [--camera-channel CH] [--camera-rate HZ]
                            [--camera-pixel-samples S] [--camera-calibration OUT.yaml]
                            [--truth-channel CH]]
    dlo-drake lcm-relay --station-url URL --controller-url URL [--fault YAML ...] [--seed S]
                        [--start-on CHANNEL] [--forward-channel CHANNEL ...]
                        [--back-channel CHANNEL ...] [--duration S] [--stats OUT.json]
    dlo-drake table FILE [--scenario NAME ...] [--override YAML] [--out DIR]
    dlo-drake report RUN.mcap [--out DIR]
    dlo-drake replay RUN.mcap --html OUT.html
    dlo-drake vfp (IMAGE | --source URI [--lcm-url URL] [--timeout S]) --num-points N
                  [--spacing-px S | --calibration FILE] [--json OUT] [--debug-image OUT.png]
                  [--config VFP.yaml] [--mask MASK.png]
    dlo-drake vfp-setup IMAGE [--out VFP.yaml] [--debug-image OUT.png]
    dlo-drake calibrate-table IMAGE (--checkerboard COLSxROWS --square M | --points FILE)
                              --out CALIBRATION.yaml
    dlo-drake camera-shapes FILE --scenario NAME --source URI --calibration FILE
                            [--clamp-offset M] [--rate HZ] [--max-age S] [--lcm-url URL]
                            [--duration S] [--config VFP.yaml]
    dlo-drake reproduce --study STUDY [--out DIR] [--workers K] [--backend local|ray]
    dlo-drake list [FILE]
    dlo-drake check-workspace [--scenarios FILE] [--directives URL] [--clearance] [NAME ...]

Each command is a module of dlo_drake.commands. Exit status (dlo_drake.exit_codes): 0 when
the runs completed (converged or not), 1 for a bug (its traceback is shown), 2 for a user
mistake (the message names the file and field), 3 when a robot or the shape source went silent
(the arms hold), 130 when interrupted (the summary and log are still written).
"""

import argparse
import signal
import sys

from dlo_drake import stop
from dlo_drake.commands import (
    calibrate_table,
    camera_shapes,
    check_workspace,
    fake_station,
    lcm_relay,
    list_scenarios,
    replay,
    report,
    reproduce,
    run,
    table,
    vfp,
    vfp_setup,
)
from dlo_drake.errors import DloDrakeError
from dlo_drake.exit_codes import INTERRUPTED, error_exit_status

COMMANDS = (
    run,
    fake_station,
    lcm_relay,
    table,
    report,
    replay,
    vfp,
    vfp_setup,
    calibrate_table,
    camera_shapes,
    list_scenarios,
    reproduce,
    check_workspace,
)


def parser() -> argparse.ArgumentParser:
    """The command line's parser: one subparser per module of COMMANDS."""
    top = argparse.ArgumentParser(prog="dlo-drake", description=__doc__.split("\n\n")[0])
    commands = top.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(commands)
    return top


def _interrupt(signum, frame):
    """SIGINT / SIGTERM: ask a running simulation to stop at its next step (dlo_drake.stop);
    otherwise, or on a second signal, interrupt."""
    if not stop.request():
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit status. Only the project's own errors and
    interruption are caught: any other exception is a bug and propagates with its traceback."""
    args = parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # A stop request ends a run like Ctrl-C.
    signal.signal(signal.SIGINT, _interrupt)  # Also when the process started with it ignored.
    try:
        return args.func(args)
    except DloDrakeError as error:
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return error_exit_status(error)
    except KeyboardInterrupt:
        print("dlo-drake: interrupted", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
