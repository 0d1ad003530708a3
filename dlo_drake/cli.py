"""The `dlo-drake` command line.

    dlo-drake run FILE [--scenario NAME] [--override YAML] [--out DIR] [--meshcat] [--html]
                       [--lcm-url URL]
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
    dlo-drake list FILE

`run` simulates one scenario's closed loop, prints one result line and writes, in DIR,
run.mcap (the log, for Foxglove), summary.json, shapes.png, error.png and report.md; with
--html also replay.html (a Meshcat recording that opens in any browser), with --meshcat it
shows the run live in Meshcat. `table` runs several scenarios (all by default) and prints a
markdown table. `report` and `replay` work from a run's log.

`fake-station` stands in for the two robots over LCM until stopped (see README, Deployment).
`camera-shapes` is the camera process of a real-arm deployment: frames from a camera (or a
video, a folder, LCM images) through the VFP, published as the scenario's shape channel; a
failed frame publishes nothing, so the controller's shape watchdog holds the arms.
`lcm-relay` forwards LCM between the arms' bus and the controller's, injecting link faults
(dlo_drake/hardware/link_faults.py), until stopped.

Exit status: 0 when the runs completed (converged or not), 2 for a user mistake (the message
names the file and field), 3 when a robot or the shape source went silent (the arms hold), 130
when interrupted (the summary and log are still written).
"""

import argparse
import dataclasses
import json
import signal
import sys
from pathlib import Path

from dlo_drake import stop
from dlo_drake.commands import calibrate_table, vfp_setup
from dlo_drake.scenario import ScenarioError, load_scenario, scenario_names
from dlo_drake.studies.cli import add_reproduce_parser, reproduce_command


class _UsageError(Exception):
    """A command-line mistake that is not about a scenario (a missing or unreadable log)."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dlo-drake", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate one scenario's closed loop")
    run.add_argument("file", type=Path, help="scenario YAML file, e.g. diagrams/mass_spring.yaml")
    run.add_argument("--scenario", help="scenario name in FILE (needed when it holds several)")
    run.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    run.add_argument("--out", type=Path, help="output directory (default runs/<scenario>)")
    run.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    run.add_argument("--html", action="store_true", help="also write DIR/replay.html")
    run.add_argument("--quiet", action="store_true", help="no status line on a terminal")
    run.add_argument("--lcm-url", help="LCM URL of the arms (plant: !IiwaLcm scenarios)")
    station = commands.add_parser("fake-station", help="stand in for the two arms over LCM")
    station.add_argument("file", type=Path, help="scenario YAML file with plant: !IiwaLcm")
    station.add_argument("--scenario", help="scenario name in FILE (its initial shape is used)")
    station.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    station.add_argument("--lcm-url", help="LCM URL (default: the scenario's)")
    station.add_argument("--realtime-rate", type=float, help="pace, x real time (0: free)")
    station.add_argument(
        "--duration",
        type=float,
        default=float("inf"),
        help="stop after this many simulated seconds (default: when stopped)",
    )
    station.add_argument(
        "--camera",
        action="store_true",
        help="also render the station's front camera and publish its frames (JPEG "
        "lcmt_image_array); the true DLO points are then not published (camera-shapes does)",
    )
    station.add_argument("--camera-channel", help="the frames' LCM channel (default DLO_CAMERA)")
    station.add_argument(
        "--camera-rate",
        type=float,
        help="frames per second, Hz (default 5: a render takes 60-130 ms)",
    )
    station.add_argument(
        "--camera-pixel-samples",
        type=int,
        help="rendered samples per pixel along each axis, averaged (default 1: a render of the "
        "arms takes about 50 ms at 1, 100 ms at 2, 210 ms at 3)",
    )
    station.add_argument(
        "--camera-calibration",
        type=Path,
        help="write the camera's plane calibration here (YAML, for camera-shapes --calibration)",
    )
    station.add_argument(
        "--truth-channel", help="with --camera, publish the true DLO points on this channel"
    )
    relay = commands.add_parser("lcm-relay", help="relay LCM to the controller with faults")
    relay.add_argument("--station-url", required=True, help="LCM URL of the arms")
    relay.add_argument("--controller-url", required=True, help="LCM URL of the controller")
    relay.add_argument(
        "--fault",
        action="append",
        default=[],
        help="a YAML mapping, e.g. '{kind: drop, fraction: 0.2}' (repeat; applied in order)",
    )
    relay.add_argument("--seed", type=int, default=0, help="random seed of the faults")
    relay.add_argument("--start-on", help="fault times count from the first message on this")
    relay.add_argument(
        "--forward-channel",
        nargs="+",
        default=["IIWA_STATUS_LEFT", "IIWA_STATUS_RIGHT", "DLO_POINTS"],
        help="channels forwarded with the faults from the arms to the controller",
    )
    relay.add_argument(
        "--back-channel",
        nargs="+",
        default=["IIWA_COMMAND_LEFT", "IIWA_COMMAND_RIGHT"],
        help="channels forwarded unchanged from the controller to the arms",
    )
    relay.add_argument(
        "--duration", type=float, default=float("inf"), help="stop after this many seconds"
    )
    relay.add_argument("--stats", type=Path, help="write the relay's counts here (JSON)")
    table = commands.add_parser("table", help="run several scenarios and tabulate them")
    table.add_argument("file", type=Path, help="scenario YAML file")
    table.add_argument("--scenario", nargs="+", help="scenario names (default: all)")
    table.add_argument("--override", help="YAML/JSON mapping applied over every scenario")
    table.add_argument("--out", type=Path, help="also write summaries.json and table.md here")
    report = commands.add_parser("report", help="figures and a table from a run's log")
    report.add_argument("log", type=Path, help="a run.mcap")
    report.add_argument("--out", type=Path, help="output directory (default: the log's)")
    replay = commands.add_parser("replay", help="a self-contained HTML replay of a run's log")
    replay.add_argument("log", type=Path, help="a run.mcap")
    replay.add_argument("--html", type=Path, required=True, help="the HTML file to write")
    vfp = commands.add_parser("vfp", help="virtual feature points of a top-view image")
    vfp.add_argument(
        "image", type=Path, nargs="?", help="a top-view image (the marked tool, the DLO)"
    )
    vfp.add_argument(
        "--source",
        help="instead of IMAGE, one frame from a frame source: video:0, video:FILE, "
        "folder:DIR, lcm:CHANNEL, realsense[:SERIAL]",
    )
    vfp.add_argument("--lcm-url", help="the LCM URL of an lcm: source (default: Drake's)")
    vfp.add_argument(
        "--timeout", type=float, default=5.0, help="s to wait for a live source's frame"
    )
    vfp.add_argument("--num-points", type=int, required=True, help="N, the number of points")
    spacing = vfp.add_mutually_exclusive_group()
    spacing.add_argument("--spacing-px", type=float, help="the points' spacing in pixels")
    spacing.add_argument("--calibration", type=Path, help="a plane calibration YAML")
    vfp.add_argument("--json", type=Path, help="write the points as JSON here")
    vfp.add_argument("--debug-image", type=Path, help="write the annotated image here")
    vfp.add_argument("--config", type=Path, help="a VFP.yaml of VfpConfig fields")
    vfp.add_argument("--mask", type=Path, help="a binary cable mask in place of the segmentation")
    shapes = commands.add_parser("camera-shapes", help="publish the VFP's shapes of a camera")
    shapes.add_argument("file", type=Path, help="scenario YAML file with plant: !IiwaLcm")
    shapes.add_argument("--scenario", help="scenario name in FILE (its DLO and LCM settings)")
    shapes.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    shapes.add_argument(
        "--source", required=True, help="video:0, video:FILE, folder:DIR, lcm:CHANNEL, realsense"
    )
    shapes.add_argument(
        "--calibration", type=Path, required=True, help="the camera's plane calibration YAML"
    )
    shapes.add_argument(
        "--clamp-offset",
        type=float,
        default=0.0,
        help="m from the cable's visible start to c_1 (negative: c_1 hidden in the tool)",
    )
    shapes.add_argument("--rate", type=float, default=10.0, help="shapes per second (Hz)")
    shapes.add_argument(
        "--max-age",
        type=float,
        default=0.5,
        help="s: an older frame gives no shape (the controller's shape_timeout is 0.5 s)",
    )
    shapes.add_argument("--lcm-url", help="LCM URL (default: the scenario's)")
    shapes.add_argument("--config", type=Path, help="a VFP.yaml of VfpConfig fields")
    shapes.add_argument(
        "--duration", type=float, default=float("inf"), help="stop after this many seconds"
    )
    listing = commands.add_parser("list", help="list the scenarios in a file")
    listing.add_argument("file", type=Path)
    add_reproduce_parser(commands)
    for module in (vfp_setup, calibrate_table):
        module.add_parser(commands)
    return parser


def _interrupt(signum, frame):
    """SIGINT / SIGTERM: ask a running simulation to stop at its next step (dlo_drake.stop);
    otherwise, or on a second signal, interrupt."""
    if not stop.request():
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # A stop request ends a run like Ctrl-C.
    signal.signal(signal.SIGINT, _interrupt)  # Also when the process started with it ignored.
    commands = {
        "list": _list,
        "table": _table,
        "run": _run,
        "report": _report,
        "replay": _replay,
        "fake-station": _fake_station,
        "lcm-relay": _lcm_relay,
        "vfp": _vfp,
        "camera-shapes": _camera_shapes,
        "reproduce": reproduce_command,
        "vfp-setup": vfp_setup.run,
        "calibrate-table": calibrate_table.run,
    }
    try:
        return commands[args.command](args)
    except (ScenarioError, _UsageError) as error:
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dlo-drake: interrupted", file=sys.stderr)
        return 130


def _vfp(args) -> int:
    from dlo_drake.perception.vfp import load_vfp_config, vfp_command

    if args.num_points < 2:
        raise _UsageError(f"--num-points must be at least 2, got {args.num_points}")
    if (args.image is None) == (args.source is None):
        raise _UsageError("vfp needs an IMAGE or --source URI (one of them)")
    if not args.timeout > 0:
        raise _UsageError(f"--timeout must be a number of seconds > 0, got {args.timeout}")
    try:
        config = None if args.config is None else load_vfp_config(args.config)
        image = None
        if args.source is not None:
            from dlo_drake.perception.frame_sources import open_frame_source, read_frame

            # One frame, read at once: a playback source's first, a live one's newest.
            with open_frame_source(
                args.source, period=1.0, max_age=1.0, lcm_url=args.lcm_url
            ) as source:
                image = read_frame(source, args.timeout)
        result = vfp_command(
            args.image or args.source,
            args.num_points,
            spacing_px=args.spacing_px,
            calibration_path=args.calibration,
            json_out=args.json,
            debug_out=args.debug_image,
            config=config,
            image=image,
            mask_path=args.mask,
        )
    except ValueError as error:  # VfpInputError, CalibrationError, every VfpError and
        # FrameSourceError
        raise _UsageError(str(error)) from None
    print(json.dumps({key: result[key] for key in ("points_px", "spacing_px")}))
    return 0


def _camera_shapes(args) -> int:
    from pydrake.lcm import DrakeLcm

    from dlo_drake.perception.calibration import PlaneCalibration
    from dlo_drake.perception.frame_sources import open_frame_source
    from dlo_drake.perception.shape_publisher import (
        build_camera_shape_process,
        run_camera_shape_process,
    )
    from dlo_drake.perception.vfp_config import load_vfp_config
    from dlo_drake.scenario import IiwaLcm

    scenario = _lcm_scenario(args)
    if not isinstance(scenario.plant, IiwaLcm):
        raise _UsageError(f"{args.file}: camera-shapes needs a scenario with plant: !IiwaLcm")
    if not args.rate > 0:
        raise _UsageError(f"--rate must be a number of shapes per second > 0, got {args.rate}")
    if not args.max_age > 0:
        raise _UsageError(f"--max-age must be a number of seconds > 0, got {args.max_age}")
    period = 1.0 / args.rate
    try:
        config = None if args.config is None else load_vfp_config(args.config)
        calibration = PlaneCalibration.load(args.calibration)
        source = open_frame_source(
            args.source, period=period, max_age=args.max_age, lcm_url=scenario.plant.lcm_url
        )
        process = build_camera_shape_process(
            source,
            calibration,
            scenario.dlo_params(),
            lcm=DrakeLcm(scenario.plant.lcm_url),
            channel=scenario.plant.shape_channel,
            period=period,
            clamp_offset=args.clamp_offset,
            config=config,
        )
    except ValueError as error:  # VfpConfigError, CalibrationError, FrameSourceError
        raise _UsageError(str(error)) from None
    channel, url = scenario.plant.shape_channel, scenario.plant.lcm_url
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


def _list(args) -> int:
    print("\n".join(scenario_names(args.file)))
    return 0


def _make_dir(path: Path, option: str) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise _UsageError(f"{option} {path}: cannot create the directory: {error}") from None
    return path


def _lcm_scenario(args):
    """The scenario of an LCM command, with --lcm-url applied."""
    from dlo_drake.scenario import IiwaLcm

    scenario = load_scenario(args.file, args.scenario, args.override)
    if args.lcm_url is not None:
        if not isinstance(scenario.plant, IiwaLcm):
            raise _UsageError("--lcm-url needs a scenario with plant: !IiwaLcm {...}")
        scenario.plant.lcm_url = args.lcm_url
    return scenario


def _fake_station(args) -> int:
    import time

    from dlo_drake.hardware.fake_station import FakeStation
    from dlo_drake.hardware.station_camera import CameraFeed
    from dlo_drake.perception.calibration import CalibrationError
    from dlo_drake.plants.arm_rig import StationError
    from dlo_drake.plants.iiwa_station import FRONT_CAMERA
    from dlo_drake.scenario import IiwaLcm
    from dlo_drake.task import task_shapes

    scenario = _lcm_scenario(args)
    if not isinstance(scenario.plant, IiwaLcm):
        raise _UsageError(f"{args.file}: fake-station needs a scenario with plant: !IiwaLcm")
    if args.realtime_rate is not None:
        scenario.plant.realtime_rate = args.realtime_rate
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
            raise _UsageError(f"fake-station --camera: {error}") from None
        if args.camera_calibration is not None:
            try:
                camera.calibration(scenario.plant.clamp_height).save(args.camera_calibration)
            except CalibrationError as error:
                raise _UsageError(f"--camera-calibration: {error}") from None
    else:
        given = [option for option, value in camera_options.items() if value is not None]
        if given:
            raise _UsageError(f"{given[0]} needs --camera")
    initial, _ = task_shapes(scenario)
    try:
        station = FakeStation(
            scenario.plant, scenario.dlo_params(), initial, camera, args.truth_channel
        )
    except StationError as error:
        raise ScenarioError(f"{args.file}: {error}") from None
    except ValueError as error:  # The truth channel is the shape channel.
        raise _UsageError(f"--truth-channel: {error}") from None
    with station:
        url = scenario.plant.lcm_url
        print(f"dlo-drake: fake station on {url}; stop with Ctrl-C", file=sys.stderr)
        if camera is not None:
            truth = args.truth_channel or "no channel"
            print(
                f"dlo-drake: camera frames on {camera.channel} at {camera.rate:g} Hz; the true "
                f"points on {truth}, none on {scenario.plant.shape_channel}",
                file=sys.stderr,
            )
        started = time.monotonic()
        reached = station.run(args.duration)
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


def _lcm_relay(args) -> int:
    from dlo_drake.hardware.link_faults import LinkFaultError, relay_command

    try:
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
    except LinkFaultError as error:
        raise _UsageError(str(error)) from None
    return 0


def _run(args) -> int:
    scenario = _lcm_scenario(args)
    name = args.scenario or scenario_names(args.file)[0]
    out = _make_dir(args.out or Path("runs") / name, "--out")

    # Imported here so that `list` and scenario errors answer without loading Drake systems.
    from dlo_drake.io.report import write_camera_overlay, write_report
    from dlo_drake.plants.iiwa_station import StationError
    from dlo_drake.simulation import run

    status = _StatusLine(name, enabled=not args.quiet and sys.stderr.isatty())
    meshcat = _meshcat() if args.meshcat or args.html else None
    if meshcat is not None and args.html:
        meshcat.StartRecording(set_visualizations_while_recording=args.meshcat)
    try:
        result = run(
            scenario, name=name, progress=status.show, log_path=out / "run.mcap", meshcat=meshcat
        )
    except StationError as error:
        raise ScenarioError(f"{args.file}, scenario {name}: {error}") from None
    finally:
        status.clear()
    summary = result.summary
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if summary["outcome"] == "fault":  # Stop now; the figures can be made from the log later.
        print(
            f"dlo-drake: stopped: {summary['reason']} (figures: dlo-drake report {out}/run.mcap)",
            file=sys.stderr,
        )
        return 3
    if summary["outcome"] == "shape_source_failed":  # Nothing ran: no figures to make.
        print(f"dlo-drake: stopped: {summary['reason']}", file=sys.stderr)
        return 3
    write_report(result.record, out)
    write_camera_overlay(out / "run.mcap", out / "camera.png")
    if meshcat is not None and args.html:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        (out / "replay.html").write_text(meshcat.StaticHtml())
    print(
        f"{name}: {summary['outcome']} "
        f"e_mean={summary['e_mean_m'] * 1e3:.2f} mm e_std={summary['e_std_m'] * 1e3:.2f} mm "
        f"(threshold {summary['threshold_m'] * 1e3:.1f} mm) iterations={summary['iterations']} "
        f"K={summary['num_shapes']} wall={summary['wall_time_s']:.2f} s -> {out}"
    )
    if summary["interrupted"]:
        print("dlo-drake: interrupted; the summary and log hold the state reached", file=sys.stderr)
        return 130
    return 0


def _meshcat():
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    print(f"dlo-drake: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    return meshcat


def _read_log(path: Path):
    from dlo_drake.io.mcap_log import read_run

    if not path.is_file():
        raise _UsageError(f"{path}: no such log file")
    try:
        record = read_run(path)
    except Exception as error:  # The reader's errors are many (bad magic, CRC, schema).
        raise _UsageError(f"{path}: not a readable dlo-drake MCAP log: {error}") from None
    if len(record.times) == 0:
        raise _UsageError(f"{path}: the log holds no samples")
    return record


def _report(args) -> int:
    from dlo_drake.io.report import write_camera_overlay, write_report

    record = _read_log(args.log)
    out = _make_dir(args.out or args.log.parent, "--out")
    for path in write_report(record, out):
        print(path)
    if write_camera_overlay(args.log, out / "camera.png"):
        print(out / "camera.png")
    return 0


def _replay(args) -> int:
    from dlo_drake.viz import replay_html

    record = _read_log(args.log)
    _make_dir(args.html.parent, "--html")
    print(replay_html(record, args.html))
    return 0


def _table(args) -> int:
    from dlo_drake.sweep import markdown_table, sweep

    def progress(name: str, summary: dict) -> None:
        print(
            f"  {name}: {summary['outcome']} e_mean={summary['e_mean_m'] * 1e3:.2f} mm",
            file=sys.stderr,
        )

    summaries = sweep(args.file, args.override, args.scenario, progress)
    table = markdown_table(summaries)
    print(table)
    if args.out:
        _make_dir(args.out, "--out")
        (args.out / "summaries.json").write_text(json.dumps(summaries, indent=2) + "\n")
        (args.out / "table.md").write_text(table + "\n")
    return 0


class _StatusLine:
    """A one-line live status on a terminal: iteration, kappa / K, e_mean."""

    def __init__(self, name: str, enabled: bool):
        self._name = name
        self._enabled = enabled
        self._shown = False

    def show(self, status: dict) -> None:
        if not self._enabled:
            return
        line = (
            f"{self._name}: iteration {status['iteration']}/{status['budget']}  "
            f"kappa {status['kappa']}/{status['K']}  e_mean {status['e_mean_m'] * 1e3:.2f} mm"
        )
        sys.stderr.write(f"\r\x1b[K{line}")
        sys.stderr.flush()
        self._shown = True

    def clear(self) -> None:
        if self._shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


if __name__ == "__main__":
    sys.exit(main())
