"""`dlo-drake fake-station FILE --scenario NAME [...]`: stand in for the two arms over LCM
until stopped: the simulated arms carrying the DLO, speaking the drake-iiwa-driver protocol,
and optionally the station's front camera (see README, Deployment)."""

import dataclasses
import sys
from pathlib import Path

from dlo_drake.commands.arguments import lcm_scenario
from dlo_drake.errors import UserError
from dlo_drake.exit_codes import error_exit_status
from dlo_drake.hardware.driver_flags import add_driver_arguments
from dlo_drake.scenario import ScenarioError


def add_parser(commands) -> None:
    parser = commands.add_parser("fake-station", help="stand in for the two arms over LCM")
    parser.add_argument("file", help="scenario YAML file with plant: !IiwaLcm (or a shipped name)")
    parser.add_argument("--scenario", help="scenario name in FILE (its initial shape is used)")
    parser.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    parser.add_argument("--lcm-url", help="LCM URL (default: the scenario's)")
    parser.add_argument("--realtime-rate", type=float, help="pace, x real time (0: free)")
    parser.add_argument(
        "--duration",
        type=float,
        default=float("inf"),
        help="stop after this many simulated seconds (default: when stopped)",
    )
    parser.add_argument(
        "--camera",
        action="store_true",
        help="also render the station's front camera and publish its frames (JPEG "
        "lcmt_image_array); the true DLO points are then not published (camera-shapes does)",
    )
    parser.add_argument("--camera-channel", help="the frames' LCM channel (default DLO_CAMERA)")
    parser.add_argument(
        "--camera-rate",
        type=float,
        help="frames per second, Hz (default 5)",
    )
    parser.add_argument(
        "--camera-pixel-samples",
        type=int,
        help="rendered samples per pixel along each axis, averaged (default 1; a render's cost "
        "grows as its square)",
    )
    parser.add_argument(
        "--camera-calibration",
        type=Path,
        help="write the camera's plane calibration here (YAML, for camera-shapes --calibration)",
    )
    parser.add_argument(
        "--truth-channel", help="with --camera, publish the true DLO points on this channel"
    )
    add_driver_arguments(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    import time

    from dlo_drake.hardware.driver_flags import driver_options
    from dlo_drake.hardware.fake_station import FakeStation
    from dlo_drake.hardware.kuka_driver_emulator import DriverAbort
    from dlo_drake.hardware.station_camera import CameraFeed
    from dlo_drake.perception.calibration import CalibrationError
    from dlo_drake.plants.arm_rig import StationError
    from dlo_drake.plants.iiwa_station import FRONT_CAMERA
    from dlo_drake.scenario import IiwaLcm
    from dlo_drake.task import task_shapes

    scenario = lcm_scenario(args)
    if not isinstance(scenario.plant, IiwaLcm):
        raise UserError(f"{args.file}: fake-station needs a scenario with plant: !IiwaLcm")
    camera_options = {
        "--camera-channel": args.camera_channel,
        "--camera-rate": args.camera_rate,
        "--camera-pixel-samples": args.camera_pixel_samples,
        "--camera-calibration": args.camera_calibration,
        "--truth-channel": args.truth_channel,
    }
    camera = None
    if args.camera:
        feed = {"channel": args.camera_channel, "rate": args.camera_rate}
        try:
            if args.camera_pixel_samples is not None:
                feed["camera"] = dataclasses.replace(
                    FRONT_CAMERA, pixel_samples=args.camera_pixel_samples
                )
            camera = CameraFeed(**{key: value for key, value in feed.items() if value is not None})
        except ValueError as error:
            raise UserError(f"fake-station --camera: {error}") from None
        if args.camera_calibration is not None:
            try:
                camera.calibration(scenario.plant.clamp_height).save(args.camera_calibration)
            except CalibrationError as error:
                raise UserError(f"--camera-calibration: {error}") from None
    else:
        given = [option for option, value in camera_options.items() if value is not None]
        if given:
            raise UserError(f"{given[0]} needs --camera")
    if args.num_robots is not None:
        scenario.plant.driver_num_robots = args.num_robots
    behaviour, push = driver_options(args)
    initial, _ = task_shapes(scenario)
    try:
        station = FakeStation(
            scenario.plant,
            scenario.dlo_params(),
            initial,
            camera,
            args.truth_channel,
            behaviour=behaviour,
            push=push,
            realtime_rate=1.0 if args.realtime_rate is None else args.realtime_rate,
            lcm_url=scenario.plant_lcm_bus().lcm_url,
        )
    except StationError as error:
        raise ScenarioError(f"{args.file}: {error}") from None
    except ValueError as error:  # The truth channel is the shape channel.
        raise UserError(f"--truth-channel: {error}") from None
    with station:
        url = scenario.plant_lcm_bus().lcm_url
        print(f"dlo-drake: fake station on {url}; stop with Ctrl-C", file=sys.stderr)
        if camera is not None:
            truth = args.truth_channel or "no channel"
            print(
                f"dlo-drake: camera frames on {camera.channel} at {camera.rate:g} Hz; the true "
                f"points on {truth}, none on {scenario.plant.shape_channel}",
                file=sys.stderr,
            )
        started = time.monotonic()
        try:
            reached = station.run(args.duration)
        except DriverAbort as error:  # As kuka_driver.cc's process, the station ends.
            print(f"dlo-drake: fake station: {error}", file=sys.stderr)
            return error_exit_status(error)
        wall = time.monotonic() - started
        stats = station.camera_stats()
    print(
        f"dlo-drake: fake station stopped at t = {reached:.2f} s "
        f"({reached / wall if wall > 0 else float('nan'):.3f} x real time)",
        file=sys.stderr,
    )
    if stats is not None:
        print(
            f"dlo-drake: camera: {stats.frames} frames of {stats.snapshots} snapshots "
            f"({stats.frames / wall if wall > 0 else float('nan'):.2f} Hz), render + encode "
            f"mean {stats.mean_frame_s * 1e3:.0f} ms, max {stats.max_frame_s * 1e3:.0f} ms; "
            f"camera process exit code {station.camera.exitcode}",
            file=sys.stderr,
        )
    return 0
