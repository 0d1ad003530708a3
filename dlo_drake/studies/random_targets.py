"""Random reachable targets: of the shapes the cable can take, what fraction does the
loop reach, and how close?

`--count M --seed S` draws M tasks on the plant itself (`dlo_drake.studies.target_generator`):
an initial and a desired shape, both equilibria of the plant reached from one another by random
gripper motions, so every desired shape is exactly reachable. Each task runs with the planners
isg, linear and none, under the paper's controller (`broyden_rate: 0`) and ours (the default),
with each stop rule (`controller.stop`: threshold, the paper's, and settle): 12 runs per task.

The plant is the scenario file's first scenario's (`--scenarios`, default
`diagrams/mass_spring.yaml`), with its DLO, controller and ISG settings; only the task, the
planner, the Broyden rate and the stop rule are overridden. The generator walks the plant:
`EQUILIBRIA` maps a plant type to a function (DloParams, the scenario's plant configuration) ->
its equilibria (`target_generator.Equilibria`, a quasi-static plant settled at given gripper
poses from a warm start) or a `target_generator.Walker`. The mass-spring plant is quasi-static;
the MultibodyPlant cable (`--scenarios diagrams/multibody.yaml`) rests where friction lets it,
so its walker (`dlo_drake.studies.cable_targets`) simulates each motion on the plant's physics
and a target is where the cable came to rest after that motion from that start.
"""

import dataclasses
import statistics
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.metrics import mean_error
from dlo_drake.planning.isg import METHODS
from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.shapes import validate_points
from dlo_drake.studies.base import CONTROLLERS, RunMaker
from dlo_drake.studies.cable_targets import CHORD_TOLERANCE, cable_walker
from dlo_drake.studies.cable_targets import SETTLER as CABLE_SETTLER
from dlo_drake.studies.failure_modes import failure_mode_lines
from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.reporting import (
    CONTROLLER_LABELS,
    has_result,
    markdown_table,
    matching,
    mm,
    save_figure,
    write_json,
)
from dlo_drake.studies.target_generator import (
    FLAT_AREA,
    LARGE_DEFORMATION,
    LARGE_ROTATION_DEG,
    START_FAMILIES,
    Equilibria,
    TargetDistribution,
    mass_spring_equilibria,
    random_task,
)

NAME = "random-targets"
TITLE = "Random reachable targets: success rate and final error"
IN_ALL = False
PAPER = False
STOPS = ("threshold", "settle")
SUCCESS_M = 0.005  # The second success level, e_mean < 5 mm.
# The benchmark, on the mass-spring plant with the settle rule.
TARGET_SUCCESS = 0.95  # at least this share of runs converged (e_mean < 0.01 L)...
TARGET_MEDIAN_M = 0.002  # ...and a median final e_mean at most this, m.


def _mass_spring(params, plant_config) -> Equilibria:
    return mass_spring_equilibria(params)


# Plant type (the scenario's `plant` tag) -> its equilibria or walker for (DloParams, the
# plant's configuration). IiwaSim's DLO is the mass-spring model following the measured clamp
# poses.
EQUILIBRIA = {"MassSpring": _mass_spring, "IiwaSim": _mass_spring, "MultibodyCable": cable_walker}
DISTRIBUTION = TargetDistribution()
# Left out of random-targets.json: the override repeats the generated shapes at full precision
# (the command regenerates them from the seed).
DROPPED_FIELDS = ("override",)
_FAILURES_DRAWN = 12


def make_runs(maker: RunMaker, count: int = 100, seed: int = 0, **options) -> list[RunSpec]:
    """`count` tasks of seed `seed` on the first scenario's plant, each with every stop rule,
    controller and planner.

    Raises:
        ScenarioError: the plant has no target generator, or simulates another DLO than the
            controller's (`plant_dlo`).
    """
    base = maker.names[0]
    scenario = load_scenario(maker.path, base)
    plant = type(scenario.plant).__name__
    if plant not in EQUILIBRIA:
        raise ScenarioError(
            f"{maker.path}: {base}: random-targets has no target generator for plant "
            f"!{plant} (it has {', '.join(EQUILIBRIA)}); add one to "
            "dlo_drake.studies.random_targets.EQUILIBRIA"
        )
    params = scenario.dlo_params()
    if scenario.plant_dlo_params() != params:
        raise ScenarioError(
            f"{maker.path}: {base}: random-targets needs the plant to hold the controller's DLO "
            "(no plant_dlo), so that its targets are the plant's equilibria"
        )
    equilibria = EQUILIBRIA[plant](params, scenario.plant)
    specs = []
    for index in range(count):
        task = random_task(index, seed, equilibria, params.length, params.num_points, DISTRIBUTION)
        label = f"T{index:03d}"
        # The scenario loader rescales a point list's segments to exactly l_s; the plant's
        # equilibria are stretched a little, so the loop's desired shape is this far (e_mean)
        # from the generated equilibrium.
        loaded = validate_points(task.desired, params.num_points, params.segment_length)
        floor = mean_error(loaded, task.desired)
        shapes = {
            "task": {
                "initial": {"points": task.initial.tolist()},
                "desired": {"points": task.desired.tolist()},
            }
        }
        for stop in STOPS:
            for controller, rate in CONTROLLERS.items():
                control = {"stop": stop} | ({} if rate is None else {"broyden_rate": rate})
                for method in METHODS:
                    specs.append(
                        maker.spec(
                            base,
                            shapes | {"isg": {"method": method}, "controller": control},
                            f"{stop}/{controller}/{method}/{label}",
                            label=label,
                            desired_shape="random",
                            plant=plant,
                            base_scenario=base,
                            controller=controller,
                            planner=method,
                            stop=stop,
                            target=index,
                            seed=seed,
                            generator_attempts=task.attempts,
                            reachability_floor_m=floor,
                            **task.stats(params.length),
                        )
                    )
    return specs


# ------------------------------------------------------------------------------------------
# Statistics.


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def group_stats(runs: list[dict]) -> dict:
    """Success rates (e_mean < 0.01 L and < 5 mm), final e_mean median and p90 (m), iterations
    median and p90, and the outcomes of a group of runs; a run that failed with an error counts
    as a failure."""
    finished = [s for s in runs if has_result(s)]
    errors = [s["e_mean_m"] for s in finished]
    iterations = [s["iterations"] for s in finished]
    outcomes: dict[str, int] = {}
    for s in runs:
        outcomes[s["outcome"]] = outcomes.get(s["outcome"], 0) + 1
    total = len(runs)
    return {
        "runs": total,
        "success_threshold": sum(bool(s.get("converged")) for s in runs) / total if total else None,
        "success_5mm": sum(e < SUCCESS_M for e in errors) / total if total else None,
        "median_e_mean_m": _percentile(errors, 50),
        "p90_e_mean_m": _percentile(errors, 90),
        "median_iterations": _percentile(iterations, 50),
        "p90_iterations": _percentile(iterations, 90),
        "outcomes": dict(sorted(outcomes.items())),
    }


def benchmark(summaries: list[dict]) -> list[dict]:
    """Per controller and planner, the settle rule's success at 0.01 L and median final e_mean
    against the issue's targets (at least 95 %, at most 2 mm)."""
    rows = []
    for controller in CONTROLLERS:
        for method in METHODS:
            runs = matching(summaries, stop="settle", controller=controller, planner=method)
            if not runs:
                continue
            stats = group_stats(runs)
            median = stats["median_e_mean_m"]
            rows.append(
                {
                    "controller": controller,
                    "planner": method,
                    **stats,
                    "met": stats["success_threshold"] >= TARGET_SUCCESS
                    and median is not None
                    and median <= TARGET_MEDIAN_M,
                }
            )
    return rows


def _targets(summaries: list[dict]) -> list[dict]:
    """One summary per task (the task's descriptors are the same in each of its runs)."""
    seen = {}
    for s in summaries:
        seen.setdefault(s["target"], s)
    return [seen[k] for k in sorted(seen)]


# ------------------------------------------------------------------------------------------
# Report.


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.0f} %"


def _results_table(summaries: list[dict]) -> str:
    rows = []
    for stop in STOPS:
        for controller in CONTROLLERS:
            for method in METHODS:
                runs = matching(summaries, stop=stop, controller=controller, planner=method)
                if not runs:
                    continue
                stats = group_stats(runs)
                rows.append(
                    [
                        stop,
                        CONTROLLER_LABELS[controller],
                        method,
                        stats["runs"],
                        _percent(stats["success_threshold"]),
                        _percent(stats["success_5mm"]),
                        mm(stats["median_e_mean_m"]),
                        mm(stats["p90_e_mean_m"]),
                        "-"
                        if stats["median_iterations"] is None
                        else f"{stats['median_iterations']:.0f}",
                        "-"
                        if stats["p90_iterations"] is None
                        else f"{stats['p90_iterations']:.0f}",
                        ", ".join(f"{k} {v}" for k, v in stats["outcomes"].items()),
                    ]
                )
    return markdown_table(
        [
            "stop",
            "controller",
            "planner",
            "runs",
            "success < 0.01 L",
            "success < 5 mm",
            "median e_mean (mm)",
            "p90 e_mean (mm)",
            "median iterations",
            "p90 iterations",
            "outcomes",
        ],
        rows,
    )


def _distribution_lines(summaries: list[dict]) -> list[str]:
    targets = _targets(summaries)
    count = len(targets)
    finished = next(s for s in summaries if has_result(s))
    length = finished["dlo_length_m"]

    def spread(values, unit_mm=True):
        values = list(values)
        fmt = (lambda v: mm(v, 0)) if unit_mm else (lambda v: f"{v:.0f}")
        return (
            f"median {fmt(_percentile(values, 50))}, p90 {fmt(_percentile(values, 90))}, "
            f"max {fmt(max(values))}"
        )

    share = lambda key: _percent(sum(bool(t[key]) for t in targets) / count)  # noqa: E731
    d = DISTRIBUTION
    floors = [t["reachability_floor_m"] for t in targets]
    return [
        "## The targets",
        "",
        f"{count} tasks, seed {targets[0]['seed']}, on plant `{targets[0]['plant']}` (scenario "
        f"`{targets[0]['base_scenario']}`'s DLO: L = {length} m, N = {finished['num_points']}). "
        "Generator (`dlo_drake/studies/target_generator.py`): a start shape drawn from "
        f"{', '.join(START_FAMILIES)} (mirrored with probability 1/2, rotated uniformly in "
        f"+-{d.start_rotation_deg:.0f} deg) settled on the plant; then two random gripper "
        "motions, start -> initial shape -> desired shape. Per motion and gripper the clamp "
        f"moves by dx, dy ~ N(0, ({mm(d.displacement_sd, 0)} mm)^2) and the heading turns by a "
        f"uniform angle in +-{d.rotation_max_deg:.0f} deg, " + _motion_text(targets[0]["plant"]),
        "",
        "Measured on these tasks (initial -> desired shape):",
        "",
        "- gripper displacement per gripper: "
        + spread(v for t in targets for v in t["gripper_displacement_m"])
        + " mm;",
        "- gripper rotation per gripper: "
        + spread((v for t in targets for v in t["gripper_rotation_deg"]), unit_mm=False)
        + f" deg; tasks with a rotation of at least {LARGE_ROTATION_DEG:.0f} deg: "
        + share("large_rotation")
        + ";",
        f"- concavity changes (the signed area between shape and chord changes sign, each above "
        f"{FLAT_AREA} L^2): " + share("opposite_concavity") + ";",
        "- initial e_mean to the desired shape: "
        + spread(t["initial_e_mean_m"] for t in targets)
        + " mm;",
        "- change of shape (mean point distance after the best rigid alignment): "
        + spread(t["deformation_m"] for t in targets)
        + f" mm; large deformations (above {LARGE_DEFORMATION} L): "
        + share("large_deformation")
        + ";",
        "- hard subset (opposite concavity or a large rotation): " + share("hard") + ".",
        "",
        _reachability_text(targets[0]["plant"])
        + "so the desired shape the loop is given lies a little off the generated one: e_mean "
        f"between the two median {_percentile(floors, 50) * 1e6:.0f} um, max "
        f"{max(floors) * 1e6:.0f} um. The best reachable e_mean is at most that (other "
        "gripper poses can come closer still).",
        "",
    ]


def _motion_text(plant: str) -> str:
    """How the generator carries out a motion on `plant`, and what it rejects."""
    d = DISTRIBUTION
    limits = (
        f"the grippers come closer than {d.min_gripper_distance} L or farther than "
        f"{d.max_gripper_distance} L"
    )
    if plant != "MultibodyCable":
        return (
            f"carried out in steps of at most {mm(d.linear_step, 0)} mm and {d.angular_step} "
            "rad with the plant's equilibrium followed from step to step; a motion is drawn "
            f"again when an equilibrium fails, {limits} or a segment's length is off l_s by "
            f"more than {100 * d.max_strain:.1f} %, or the shape intersects itself."
        )
    c = CABLE_SETTLER
    return (
        "simulated on the plant's own physics (`dlo_drake/studies/cable_targets.py`): the "
        f"tools' reference ramps to the drawn poses at a held velocity (at most "
        f"{mm(c['speed'], 0)} mm/s per clamp and {c['angular_speed']} rad/s per heading), "
        f"stepped and checked every {c['period']} s, then the tools are held still until no "
        f"feature point moved more than {c['tolerance'] * 1e6:.0f} um in {c['period']} s (at "
        f"most {c['max_settle_time']:.0f} s). Friction makes the cable's rest shape "
        "path-dependent, so each shape is where the cable came to rest after that motion "
        "from that start (the start shape is laid flat and settled by the same rule). A "
        f"motion is drawn again when the plant fails or does not settle in time, {limits} or "
        f"a segment is stretched by more than {100 * d.max_strain:.1f} % after any step, or "
        "the resting shape intersects itself or has a segment shorter than l_s by more than "
        f"{100 * CHORD_TOLERANCE:.0f} % (the scenario loader's tolerance; a segment is a chord "
        "of rigid links, shorter where they bend)."
    )


def _reachability_text(plant: str) -> str:
    """Why the generated desired shape is reachable on `plant`, and the loader's projection."""
    if plant != "MultibodyCable":
        return (
            "Reachability: every generated desired shape is an equilibrium of the plant. The "
            "scenario loader rescales an explicit point list's segments to exactly l_s, while "
            "the plant's equilibria are stretched slightly, "
        )
    return (
        "Reachability: every generated desired shape is where the cable came to rest after "
        "the generator's motion from the generator's physical state of the initial shape "
        "(tests/studies/test_cable_targets.py replays that motion through the closed loop's "
        "plant system and finds the same shape). The closed loop starts from the initial shape "
        "laid afresh from its points (the links of each segment straight, the tools at the "
        "points' clamp headings) and settled, not from the generator's state, so with friction "
        "the desired shape is exactly reachable from the loop's start only up to that "
        "difference. The scenario loader also rescales an explicit point list's segments to "
        "exactly l_s, while the cable's segments are chords of its links, "
    )


def _benchmark_heading(summaries: list[dict]) -> str:
    """The benchmark's heading: the target is the mass-spring plant's; another plant's runs are
    held against it for comparison only (they are reported as measured)."""
    target = (
        f"settle, success at 0.01 L >= {TARGET_SUCCESS:.0%}, median e_mean <= "
        f"{TARGET_MEDIAN_M * 1e3:g} mm"
    )
    if {s.get("plant") for s in summaries} <= {"MassSpring"}:
        return f"## Benchmark: {target}"
    return f"## The mass-spring plant's benchmark, for comparison only: {target}"


def report(summaries: list[dict], limits: dict, out: Path, meta: dict) -> tuple[str, list]:
    """The markdown report and its figures (written to `out`)."""
    figures = [
        _failures_figure(summaries, out / "random-targets_failures.png"),
        _cdf_figure(summaries, out / "random-targets_cdf.png"),
        write_json(summary_statistics(summaries), out / "random-targets_stats.json"),
    ]
    errors = sum(not has_result(s) for s in summaries)
    lines = [
        f"# {TITLE}",
        "",
        f"Study `random-targets`: {len(summaries)} closed-loop runs"
        + (f", **{errors} failed with an error**" if errors else "")
        + ". Regenerate with `"
        + meta.get("command", ".venv/bin/dlo-drake reproduce --study random-targets")
        + "`; the runs' summaries are in [`random-targets.json`](random-targets.json).",
        "",
    ]
    if "wall_time_s" in meta:
        lines += [
            f"Measured: {len(summaries)} runs in {meta['wall_time_s']:.1f} s of wall time on "
            f"{meta.get('backend', '?')}; {meta.get('cpus', '?')} CPUs, load average "
            f"{meta.get('load_before', '?')} before and {meta.get('load_after', '?')} after.",
            "",
        ]
    if not any(has_result(s) for s in summaries):
        return "\n".join([*lines, "No run finished."]), figures
    lines += _distribution_lines(summaries)
    lines += [
        "## Stop rules",
        "",
        "- `threshold` (the paper's): stop at the first iteration on the final target with "
        "e_mean < 0.01 L; the reported error is that iteration's, often just under the "
        "threshold.",
        "- `settle`: go on below the threshold until 10 iterations on the final target have "
        "not lowered e_mean below the best so far by 1 % of it (at least 0.01 mm); above the "
        "threshold go on until the budget (20 K), as `threshold` does. The reported error is "
        "the last iteration's, not the best one's. "
        "(`dlo_drake/planning/iteration_scheme.py`)",
        "",
        "## Results",
        "",
        "Every task with every stop rule, controller and planner. A run succeeds at 0.01 L when "
        "it converged (final e_mean < 0.01 L) and at 5 mm when its final e_mean < 5 mm; a run "
        "that ended with an error counts as a failure.",
        "",
        "![final e_mean distribution](random-targets_cdf.png)",
        "",
        _results_table(summaries),
        "",
        "### Hard subset: opposite concavity or a large rotation",
        "",
        _results_table([s for s in summaries if s.get("hard")]),
        "",
        "### Opposite concavity alone",
        "",
        _results_table([s for s in summaries if s.get("opposite_concavity")]),
        "",
        _benchmark_heading(summaries),
        "",
    ]
    rows = [
        [
            CONTROLLER_LABELS[b["controller"]],
            b["planner"],
            _percent(b["success_threshold"]),
            mm(b["median_e_mean_m"]),
            "**met**" if b["met"] else "not met",
        ]
        for b in benchmark(summaries)
    ]
    lines += [
        markdown_table(
            ["controller", "planner", "success < 0.01 L", "median (mm)", "target"], rows
        ),
        "",
        *failure_mode_lines(summaries, STOPS, SUCCESS_M),
        "## Failures",
        "",
        f"The runs with the settle rule that did not converge, any controller and planner (up "
        f"to {_FAILURES_DRAWN}, largest final e_mean first; when every run converged, the "
        "largest errors): initial, desired and final shapes.",
        "",
        "![failures](random-targets_failures.png)",
        "",
    ]
    return "\n".join(lines), figures


def _failures_figure(summaries: list[dict], path: Path) -> Path:
    runs = [s for s in matching(summaries, stop="settle") if has_result(s)]
    failed = [s for s in runs if not s["converged"]] or runs
    shown = sorted(failed, key=lambda s: -s["e_mean_m"])[:_FAILURES_DRAWN]
    columns = 4
    rows = max(1, -(-len(shown) // columns))
    figure, grid = plt.subplots(rows, columns, figsize=(15, 3.4 * rows), squeeze=False)
    for axes in grid.reshape(-1)[len(shown) :]:
        axes.axis("off")
    for axes, s in zip(grid.reshape(-1), shown, strict=False):
        axes.plot(*np.asarray(s["initial_points"]).T, "o-", color="red", ms=3, label="initial")
        axes.plot(*np.asarray(s["desired_points"]).T, "s-", color="green", ms=3, label="desired")
        axes.plot(*np.asarray(s["final_points"]).T, ".-", color="black", ms=4, label="final")
        axes.set_aspect("equal")
        axes.grid(alpha=0.3)
        axes.set_title(
            f"{s['scenario']} {s['controller']}/{s['planner']}: {mm(s['e_mean_m'])} mm, "
            f"{s['outcome']}, {s['iterations']} it",
            fontsize=7,
        )
    if shown:
        grid[0, 0].legend(fontsize=7)
    return save_figure(figure, path)


def _cdf_figure(summaries: list[dict], path: Path) -> Path:
    figure, row = plt.subplots(1, len(STOPS), figsize=(12, 3.8), sharey=True, squeeze=False)
    colors = {"isg": "tab:blue", "linear": "tab:orange", "none": "0.5"}
    for axes, stop in zip(row[0], STOPS, strict=True):
        for controller, style in zip(CONTROLLERS, ("-", "--"), strict=True):
            for method in METHODS:
                runs = matching(summaries, stop=stop, controller=controller, planner=method)
                errors = sorted(s["e_mean_m"] * 1e3 for s in runs if has_result(s))
                if not errors:
                    continue
                share = np.arange(1, len(errors) + 1) / len(runs)
                axes.step(
                    errors,
                    share,
                    where="post",
                    color=colors[method],
                    ls=style,
                    label=f"{method}, {CONTROLLER_LABELS[controller]}",
                )
        threshold = next((s["threshold_m"] for s in summaries if has_result(s)), None)
        if threshold:
            axes.axvline(threshold * 1e3, color="k", lw=0.8, ls=":", label="0.01 L")
        axes.axvline(SUCCESS_M * 1e3, color="k", lw=0.8, ls="-.", label="5 mm")
        axes.set_xscale("log")
        axes.set_xlabel("final e_mean (mm)")
        axes.set_title(f"stop: {stop}", fontsize=9)
        axes.grid(alpha=0.3, which="both")
    row[0, 0].set_ylabel("share of runs at or below")
    row[0, -1].legend(fontsize=6, loc="lower right")
    return save_figure(figure, path)


def headlines(summaries: list[dict]) -> list[str]:
    """The study's bullets of an index (markdown)."""
    lines = []
    for b in benchmark(summaries):
        lines.append(
            f"- [random-targets](random-targets.md), settle, {CONTROLLER_LABELS[b['controller']]}, "
            f"{b['planner']}: {_percent(b['success_threshold'])} converged, median "
            f"{mm(b['median_e_mean_m'])} mm (target: 95 %, 2 mm: "
            + ("met" if b["met"] else "not met")
            + ")."
        )
    return lines


def summary_statistics(summaries: list[dict]) -> dict:
    """Every group's statistics, for a results file: by (stop, controller, planner), on all
    tasks and on the hard subset, and the benchmark rows."""
    groups = {}
    for subset, runs in (("all", summaries), ("hard", [s for s in summaries if s.get("hard")])):
        for stop in STOPS:
            for controller in CONTROLLERS:
                for method in METHODS:
                    found = matching(runs, stop=stop, controller=controller, planner=method)
                    if found:
                        groups[f"{subset}/{stop}/{controller}/{method}"] = group_stats(found)
    return {
        "groups": groups,
        "benchmark": benchmark(summaries),
        "distribution": dataclasses.asdict(DISTRIBUTION),
        "targets": len(_targets(summaries)) if summaries else 0,
        "mean_generator_attempts": statistics.fmean(
            t["generator_attempts"] for t in _targets(summaries)
        )
        if summaries
        else None,
    }
