"""Cost and accuracy of the MultibodyPlant cable plant (dlo_drake.plants.multibody_cable).

Each case lays DLO1 (N = 10 unless stated) in the U shape, lets it settle, then drives the tools
through a scripted motion of `--periods` control periods of 1 s at the robot limits (tool 1
+x, tool 2 -x and +y, both turning, then back), stepping the plant as the closed loop does. The
process CPU time of each period is one control iteration's plant cost on one core (Drake's
MultibodyPlant is single-threaded; CPU time, unlike wall time, does not grow when other
processes share the cores); the real-time factor is the simulated time over it (median and
spread over the periods; the wall-time figures are in the JSON). Sections:

1. links per segment k: cost, and the shape at the motion's end against the finest k (the
   convergence study that picks the default), with the frictionless buckled arch's mid-span
   height against the closed-form elastica;
2. time step: cost, and the shape against the 1 ms step;
3. variants of the defaults: two contacts per link, no friction, a 10x stiffer contact, the
   bending as explicit springs (`RevoluteSpring`, with joint damping) instead of implicit PD
   actuators, and both with less damping;
4. number of feature points N;
5. physics: Young's modulus +-30 % with and without friction; the hysteresis of tool 2 moving
   60 mm out and back, and its decay at rest (creep of the regularized friction);
6. closed loop: scenarios of diagrams/mass_spring.yaml run by `dlo_drake.simulation.run` on the
   mass-spring plant and on the cable (swapped in where the diagram builder adds the plant,
   until the scenario schema's plant registry knows `!MultibodyCable`): outcome, iterations,
   final e_mean, simulated time over wall time.

    .venv/bin/python benchmarks/multibody_cost.py [--periods 10] [--loop U1 U2 ...]
        [--out-dir benchmarks]

Writes multibody_cost.json (every figure and the environment) and multibody_cost.md (tables).
"""

import argparse
import dataclasses
import json
import math
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np
from common import ROOT, fmt, log, summarize
from scipy.special import ellipe, ellipk

from dlo_drake.dlo import DLO1, DLO2
from dlo_drake.plants.mass_spring import EquilibriumError, MassSpringModel
from dlo_drake.plants.multibody_cable import MultibodyCablePlant
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.shapes import family_shape

_LINKS = (1, 2, 3, 4, 6, 8)
_TIME_STEPS = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05)
_NUM_POINTS = (8, 10, 12, 14)
# Held velocities of the scripted motion (m/s, rad/s), each for half of the periods.
_OUT = np.array([0.02, 0.0, 0.05, -0.02, 0.015, -0.05])


def _motion(periods: int) -> list[np.ndarray]:
    half = periods // 2
    return [_OUT] * half + [-_OUT] * (periods - half)


def _plant(config, params, points, explicit_springs=False):
    start = time.process_time()
    plant = MultibodyCablePlant(
        config, params, points, period=1.0, explicit_springs=explicit_springs
    )
    return plant, time.process_time() - start


def _drive(plant, velocities):
    """Step through the held velocities; returns ((CPU, wall) times per period, points after
    each period, largest tool tracking error)."""
    model = plant.model
    context = plant.physics_context
    state = model.plant.GetPositionsAndVelocities(context)
    desired = model.gripper_poses(context)
    walls, error, t, points = [], 0.0, 100.0, []
    for velocity in velocities:
        start, wall = time.process_time(), time.perf_counter()
        state, shape, poses = plant.step(state, desired, velocity, t)
        walls.append((time.process_time() - start, time.perf_counter() - wall))
        points.append(shape)
        desired = desired + velocity
        error = max(error, float(np.max(np.abs(poses - desired))))
        t += 1.0
    return walls, points, error


def _case(config, params, periods, explicit_springs=False):
    points = family_shape("U", params.length, params.num_points)
    try:
        plant, settle_cpu = _plant(config, params, points, explicit_springs)
        times, final, tracking = _drive(plant, _motion(periods))
    except EquilibriumError as error:
        log(f"failed: {error}")
        return {
            "links": config.links_per_segment,
            "time_step": config.time_step,
            "num_points": params.num_points,
            "failed": str(error),
        }
    cpu = summarize([c for c, _ in times])
    return {
        "links": config.links_per_segment,
        "time_step": config.time_step,
        "num_points": params.num_points,
        "bodies": plant.model.plant.num_bodies(),
        "dofs": plant.model.plant.num_velocities(),
        "settle_cpu_s": settle_cpu,
        "settle_time_s": plant.physics_context.get_time(),
        "cost_per_iteration_s": cpu,
        "realtime_factor": summarize([1.0 / c for c, _ in times]),
        "wall_per_iteration_s": summarize([w for _, w in times]),
        "tool_tracking_error": tracking,
        "final_points": final[-1].tolist(),
    }


def _deviation(case, reference) -> float:
    if "failed" in case or "failed" in reference:
        return float("nan")
    return float(
        np.max(np.linalg.norm(np.array(case["final_points"]) - reference["final_points"], axis=1))
    )


def _elastica_errors(links):
    """Frictionless buckled arch (m = 0.5): mid-span height error against the elastica, and the
    settled shape's distance from the mass-spring equilibrium at N = 10."""
    m = 0.5
    chord = DLO1.length * (2 * ellipe(m) / ellipk(m) - 1)
    exact = math.sqrt(m) * DLO1.length / ellipk(m)
    s = np.linspace(0.0, 1.0, DLO1.num_points)
    guess = np.stack([chord * s, 0.05 * DLO1.length * np.sin(np.pi * s) ** 2], axis=1)
    mass_spring = MassSpringModel(DLO1).equilibrium(
        np.array([0.0, 0.0, 0.0, chord, 0.0, np.pi]), guess
    )
    rows = []
    for k in links:
        config = MultibodyCable(links_per_segment=k, friction=0.0)
        plant, _ = _plant(config, DLO1, mass_spring)
        xy = plant.model.centreline(plant.physics_context)[:, :2]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        height = float(np.interp(0.5 * arc[-1], arc, xy[:, 1]))
        rows.append(
            {
                "links": k,
                "mid_height_m": height,
                "elastica_m": exact,
                "relative_error": (height - exact) / exact,
                "vs_mass_spring_max_m": float(
                    np.max(np.linalg.norm(plant.settled_initial_points() - mass_spring, axis=1))
                ),
            }
        )
        log(f"elastica k={k}: {rows[-1]['relative_error']:+.4f}")
    return rows


def _physics():
    """E +-30 % and hysteresis, with the default friction and without."""
    rows = []
    for name, dlo, friction in (
        ("DLO1", DLO1, MultibodyCable().friction),
        ("DLO1", DLO1, 0.0),
        ("DLO2", DLO2, MultibodyCable().friction),
    ):
        points = family_shape("U", dlo.length, dlo.num_points)
        settled = {}
        for factor in (0.7, 1.0, 1.3):
            params = dataclasses.replace(dlo, youngs_modulus=dlo.youngs_modulus * factor)
            plant, _ = _plant(MultibodyCable(friction=friction), params, points)
            settled[factor] = plant.settled_initial_points()
        spread = {
            f"E{'+' if f > 1 else '-'}30%_m": float(
                np.max(np.linalg.norm(settled[f] - settled[1.0], axis=1))
            )
            for f in (0.7, 1.3)
        }
        rows.append(
            {
                "dlo": name,
                "friction": friction,
                **spread,
                "laid_to_settled_m": float(np.max(np.linalg.norm(settled[1.0] - points, axis=1))),
            }
        )
    hysteresis = []
    out = np.array([0.0, 0.0, 0.0, 0.03, 0.0, 0.0])
    points = family_shape("U", DLO1.length, DLO1.num_points)
    default = MultibodyCable().friction
    for friction, step in ((default, 0.005), (default, 0.01), (default, 0.02), (0.0, 0.01)):
        plant, _ = _plant(MultibodyCable(friction=friction, time_step=step), DLO1, points)
        start = plant.settled_initial_points()
        _, (*_, after, rested), _ = _drive(plant, [out, out, -out, -out, 0 * out])
        hysteresis.append(
            {
                "friction": friction,
                "time_step": step,
                "after_motion_m": float(np.max(np.linalg.norm(after - start, axis=1))),
                "after_1s_rest_m": float(np.max(np.linalg.norm(rested - start, axis=1))),
            }
        )
    return {"youngs_modulus": rows, "hysteresis": hysteresis}


CABLE_OVERRIDE = "{plant: !MultibodyCable {}}"  # The default cable as the scenario's plant.


def _loop(names):
    """Closed-loop runs on the mass-spring plant and on the cable (the scenario's plant)."""
    from dlo_drake import simulation
    from dlo_drake.scenario import load_scenario

    rows = []
    for name in names:
        row = {"scenario": name}
        for plant, override in (("mass_spring", None), ("multibody_cable", CABLE_OVERRIDE)):
            scenario = load_scenario(ROOT / "diagrams" / "mass_spring.yaml", name, override)
            summary = simulation.run(scenario, name=name).summary.to_dict()
            row[plant] = {
                key: summary[key]
                for key in ("outcome", "iterations", "e_mean_m", "realtime_factor")
            }
            log(f"{name} {plant}: {summary['outcome']} {summary['iterations']} iterations")
        rows.append(row)
    return rows


def _environment():
    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip()
    except OSError:
        commit = ""
    import pydrake

    return {
        "python": platform.python_version(),
        "drake": getattr(pydrake, "__version__", "?"),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
        "commit": commit,
    }


def _markdown(results) -> str:
    default = MultibodyCable()
    lines = [
        "# MultibodyPlant cable: cost and accuracy",
        "",
        f"Written by `benchmarks/multibody_cost.py`; DLO1, U shape, {results['periods']} control "
        "periods of 1 s of scripted tool motion at the robot limits. Cost per control iteration "
        "and real-time factor: median (spread) over the periods, one core. Load average at the "
        f"start: {results['environment']['load_average'][0]:.1f} on "
        f"{results['environment']['cpus']} cores.",
        "",
        f"## 1. Links per segment (time step {default.time_step * 1e3:g} ms, N = 10)",
        "",
        "| k | bodies | cost / iteration (ms) | real-time factor | shape vs finest k (mm) "
        "| elastica mid-height error | vs mass-spring (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    elastica = {row["links"]: row for row in results["elastica"]}
    for case in results["links"]:
        e = elastica[case["links"]]
        lines.append(
            f"| {case['links']} | {case['bodies']} | {fmt(case['cost_per_iteration_s'], 1e3)} "
            f"| {fmt(case['realtime_factor'], 1, '.1f')} | {case['deviation_m'] * 1e3:.2f} "
            f"| {e['relative_error'] * 100:+.1f} % | {e['vs_mass_spring_max_m'] * 1e3:.2f} |"
        )
    lines += [
        "",
        f"## 2. Time step (k = {default.links_per_segment}, N = 10)",
        "",
        "| time step (ms) | cost / iteration (ms) | real-time factor | shape vs 1 ms (mm) "
        "| tool tracking error (mm or mrad) |",
        "|---|---|---|---|---|",
    ]
    for case in results["time_steps"]:
        if "failed" in case:
            lines.append(f"| {case['time_step'] * 1e3:g} | failed: {case['failed']} | | | |")
            continue
        lines.append(
            f"| {case['time_step'] * 1e3:g} | {fmt(case['cost_per_iteration_s'], 1e3)} "
            f"| {fmt(case['realtime_factor'], 1, '.1f')} | {case['deviation_m'] * 1e3:.2f} "
            f"| {case['tool_tracking_error'] * 1e3:.2f} |"
        )
    lines += [
        "",
        "## 3. Variants (defaults otherwise)",
        "",
        "| variant | cost / iteration (ms) | real-time factor | shape vs default (mm) |",
        "|---|---|---|---|",
    ]
    for name, case in results["variants"].items():
        if "failed" in case:
            lines.append(f"| {name} | failed: {case['failed']} | | |")
            continue
        lines.append(
            f"| {name} | {fmt(case['cost_per_iteration_s'], 1e3)} "
            f"| {fmt(case['realtime_factor'], 1, '.1f')} | {case['deviation_m'] * 1e3:.2f} |"
        )
    lines += [
        "",
        "## 4. Feature points N (defaults otherwise)",
        "",
        "| N | bodies | cost / iteration (ms) | real-time factor |",
        "|---|---|---|---|",
    ]
    for case in results["num_points"]:
        lines.append(
            f"| {case['num_points']} | {case['bodies']} | "
            f"{fmt(case['cost_per_iteration_s'], 1e3)} | "
            f"{fmt(case['realtime_factor'], 1, '.1f')} |"
        )
    physics = results["physics"]
    lines += [
        "",
        "## 5. Physics",
        "",
        "Settled U shape against E's: the largest point distance (mm) between the cable settled "
        "with E x 0.7 or x 1.3 and with E; and how far the laid U moved while settling.",
        "",
        "| DLO | friction | E - 30 % (mm) | E + 30 % (mm) | laid to settled (mm) |",
        "|---|---|---|---|---|",
    ]
    for row in physics["youngs_modulus"]:
        lines.append(
            f"| {row['dlo']} | {row['friction']:g} | {row['E-30%_m'] * 1e3:.3f} "
            f"| {row['E+30%_m'] * 1e3:.3f} | {row['laid_to_settled_m'] * 1e3:.2f} |"
        )
    lines += [
        "",
        "Hysteresis: tool 2 moves 60 mm out along x and back (4 periods); largest point distance "
        "(mm) from the start shape right after, and after 1 s more at rest.",
        "",
        "| friction | time step (ms) | after the motion (mm) | after 1 s at rest (mm) |",
        "|---|---|---|---|",
    ]
    for row in physics["hysteresis"]:
        lines.append(
            f"| {row['friction']:g} | {row['time_step'] * 1e3:g} "
            f"| {row['after_motion_m'] * 1e3:.2f} | {row['after_1s_rest_m'] * 1e3:.2f} |"
        )
    if results.get("loop"):
        lines += [
            "",
            "## 6. Closed loop (diagrams/mass_spring.yaml, default controller and planner)",
            "",
            "Outcome, iterations and final e_mean (mm) on each plant; the cable's simulated time "
            "over wall time (the whole loop, OCP solves included, on the shared machine).",
            "",
            "| scenario | mass-spring | cable | cable real-time factor |",
            "|---|---|---|---|",
        ]
        for row in results["loop"]:
            cells = [
                f"{r['outcome']}, {r['iterations']} it, {r['e_mean_m'] * 1e3:.2f} mm"
                for r in (row["mass_spring"], row["multibody_cable"])
            ]
            lines.append(
                f"| {row['scenario']} | {cells[0]} | {cells[1]} "
                f"| {row['multibody_cable']['realtime_factor']:.1f} |"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--periods", type=int, default=10, help="control periods per case")
    parser.add_argument(
        "--loop",
        nargs="*",
        default=["U1", "U2", "U3", "U4", "U5", "L1", "S1", "M1"],
        help="closed-loop scenarios of diagrams/mass_spring.yaml (none: skip section 6)",
    )
    parser.add_argument("--out-dir", type=Path, default=ROOT / "benchmarks")
    args = parser.parse_args()
    default = MultibodyCable()
    results = {"periods": args.periods, "environment": _environment()}

    links = []
    for k in _LINKS:
        links.append(_case(dataclasses.replace(default, links_per_segment=k), DLO1, args.periods))
        log(f"k={k}: {fmt(links[-1]['cost_per_iteration_s'], 1e3)} ms per iteration")
    for case in links:
        case["deviation_m"] = _deviation(case, links[-1])
    results["links"] = links
    results["elastica"] = _elastica_errors(_LINKS)

    steps = []
    for step in _TIME_STEPS:
        steps.append(_case(dataclasses.replace(default, time_step=step), DLO1, args.periods))
        log(f"dt={step}: {fmt(steps[-1].get('cost_per_iteration_s'), 1e3)} ms per iteration")
    for case in steps:
        case["deviation_m"] = _deviation(case, steps[0])
    results["time_steps"] = steps

    base = _case(default, DLO1, args.periods)
    variants = {"default": base}
    variants["2 contacts per link"] = _case(
        dataclasses.replace(default, contacts_per_link=2), DLO1, args.periods
    )
    variants["friction 0"] = _case(dataclasses.replace(default, friction=0.0), DLO1, args.periods)
    variants["contact stiffness x10"] = _case(
        dataclasses.replace(default, contact_stiffness=10 * default.contact_stiffness),
        DLO1,
        args.periods,
    )
    variants["explicit springs"] = _case(default, DLO1, args.periods, explicit_springs=True)
    for tau in (0.005, 0.001):
        variants[f"damping time {tau * 1e3:g} ms, implicit PD"] = _case(
            dataclasses.replace(default, damping_time=tau), DLO1, args.periods
        )
        variants[f"damping time {tau * 1e3:g} ms, explicit springs"] = _case(
            dataclasses.replace(default, damping_time=tau), DLO1, args.periods, True
        )
    for case in variants.values():
        case["deviation_m"] = _deviation(case, base)
    results["variants"] = variants

    results["num_points"] = [
        _case(default, DLO1.with_num_points(n), args.periods) for n in _NUM_POINTS
    ]
    log("physics")
    results["physics"] = _physics()
    results["loop"] = _loop(args.loop)

    args.out_dir.mkdir(parents=True, exist_ok=True)
    (args.out_dir / "multibody_cost.json").write_text(json.dumps(results, indent=1) + "\n")
    markdown = _markdown(results)
    (args.out_dir / "multibody_cost.md").write_text(markdown)
    print(markdown)


if __name__ == "__main__":
    main()
