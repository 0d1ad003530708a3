"""`dlo-drake run FILE [--scenario NAME] [--override YAML] [--out DIR] [--meshcat
[--meshcat-host HOST]] [--html] [--lcm-url URL]`: simulate one scenario's closed loop.

Prints one result line and writes, in DIR, the run's log run.mcap (for Foxglove),
summary.json, shapes.png, error.png and report.md (dlo_drake.run_outputs); with --html also
replay.html, a Meshcat recording that opens in any browser; with --meshcat the run is shown
live in Meshcat, served on localhost unless --meshcat-host says otherwise.
"""

import sys
from pathlib import Path

from dlo_drake.commands.arguments import lcm_scenario, make_dir
from dlo_drake.commands.status_line import StatusLine
from dlo_drake.exit_codes import outcome_exit_status
from dlo_drake.outcome import Outcome
from dlo_drake.scenario import ScenarioError, scenario_names

# Meshcat's default host: this machine only. "*" (Drake's default) serves every interface.
MESHCAT_HOST = "localhost"


def add_parser(commands) -> None:
    parser = commands.add_parser("run", help="simulate one scenario's closed loop")
    parser.add_argument(
        "file", help="scenario YAML file (e.g. diagrams/mass_spring.yaml) or a shipped file's name"
    )
    parser.add_argument("--scenario", help="scenario name in FILE (needed when it holds several)")
    parser.add_argument("--override", help="YAML/JSON mapping applied over the scenario")
    parser.add_argument("--out", type=Path, help="output directory (default runs/<scenario>)")
    parser.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    parser.add_argument(
        "--meshcat-host",
        default=MESHCAT_HOST,
        help="the address Meshcat listens on (default localhost; '*': every interface, so "
        "anyone on the network can open the view)",
    )
    parser.add_argument("--html", action="store_true", help="also write DIR/replay.html")
    parser.add_argument("--quiet", action="store_true", help="no status line on a terminal")
    parser.add_argument("--lcm-url", help="LCM URL of the arms (plant: !IiwaLcm scenarios)")
    parser.set_defaults(func=run)


def run(args) -> int:
    scenario = lcm_scenario(args)
    name = args.scenario or scenario_names(args.file)[0]
    out = make_dir(args.out or Path("runs") / name, "--out")

    # Imported here so that scenario errors answer without loading Drake systems.
    from dlo_drake.plants.arm_rig import StationError
    from dlo_drake.simulation import run as simulate

    status = StatusLine(name, enabled=not args.quiet and sys.stderr.isatty())
    meshcat = _meshcat(args.meshcat_host) if args.meshcat or args.html else None
    if meshcat is not None and args.html:
        meshcat.StartRecording(set_visualizations_while_recording=args.meshcat)
    try:
        result = simulate(scenario, name=name, progress=status.show, out_dir=out, meshcat=meshcat)
    except StationError as error:
        raise ScenarioError(f"{args.file}, scenario {name}: {error}") from None
    finally:
        status.clear()
    summary = result.summary
    if summary.outcome in (Outcome.FAULT, Outcome.SHAPE_SOURCE_FAILED):
        later = f" (figures: dlo-drake report {out}/run.mcap)" if summary.outcome == "fault" else ""
        print(f"dlo-drake: stopped: {summary.reason}{later}", file=sys.stderr)
        return outcome_exit_status(summary.outcome)
    if meshcat is not None and args.html:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        (out / "replay.html").write_text(meshcat.StaticHtml())
    print(
        f"{name}: {summary.outcome} "
        f"e_mean={summary.e_mean_m * 1e3:.2f} mm e_std={summary.e_std_m * 1e3:.2f} mm "
        f"(threshold {summary.threshold_m * 1e3:.1f} mm) iterations={summary.iterations} "
        f"K={summary.num_shapes} wall={summary.wall_time_s:.2f} s -> {out}"
    )
    if summary.interrupted:
        print("dlo-drake: interrupted; the summary and log hold the state reached", file=sys.stderr)
    return outcome_exit_status(summary.outcome)


def _meshcat(host: str):
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(host=host))
    print(f"dlo-drake: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    return meshcat
