"""`dlo-drake lcm-relay --station-url URL --controller-url URL [--fault YAML ...]`: forward LCM
between the arms' bus and the controller's, injecting link faults
(dlo_drake.hardware.link_faults), until stopped."""

from pathlib import Path


def add_parser(commands) -> None:
    parser = commands.add_parser("lcm-relay", help="relay LCM to the controller with faults")
    parser.add_argument("--station-url", required=True, help="LCM URL of the arms")
    parser.add_argument("--controller-url", required=True, help="LCM URL of the controller")
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        help="a YAML mapping, e.g. '{kind: drop, fraction: 0.2}' (repeat; applied in order)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of the faults")
    parser.add_argument("--start-on", help="fault times count from the first message on this")
    parser.add_argument(
        "--forward-channel",
        nargs="+",
        default=["IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT", "DLO_POINTS"],
        help="channels forwarded with the faults from the arms to the controller",
    )
    parser.add_argument(
        "--back-channel",
        nargs="+",
        default=["IIWA_COMMAND_LEFT", "IIWA_COMMAND_RIGHT"],
        help="channels forwarded unchanged from the controller to the arms",
    )
    parser.add_argument(
        "--duration", type=float, default=float("inf"), help="stop after this many seconds"
    )
    parser.add_argument("--stats", type=Path, help="write the relay's counts here (JSON)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from dlo_drake.hardware.link_faults import relay_command

    relay_command(
        station_url=args.station_url,
        controller_url=args.controller_url,
        faults=args.fault,
        forward_channels=args.forward_channel,
        back_channels=args.back_channel,
        seed=args.seed,
        start_on=args.start_on,
        duration=args.duration,
        stats_path=args.stats,
    )
    return 0
