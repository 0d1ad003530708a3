"""Cost and stability of the arms carrying the physical cable (`!IiwaSim {dlo: multibody}`).

Each case builds the two-arm station (dlo_drake.plants.iiwa_station) on DLO1 laid straight
(scenario U1's start, the clamps L apart), then drives the grippers towards each other at
`--speed` m/s each for `--duration` s of simulated time (the cable sags and buckles between
them), with the station's differential IK and SimIiwaDriver position control. Every 0.1 s it
samples the chain's link ends. Figures:

- build: the wall time to build the station (with the multibody cable: the settling of the
  laid cable included);
- cost: the simulated time over the process CPU time (Drake's MultibodyPlant is single-threaded;
  CPU time, unlike wall time, does not grow when other processes share the cores) and over the
  wall time;
- stability: whether the run failed (EquilibriumError: the cable left a tool or fell through the
  table), the largest distance of the chain's end from tool 2's clamp point (the weld's
  stretch) and the lowest link end's height over the table top.

Cases: the mass-spring station (reference), the multibody cable at the arms' 1 ms step with
k = 2 (the default) and k = 1 links per segment, and at a 2 ms step. `--loop` adds U1's closed
loop (`dlo_drake.simulation.run`) on both DLO models.

    .venv/bin/python benchmarks/arms_cable_cost.py [--duration 2] [--speed 0.05] [--loop]
        [--out-dir benchmarks]

Writes arms_cable_cost.json (every figure and the environment) and arms_cable_cost.md.
"""

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from common import ROOT, log
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from dlo_drake.dlo import DLO1
from dlo_drake.plants.configs import IiwaSim
from dlo_drake.plants.iiwa_station import IiwaStation
from dlo_drake.plants.mass_spring import EquilibriumError
from dlo_drake.plants.multibody_cable_config import MultibodyCable
from dlo_drake.shapes import family_shape

_SAMPLE = 0.1  # s


def _cases() -> dict:
    return {
        "mass_spring": IiwaSim(),
        "multibody k=2, 1 ms": IiwaSim(dlo="multibody"),
        "multibody k=1, 1 ms": IiwaSim(dlo="multibody", cable=MultibodyCable(links_per_segment=1)),
        "multibody k=2, 2 ms": IiwaSim(dlo="multibody", time_step=0.002),
    }


def measure(config: IiwaSim, duration: float, speed: float) -> dict:
    """One case's build time, cost and stability figures."""
    initial = family_shape("I", DLO1.length, DLO1.num_points)
    start = time.perf_counter()
    station = IiwaStation(config, DLO1, initial)
    build = time.perf_counter() - start
    builder = DiagramBuilder()
    system = builder.AddSystem(station.diagram)
    command = builder.AddSystem(ConstantVectorSource(np.array([speed, 0.0, 0.0, -speed, 0.0, 0.0])))
    builder.Connect(command.get_output_port(), system.GetInputPort("gripper_velocity_command"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = system.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    station.set_initial_state(context)
    multibody = config.dlo == "multibody"
    dlo = station.diagram.GetSubsystemByName("dlo") if multibody else None
    gaps, lowest, failure = [], [], None
    cpu, wall = time.process_time(), time.perf_counter()
    t = 0.0
    try:
        while t < duration - 1e-9:
            t = min(t + _SAMPLE, duration)
            simulator.AdvanceTo(t)
            if multibody:
                vertices = dlo.GetOutputPort("vertices").Eval(
                    station.diagram.GetSubsystemContext(dlo, context)
                )
                vertices = vertices.reshape(-1, 3)
                lowest.append(float(vertices[:, 2].min()))
                gaps.append(_weld_gap(station, context, dlo))
    except EquilibriumError as error:
        failure = str(error)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    reached = simulator.get_context().get_time()
    return {
        "build_wall_s": build,
        "simulated_s": reached,
        "cpu_s": cpu,
        "wall_s": wall,
        "rtf_cpu": reached / cpu,
        "rtf_wall": reached / wall,
        "failure": failure,
        "max_weld_gap_m": max(gaps) if gaps else None,
        "min_height_m": min(lowest) if lowest else None,
    }


def _weld_gap(station, context, dlo) -> float:
    """The distance (m) of the chain's end from tool 2's clamp point."""
    plant = station.plant
    plant_context = station.diagram.GetSubsystemContext(plant, context)
    chain = dlo.chain
    end = plant.EvalBodyPoseInWorld(plant_context, chain.last_clamp) @ np.array(
        [2.0 * chain.half_length, 0.0, 0.0]
    )
    clamp = chain.end_frame.CalcPoseInWorld(plant_context).translation()
    return float(np.linalg.norm(end - clamp))


def closed_loop() -> dict:
    """U1 of diagrams/iiwa_sim.yaml on both DLO models."""
    from dlo_drake import simulation
    from dlo_drake.scenario import load_scenario

    results = {}
    for name, override in (
        ("mass_spring", None),
        ("multibody", "{plant: !IiwaSim {dlo: multibody}}"),
    ):
        scenario = load_scenario(ROOT / "diagrams" / "iiwa_sim.yaml", "U1", override)
        cpu = time.process_time()
        summary = simulation.run(scenario, name="U1").summary
        cpu = time.process_time() - cpu
        results[name] = {
            "outcome": str(summary.outcome),
            "iterations": summary.iterations,
            "e_mean_m": summary.e_mean_m,
            "simulated_s": summary.simulated_time_s,
            "wall_s": summary.wall_time_s,
            "cpu_s": cpu,
            "joint_limit_violations": summary.joint_limit_violations,
        }
    return results


def _markdown(results: dict) -> str:
    lines = [
        "# Cost and stability of the arms carrying the physical cable",
        "",
        "Written by `benchmarks/arms_cable_cost.py` (its docstring says what each figure is).",
        f"Motion: the grippers towards each other at {results['speed']} m/s each for "
        f"{results['duration']} s from U1's straight start.",
        "",
        "| case | build (s) | RTF (CPU) | RTF (wall) | failure | max weld gap (mm) | "
        "lowest link end (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, row in results["cases"].items():
        gap = row["max_weld_gap_m"]
        low = row["min_height_m"]
        lines.append(
            f"| {name} | {row['build_wall_s']:.1f} | {row['rtf_cpu']:.2f} | "
            f"{row['rtf_wall']:.2f} | {row['failure'] or 'none'} | "
            f"{'-' if gap is None else f'{gap * 1e3:.3f}'} | "
            f"{'-' if low is None else f'{low * 1e3:.1f}'} |"
        )
    if results.get("loop"):
        lines += [
            "",
            "## U1 closed loop (diagrams/iiwa_sim.yaml)",
            "",
            "| DLO | outcome | iterations | e_mean (mm) | simulated / CPU | simulated / wall | "
            "joint-limit violations |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, row in results["loop"].items():
            lines.append(
                f"| {name} | {row['outcome']} | {row['iterations']} | "
                f"{row['e_mean_m'] * 1e3:.2f} | {row['simulated_s'] / row['cpu_s']:.2f} | "
                f"{row['simulated_s'] / row['wall_s']:.2f} | {row['joint_limit_violations']} |"
            )
    lines += ["", f"Load average at the end: {results['environment']['load_average']}.", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated s per case")
    parser.add_argument("--speed", type=float, default=0.05, help="each gripper's speed, m/s")
    parser.add_argument("--loop", action="store_true", help="also run U1's closed loop")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "benchmarks")
    args = parser.parse_args()
    cases = {}
    for name, config in _cases().items():
        log(f"{name}")
        cases[name] = measure(config, args.duration, args.speed)
        cases[name]["config"] = dataclasses.asdict(config)
    results = {"duration": args.duration, "speed": args.speed, "cases": cases}
    if args.loop:
        log("U1 closed loop")
        results["loop"] = closed_loop()
    results["environment"] = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    args.out_dir.mkdir(parents=True, exist_ok=True)
    (args.out_dir / "arms_cable_cost.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out_dir / "arms_cable_cost.md").write_text(_markdown(results))
    log(f"wrote {args.out_dir / 'arms_cable_cost.md'}")


if __name__ == "__main__":
    main()
