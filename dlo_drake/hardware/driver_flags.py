"""The fake station's driver flags (`dlo-drake fake-station`): which of kuka_driver.cc's
behaviours its drivers follow (dlo_drake.hardware.kuka_driver_emulator) and an optional push
on one tool (dlo_drake.hardware.tool_loads). Every behaviour is on by default."""

import argparse
import typing

from dlo_drake.errors import UserError

if typing.TYPE_CHECKING:  # The systems load Drake's: imported when the flags are read.
    from dlo_drake.hardware.kuka_driver_emulator import DriverBehaviour
    from dlo_drake.hardware.tool_loads import ToolPush

SWITCHES = {
    "entry-hold": ("hold_entry_position", "holding the entry position until a command"),
    "limit-clamp": ("clamp_joint_limits", "clamping commands 1 degree inside the joint limits"),
    "torque-stop": ("torque_stop", "stopping a driver on an external torque over its limit"),
    "telemetry": ("telemetry", "publishing IIWA_STATUS_TELEMETRY<suffix>"),
}


def add_driver_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the driver flags to the fake-station parser, as one group."""
    group = parser.add_argument_group(
        "driver", "the emulated drake-iiwa-driver (kuka_driver.cc; each behaviour on by default)"
    )
    group.add_argument(
        "--num-robots",
        type=int,
        choices=(1, 2),
        help="arms per driver: 1 (a driver per arm) or 2 (one for both, 14 joints on "
        "IIWA_STATUS); default: the scenario's plant.driver_num_robots",
    )
    group.add_argument(
        "--sync-measurements",
        type=int,
        help="statuses of the clock sync; utime -1 until then (default the driver's 200; 0: "
        "host time at once)",
    )
    group.add_argument(
        "--start-command-guard",
        type=float,
        help="abort on a command within this many s of the first status (default the "
        "driver's 0.25; 0: no guard)",
    )
    group.add_argument(
        "--ext-trq-limit",
        type=float,
        help="external torque limit, N m, scaled per joint by 1, 1, 1, 0.5, 0.2, 0.2, 0.1 "
        "(default the driver's 60)",
    )
    group.add_argument("--joint-ext-trq-limit", help="7 comma-separated limits, N m")
    for flag, (_, what) in SWITCHES.items():
        group.add_argument(f"--no-{flag}", action="store_true", help=f"no {what}")
    group.add_argument(
        "--push",
        help="ARM,T,FX,FY,FZ: push the left or right tool's clamp point with this force (N, "
        "world frame) from T s of simulated time on",
    )


def driver_options(args: argparse.Namespace) -> tuple["DriverBehaviour", "ToolPush | None"]:
    """The DriverBehaviour and the push (or None) of parsed driver flags.

    Raises:
        UserError: naming the flag and what it expects.
    """
    from dlo_drake.hardware.kuka_driver_emulator import (
        DriverBehaviour,
        parse_joint_ext_trq_limit,
    )

    values = {}
    for flag, field, valid, expected in (
        ("sync_measurements", "sync_measurements", lambda v: v >= 0, ">= 0"),
        ("start_command_guard", "start_command_guard", lambda v: v >= 0, ">= 0 s"),
        ("ext_trq_limit", "ext_trq_limit", lambda v: v > 0, "> 0 N m"),
    ):
        value = getattr(args, flag)
        if value is not None:
            if not valid(value):
                raise UserError(f"--{flag.replace('_', '-')} must be {expected}, got {value}")
            values[field] = value
    if args.joint_ext_trq_limit is not None:
        try:
            values["joint_ext_trq_limit"] = parse_joint_ext_trq_limit(args.joint_ext_trq_limit)
        except ValueError as error:
            raise UserError(str(error)) from None
    for flag, (field, _) in SWITCHES.items():
        values[field] = not getattr(args, "no_" + flag.replace("-", "_"))
    return DriverBehaviour(**values), None if args.push is None else parse_push(args.push)


def parse_push(text: str) -> "ToolPush":
    """--push's value, e.g. "left,4.0,0,0,-200".

    Raises:
        UserError: not ARM,T,FX,FY,FZ with ARM left or right and T >= 0.
    """
    from dlo_drake.hardware.tool_loads import ToolPush

    parts = text.split(",")
    try:
        arm = ("left", "right").index(parts[0])
        start, *force = (float(part) for part in parts[1:])
        if len(force) != 3 or not start >= 0:
            raise ValueError
    except ValueError:
        raise UserError(
            f"--push must be ARM,T,FX,FY,FZ with ARM left or right, T >= 0 s and the force in "
            f"N, got {text!r}"
        ) from None
    return ToolPush(arm, start, tuple(force))
