"""`dlo-drake reproduce`: run the paper's simulation studies and write their reports.

    dlo-drake reproduce --study STUDY[,STUDY...] [--out DIR] [--workers K] [--backend local|ray]
                        [--scenarios FILE] [--initial-shapes K] [--planners P,...]
                        [--count M] [--seed S]

STUDY is one of table6, n, lambda, concavity, isg-vs-linear, random-targets, shape-latency or
all (the first five: the paper's studies), or several of them separated by commas. Every study
runs on the scenarios of FILE (default diagrams/mass_spring.yaml) and so on the plant FILE
names, e.g. `--scenarios diagrams/multibody.yaml` for the MultibodyPlant cable.
`--initial-shapes K` runs a subset: table6 and isg-vs-linear take initial shapes 1..K of each
desired shape (default all five), and `--planners` the planners isg-vs-linear compares
(default isg,linear,none). A run that an earlier study of the same command made (the same
scenario after its override) is not run again: its summary is reused. random-targets draws M
reachable targets with seed S on the plant of the scenario file's first scenario
(dlo_drake.studies.random_targets); shape-latency runs U1, L1, S1 and M1 with the loop reading
late, noisy shapes (dlo_drake.studies.shape_latency). For each study, DIR gets STUDY.json (the
run summaries with the study's parameters), STUDY_meta.json (the sweep's timing and the
reachable limit of each desired shape), STUDY*.png figures and STUDY.md (the report beside the
paper's numbers); `all` or several studies also write DIR/README.md, an index, and
DIR/all_meta.json. `--report-only` rewrites the reports from those JSON files. Until
`reproduce` is wired into `dlo-drake`, the same command runs as
`python -m dlo_drake.studies.cli --study STUDY ...`.

Exit status: 0 when the studies ran (whatever their runs' outcomes), 2 for a user mistake (a
bad option, a missing scenario file, Ray not installed for --backend ray), 130 when
interrupted.
"""

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.planning.isg import METHODS
from dlo_drake.scenario import ScenarioError
from dlo_drake.studies.base import NUM_INITIAL_SHAPES
from dlo_drake.studies.pool import BACKENDS, Runner
from dlo_drake.studies.run_cache import RunCache
from dlo_drake.studies.studies import ALL_STUDIES, DEFAULT_SCENARIO_FILE, STUDY_NAMES


def _planner_list(text: str) -> tuple[str, ...]:
    """`--planners`: some of the planners (isg, linear, none) separated by commas."""
    names = tuple(dict.fromkeys(name.strip() for name in text.split(",")))
    if not names or any(name not in METHODS for name in names):
        raise argparse.ArgumentTypeError(
            f"expected some of {', '.join(METHODS)} separated by commas, got {text!r}"
        )
    return names


def _study_list(text: str) -> tuple[str, ...]:
    """`--study`: "all", one study or several separated by commas, as a tuple of names."""
    if text == "all":
        return ALL_STUDIES
    names = tuple(dict.fromkeys(name.strip() for name in text.split(",")))
    unknown = [name for name in names if name not in STUDY_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"expected all or some of {', '.join(STUDY_NAMES)} separated by commas, got {text!r}"
        )
    return names


def add_reproduce_parser(subparsers) -> argparse.ArgumentParser:
    """Add the `reproduce` command to an argparse subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "reproduce",
        help="run the paper's simulation studies and write their reports",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument(
        "--study",
        required=True,
        type=_study_list,
        metavar="{" + ",".join((*STUDY_NAMES, "all")) + "}",
        help="the study to run, or several separated by commas (all: the paper's studies); "
        "more than one also writes an index README.md",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/reproduce"), help="output directory")
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="parallel runs (default: the CPU count; 1 runs in this process)",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local process pool, or Ray (RAY_ADDRESS, else a local Ray instance)",
    )
    parser.add_argument(
        "--scenarios",
        type=Path,
        default=DEFAULT_SCENARIO_FILE,
        help="scenario file with U1..M5 and OC1..OC4 (default: diagrams/mass_spring.yaml)",
    )
    parser.add_argument(
        "--initial-shapes",
        type=int,
        default=NUM_INITIAL_SHAPES,
        metavar="K",
        help="table6 and isg-vs-linear: run initial shapes 1..K of each desired shape only, a "
        f"subset (default {NUM_INITIAL_SHAPES}: all)",
    )
    parser.add_argument(
        "--planners",
        type=_planner_list,
        default=METHODS,
        metavar="P[,P...]",
        help=f"isg-vs-linear: the planners compared, a subset of {','.join(METHODS)} "
        "(default: all three)",
    )
    parser.add_argument(
        "--no-limits",
        action="store_true",
        help="skip the optimality-gap search (the reachable limit of each desired shape)",
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite the reports and figures from DIR/STUDY.json and DIR/STUDY_meta.json "
        "without running anything",
    )
    parser.add_argument(
        "--count",
        type=int,
        default=100,
        help="random-targets: the number of targets (default 100)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="random-targets: the targets' seed (default 0)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    return parser


def reproduce_command(args) -> int:
    """Run `args.study` and write its reports; the exit status (see the module docstring)."""
    # Imported here so that the command line answers quickly (and errors early) without Drake.
    from dlo_drake.studies.base import initial_shapes_of, plant_of
    from dlo_drake.studies.studies import build_study, study_module

    try:
        names = _study_list(args.study) if isinstance(args.study, str) else tuple(args.study)
        if args.count < 1:
            raise UserError(f"--count must be an integer >= 1, got {args.count}")
        options = {
            "count": args.count,
            "seed": args.seed,
            "initial_shapes": args.initial_shapes,
            "planners": tuple(args.planners),
        }
        initial_shapes_of(options)  # raises UserError for a bad --initial-shapes
        if args.report_only:
            studies = []
            plant = None
        else:
            studies = [build_study(name, args.scenarios, **options) for name in names]
            plant = plant_of(args.scenarios)
        runner = Runner(args.workers, args.backend, progress=not args.quiet)
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ScenarioError(f"--out {out}: cannot create the directory: {error}") from None
    except (UserError, argparse.ArgumentTypeError) as error:  # ScenarioError, BackendError
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return 2

    from dlo_drake.studies import optimality, report

    index = len(names) > 1
    if args.report_only:
        return _report_only(names, out, index)

    scenarios = _shown_path(args.scenarios)
    study_text = "all" if names == ALL_STUDIES else ",".join(names)
    command = (
        f".venv/bin/dlo-drake reproduce --study {study_text} --out {args.out} "
        f"--workers {args.workers}"
        + (" --backend ray" if args.backend == "ray" else "")
        + (
            f" --scenarios {scenarios}"
            if Path(args.scenarios).resolve() != DEFAULT_SCENARIO_FILE
            else ""
        )
        + (
            f" --initial-shapes {args.initial_shapes}"
            if args.initial_shapes != NUM_INITIAL_SHAPES
            else ""
        )
        + (f" --planners {','.join(args.planners)}" if tuple(args.planners) != METHODS else "")
        + (" --no-limits" if args.no_limits else "")
        + (f" --count {args.count} --seed {args.seed}" if "random-targets" in names else "")
    )
    results = {}
    cache = RunCache()
    limits: dict[tuple, dict] = {}
    start_all = time.perf_counter()
    load_all = _load()
    with runner:
        for study in studies:
            load_before = _load()
            start = time.perf_counter()
            summaries, reused = cache.run(
                lambda specs, label=study.name: runner.run(specs, label=label), study.runs
            )
            wall_time = time.perf_counter() - start
            meta = {
                "command": command,
                "scenarios": scenarios,
                "plant": plant,
                "initial_shapes": args.initial_shapes,
                "planners": list(args.planners),
                "reused_runs": reused,
                "wall_time_s": wall_time,
                "backend": runner.description,
                "cpus": os.cpu_count(),
                "load_before": load_before,
                "load_after": _load(),
            }
            study_limits = []
            if not args.no_limits and study_module(study.name).PAPER:
                tasks = optimality.tasks_for(summaries)
                todo = [task for key, task in tasks.items() if key not in limits]
                solved = runner.map(
                    optimality.solve_task,
                    todo,
                    label=f"{study.name} limits",
                    on_error=optimality.task_error,
                    is_error=lambda result: result.get("limit_e_mean_m") is None,
                )
                limits.update({task.key: result for task, result in zip(todo, solved, strict=True)})
                study_limits = [limits[key] for key in tasks]
                optimality.attach_limits(summaries, limits)
            paths = report.write_study(study.name, summaries, limits, out, meta)
            side = {"sweep": meta, "limits": study_limits}
            report.write_json(side, out / f"{study.name}_meta.json")
            results[study.name] = summaries
            converged = sum(bool(s.get("converged")) for s in summaries)
            errors = sum(s.get("outcome") == "error" for s in summaries)
            print(
                f"{study.name}: {len(summaries)} runs ({reused} reused), {converged} converged, "
                f"{errors} errors, {wall_time:.1f} s -> {paths[-1]}"
            )
    if index:
        meta = {
            "command": command,
            "scenarios": scenarios,
            "plant": plant,
            "initial_shapes": args.initial_shapes,
            "planners": list(args.planners),
            "wall_time_s": time.perf_counter() - start_all,
            "backend": runner.description,
            "load_before": load_all,
        }
        (out / "all_meta.json").write_text(json.dumps(meta, indent=1) + "\n")
        print(f"all: -> {report.write_index(results, out, meta)}")
    return 0


def _report_only(names, out: Path, index: bool) -> int:
    """Rewrite the reports of `names` from the JSON files a previous run left in `out`."""
    from dlo_drake.studies import optimality, report

    results = {}
    for name in names:
        try:
            summaries = json.loads((out / f"{name}.json").read_text())
            side = json.loads((out / f"{name}_meta.json").read_text())
        except (OSError, ValueError) as error:
            print(f"dlo-drake: error: --report-only: {error}", file=sys.stderr)
            return 2
        limits = optimality.limits_by_key(side.get("limits", []))
        sweep = side.get("sweep", {})
        paths = report.write_study(name, summaries, limits, out, sweep)
        results[name] = summaries
        print(f"{name}: {len(summaries)} runs -> {paths[-1]}")
    if index:
        side = (
            json.loads((out / "all_meta.json").read_text())
            if (out / "all_meta.json").is_file()
            else {}
        )
        # What the index says of the runs (file, plant, subset) is each study's sweep's.
        for key in ("scenarios", "plant", "initial_shapes", "planners"):
            if key not in side and key in sweep:
                side[key] = sweep[key]
        print(f"all: -> {report.write_index(results, out, side)}")
    return 0


def _shown_path(path) -> str:
    """`path` as the reports show it: relative to the working directory when inside it."""
    path = Path(path).resolve()
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _load() -> str:
    """The 1-, 5- and 15-minute load averages, for the reports."""
    try:
        return " / ".join(f"{value:.2f}" for value in os.getloadavg())
    except OSError:
        return "unknown"


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """`python -m dlo_drake.studies.cli --study STUDY ...`: the reproduce command alone."""
    parser = argparse.ArgumentParser(prog="dlo-drake")
    add_reproduce_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["reproduce", *(sys.argv[1:] if argv is None else argv)])
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return reproduce_command(args)
    except KeyboardInterrupt:
        print("dlo-drake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
