"""`dlo-drake reproduce`: run the paper's simulation studies and write their reports.

    dlo-drake reproduce --study STUDY [--out DIR] [--workers K] [--backend local|ray]
                        [--count M] [--seed S]

STUDY is one of table6, n, lambda, concavity, isg-vs-linear, random-targets or all (the first
five: the paper's studies). random-targets draws M reachable targets with seed S on the plant
of the scenario file's first scenario (dlo_drake.studies.random_targets). For each study, DIR gets
STUDY.json (the run summaries with the study's parameters), STUDY_meta.json (the sweep's
timing and the reachable limit of each desired shape), STUDY*.png figures and STUDY.md (the
report beside the paper's numbers); `all` also writes DIR/README.md, an index, and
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

from dlo_drake.scenario import ScenarioError
from dlo_drake.studies.pool import BACKENDS, BackendError, Runner
from dlo_drake.studies.studies import ALL_STUDIES, DEFAULT_SCENARIO_FILE, STUDY_NAMES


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
        choices=(*STUDY_NAMES, "all"),
        help="the study to run (all: the paper's studies, plus an index README.md)",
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
    from dlo_drake.studies.studies import build_study, study_module

    try:
        names = ALL_STUDIES if args.study == "all" else (args.study,)
        if args.count < 1:
            raise ValueError(f"--count must be an integer >= 1, got {args.count}")
        if args.report_only:
            studies = []
        else:
            options = {"count": args.count, "seed": args.seed}
            studies = [build_study(name, args.scenarios, **options) for name in names]
        runner = Runner(args.workers, args.backend, progress=not args.quiet)
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ScenarioError(f"--out {out}: cannot create the directory: {error}") from None
    except (ScenarioError, BackendError, ValueError) as error:
        print(f"dlo-drake: error: {error}", file=sys.stderr)
        return 2

    from dlo_drake.studies import optimality, report

    if args.report_only:
        return _report_only(names, out, args.study == "all")

    command = (
        f".venv/bin/dlo-drake reproduce --study {args.study} --out {args.out} "
        f"--workers {args.workers}"
        + (" --backend ray" if args.backend == "ray" else "")
        + (f" --count {args.count} --seed {args.seed}" if args.study == "random-targets" else "")
    )
    results = {}
    limits: dict[tuple, dict] = {}
    start_all = time.perf_counter()
    load_all = _load()
    with runner:
        for study in studies:
            load_before = _load()
            start = time.perf_counter()
            summaries = runner.run(study.runs, label=study.name)
            wall_time = time.perf_counter() - start
            meta = {
                "command": command,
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
                f"{study.name}: {len(summaries)} runs, {converged} converged, {errors} errors, "
                f"{wall_time:.1f} s -> {paths[-1]}"
            )
    if args.study == "all":
        meta = {
            "command": command,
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
        paths = report.write_study(name, summaries, limits, out, side.get("sweep", {}))
        results[name] = summaries
        print(f"{name}: {len(summaries)} runs -> {paths[-1]}")
    if index:
        side = (
            json.loads((out / "all_meta.json").read_text())
            if (out / "all_meta.json").is_file()
            else {}
        )
        print(f"all: -> {report.write_index(results, out, side)}")
    return 0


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
