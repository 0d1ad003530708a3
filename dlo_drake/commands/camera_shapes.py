"""`dlo-drake camera-shapes FILE --scenario NAME --source URI --calibration FILE [...]`: the
camera process of a real-arm deployment.

Frames from a camera (or a video, a folder, LCM images) go through the VFP and are published
as the scenario's shape channel; a failed frame publishes nothing, so the controller's shape
watchdog holds the arms.
"""

import sys
from pathlib import Path

from dlo_drake.commands.arguments import lcm_scenario
from dlo_drake.errors import UserError


def add_parser(commands) -> None:
    parser = commands.add_parser("camera-shapes", help="publish the VFP's shapes of a camera")
    parser.add_argument("file", help="scenario YAML file with plant: !IiwaLcm (or a shipped name)")
    parser.add_argument("--scenario", help="scenario name in FILE (its DLO and LCM settings)")
    parser.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    parser.add_argument(
        "--source", required=True, help="video:0, video:FILE, folder:DIR, lcm:CHANNEL, realsense"
    )
    parser.add_argument(
        "--calibration", type=Path, required=True, help="the camera's plane calibration YAML"
    )
    parser.add_argument(
        "--clamp-offset",
        type=float,
        default=0.0,
        help="m from the cable's visible start to c_1 (negative: c_1 hidden in the tool)",
    )
    parser.add_argument("--rate", type=float, default=10.0, help="shapes per second (Hz)")
    parser.add_argument(
        "--max-age",
        type=float,
        default=0.5,
        help="s: an older frame gives no shape (the controller's shape_timeout is 0.5 s)",
    )
    parser.add_argument("--lcm-url", help="LCM URL (default: the scenario's)")
    parser.add_argument(
        "--duration", type=float, default=float("inf"), help="stop after this many seconds"
    )
    parser.add_argument("--config", type=Path, help="a VFP.yaml of VfpConfig fields")
    parser.set_defaults(func=run)


def run(args) -> int:
    from pydrake.lcm import DrakeLcm

    from dlo_drake.hardware.shape_publisher import (
        build_camera_shape_process,
        run_camera_shape_process,
    )
    from dlo_drake.perception.calibration import PlaneCalibration
    from dlo_drake.perception.frame_sources import open_frame_source
    from dlo_drake.perception.vfp_config import load_vfp_config
    from dlo_drake.scenario import IiwaLcm

    scenario = lcm_scenario(args)
    if not isinstance(scenario.plant, IiwaLcm):
        raise UserError(f"{args.file}: camera-shapes needs a scenario with plant: !IiwaLcm")
    if not args.rate > 0:
        raise UserError(f"--rate must be a number of shapes per second > 0, got {args.rate}")
    if not args.max_age > 0:
        raise UserError(f"--max-age must be a number of seconds > 0, got {args.max_age}")
    period = 1.0 / args.rate
    config = None if args.config is None else load_vfp_config(args.config)
    calibration = PlaneCalibration.load(args.calibration)
    source = open_frame_source(
        args.source, period=period, max_age=args.max_age, lcm_url=scenario.plant_lcm_bus().lcm_url
    )
    process = build_camera_shape_process(
        source,
        calibration,
        scenario.dlo_params(),
        lcm=DrakeLcm(scenario.plant_lcm_bus().lcm_url),
        channel=scenario.plant.shape_channel,
        period=period,
        clamp_offset=args.clamp_offset,
        config=config,
    )
    channel, url = scenario.plant.shape_channel, scenario.plant_lcm_bus().lcm_url
    print(f"dlo-drake: shapes from {args.source} on {channel} ({url})", file=sys.stderr)
    with source:
        simulator = run_camera_shape_process(process, args.duration)
    context = process.vfp.GetMyContextFromRoot(simulator.get_context())
    published, held = process.publisher.published, process.publisher.held_back
    print(
        f"dlo-drake: {published} shapes published, {held} held back "
        f"(last VFP error: {process.vfp.last_error(context) or 'none'})",
        file=sys.stderr,
    )
    return 0
