"""`dlo-drake check-workspace`: can the two arms follow every clamp pose the closed loop visits?

    dlo-drake check-workspace [--scenarios FILE] [--directives URL] [--clearance] [NAME ...]

Runs each scenario of FILE (default the shipped mass_spring.yaml; all of them unless NAMEs are
given), turns every control tick's shape into the two grippers' planar poses
(`gripper_poses_from_points`) and solves, tick by tick, the two-arm inverse kinematics of
dlo_drake.plants.workspace_check on the layout of the directives. It prints, per scenario, the
ticks checked, those without a solution, the smallest joint-limit margin (to the model limits,
rad) and where, the largest joint step between ticks (rad) and, with --clearance, the smallest
distances arm to arm and arm to table or gantry (m; informative, not a pass criterion).

Exit status 0 when every tick of every scenario has a solution, 1 otherwise, 2 for a user
mistake (an unknown file or scenario).
"""

import argparse
import math

import numpy as np

from dlo_drake.errors import UserError
from dlo_drake.models import resolve_scenario_file
from dlo_drake.plants.workspace_check import (
    DIRECTIVES,
    ClampIk,
    Clearance,
    check_track,
    load_plant,
    position_name,
)

DEFAULT_SCENARIOS = "mass_spring.yaml"


def add_parser(commands) -> argparse.ArgumentParser:
    """Add the `check-workspace` subparser to the sub-parsers `commands`."""
    parser = commands.add_parser(
        "check-workspace",
        help="inverse kinematics of both arms at every tick of every scenario",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("names", nargs="*", metavar="NAME", help="scenarios (default: all)")
    parser.add_argument(
        "--scenarios",
        default=DEFAULT_SCENARIOS,
        metavar="FILE",
        help=f"scenario file, a path or a shipped file's name (default: {DEFAULT_SCENARIOS})",
    )
    parser.add_argument(
        "--directives",
        default=DIRECTIVES,
        metavar="URL",
        help="the two-arm layout, a path or package:// URL (default: the shipped layout)",
    )
    parser.add_argument("--clearance", action="store_true", help="also report arm distances")
    parser.set_defaults(func=run)
    return parser


def scenario_tracks(path, names=None) -> dict:
    """Run scenarios of the file `path`: {name: {"ticks": (T, 6), "settled": (6,), "final":
    (6,)}}, the gripper poses (m, rad) at each control tick and of the settled initial and the
    final shapes.

    Raises:
        UserError: a name the file does not have.
    """
    from dlo_drake.plants.mass_spring import gripper_poses_from_points
    from dlo_drake.scenario import load_scenario, scenario_names
    from dlo_drake.simulation import run as run_scenario

    available = scenario_names(path)
    unknown = [name for name in names or () if name not in available]
    if unknown:
        raise UserError(f"{path}: no scenario {', '.join(unknown)} (has {', '.join(available)})")
    tracks = {}
    for name in names or available:
        result = run_scenario(load_scenario(path, name), name=name)
        tracks[name] = {
            "ticks": np.array([gripper_poses_from_points(p) for p in result.record.points]),
            "settled": gripper_poses_from_points(np.array(result.summary.settled_initial_points)),
            "final": gripper_poses_from_points(np.array(result.summary.final_points)),
        }
    return tracks


def run(args) -> int:
    """Check every tick of the chosen scenarios; 0 when all have a solution, else 1."""
    path = resolve_scenario_file(args.scenarios)
    tracks = scenario_tracks(path, args.names or None)
    plant = load_plant(args.directives)
    ik = ClampIk(plant)
    clearance = Clearance(args.directives) if args.clearance else None
    print(f"{path.name}: {len(tracks)} scenarios; clamp height h = {ik.height:.3f} m")
    header = f"{'scenario':9} {'ticks':>5} {'fail':>4} {'margin':>7} {'joint':24} {'step':>6}"
    print(header + (f" {'arm-arm':>8} {'arm-scene':>9}" if clearance else ""))
    total = failed = 0
    worst = (math.inf, "", "")
    max_step = position_error = angle_error = 0.0
    for name, track in tracks.items():
        check = check_track(ik, track["ticks"])
        total += check.ticks
        failed += len(check.failures)
        joint = position_name(plant, check.min_margin_joint)
        if check.min_margin < worst[0]:
            worst = (check.min_margin, name, joint)
        max_step = max(max_step, check.max_step)
        position_error = max(position_error, check.position_error)
        angle_error = max(angle_error, check.angle_error)
        line = (
            f"{name:9} {check.ticks:5d} {len(check.failures):4d} {check.min_margin:7.3f} "
            f"{joint:24} {check.max_step:6.3f}"
        )
        if clearance:
            distances = np.array([clearance(q) for q in check.q])
            line += f" {distances[:, 0].min():8.3f} {distances[:, 1].min():9.3f}"
        if check.failures:
            line += f"  failed ticks: {check.failures}"
        print(line, flush=True)
    print(
        f"total: {total} ticks x 2 clamps, {failed} without a solution; smallest joint-limit "
        f"margin {worst[0]:.3f} rad ({worst[2]} in {worst[1]}); largest joint step "
        f"{max_step:.3f} rad; clamp errors <= {position_error * 1e3:.2f} mm, "
        f"{math.degrees(angle_error):.2f} deg"
    )
    return 1 if failed else 0
