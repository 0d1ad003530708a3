"""CPU cost of logging the arms (dlo_drake.io.arm_logger) on a simulated-arms run, two ways.

The loop: scenario U1 of diagrams/iiwa_sim.yaml (the station's IK, drivers and MultibodyPlant
at the 200 Hz status rate, the controller once a second, the per-tick MCAP log) simulated for
`--seconds` s; its cost is the process CPU time of `Simulator.AdvanceTo` (CPU time, unlike wall
time, does not grow when other processes share the cores).

- Ratio: the same loop with and without the arms' logging (the builder's arm-logging step
  skipped), runs alternating (without, with, without, ...) so both see the same load; the
  median (min-max) of the ratio of each pair, minus 1.
- Direct: in the runs with the arms' logging, the CPU time of the ArmLogger's publish
  callbacks (joints, link poses by forward kinematics, encoding, writing) inside AdvanceTo: its
  share x of the loop's CPU time, and x / (1 - x), its cost over the rest of the loop.

    .venv/bin/python benchmarks/arm_logging.py [--repeats 5] [--seconds 4] [--out-dir benchmarks]

Writes arm_logging.json (every figure and the settings) and prints a table.
"""

import argparse
import contextlib
import json
import platform
import tempfile
import time
from pathlib import Path

from common import ROOT, log, summarize
from pydrake.systems.analysis import Simulator

from dlo_drake.diagram import build_diagram
from dlo_drake.diagram import builder as diagram_builder
from dlo_drake.io.arm_logger import ArmLogger
from dlo_drake.io.mcap_schemas import ARM_LOG_PERIOD
from dlo_drake.scenario import load_scenario
from dlo_drake.task import task_shapes

SCENARIO = ROOT / "diagrams" / "iiwa_sim.yaml"


@contextlib.contextmanager
def arms_not_logged():
    """Build loops whose run log leaves the arms out (the builder's arm-logging step skipped)."""
    original = diagram_builder._add_arm_logger
    diagram_builder._add_arm_logger = lambda *args: None
    try:
        yield
    finally:
        diagram_builder._add_arm_logger = original


@contextlib.contextmanager
def timed_publishes(totals: list):
    """Add the process CPU time of every ArmLogger publish callback to totals[0]."""
    originals = {name: getattr(ArmLogger, name) for name in ("_publish", "_publish_links")}

    def timed(original):
        def wrapper(*args, **kwargs):
            start = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                totals[0] += time.process_time() - start

        return wrapper

    for name, original in originals.items():
        setattr(ArmLogger, name, timed(original))
    try:
        yield
    finally:
        for name, original in originals.items():
            setattr(ArmLogger, name, original)


def loop_cpu(scenario, seconds: float, log_path: Path, totals: list | None = None) -> float:
    """The process CPU time (s) of simulating the logged loop for `seconds` s."""
    loop = build_diagram(scenario, *task_shapes(scenario, "U1"), log_path=log_path)
    simulator = Simulator(loop.diagram)
    loop.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    if totals is not None:
        totals[0] = 0.0  # The t = 0 sample of Initialize is not part of the loop's steps.
    start = time.process_time()
    try:
        simulator.AdvanceTo(seconds)
        return time.process_time() - start
    finally:
        loop.logger.close()


def measure(repeats: int, seconds: float) -> dict:
    scenario = load_scenario(SCENARIO, "U1")
    without, with_arms, share = [], [], []
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "run.mcap"
        with arms_not_logged():
            loop_cpu(scenario, 1.0, path)  # warm-up
        for repeat in range(repeats):
            with arms_not_logged():
                without.append(loop_cpu(scenario, seconds, path))
            totals = [0.0]
            with timed_publishes(totals):
                with_arms.append(loop_cpu(scenario, seconds, path, totals))
            share.append(totals[0] / with_arms[-1])
            log(
                f"arm_logging {repeat + 1}/{repeats}: without {without[-1]:.2f} s, with "
                f"{with_arms[-1]:.2f} s CPU, arm logger {100 * share[-1]:.1f} %"
            )
        log_bytes = path.stat().st_size
    return {
        "scenario": "diagrams/iiwa_sim.yaml U1",
        "simulated_s": seconds,
        "arm_log_rate_hz": 1.0 / ARM_LOG_PERIOD,
        "status_rate_hz": 1.0 / scenario.plant.ik_period,
        "repeats": repeats,
        "loop_cpu_without_arms_s": summarize(without),
        "loop_cpu_with_arms_s": summarize(with_arms),
        "overhead_ratio": summarize(b / a - 1.0 for a, b in zip(without, with_arms, strict=True)),
        "arm_logger_share_direct": summarize(share),
        "overhead_direct": summarize(x / (1.0 - x) for x in share),
        "log_bytes_with_arms": log_bytes,
        "environment": {"python": platform.python_version(), "machine": platform.machine()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--out-dir", type=Path, default=Path(__file__).parent)
    args = parser.parse_args()
    result = measure(args.repeats, args.seconds)
    (args.out_dir / "arm_logging.json").write_text(json.dumps(result, indent=2) + "\n")
    a, b = result["loop_cpu_without_arms_s"], result["loop_cpu_with_arms_s"]
    ratio, direct = result["overhead_ratio"], result["overhead_direct"]
    print("| loop CPU without arms (s) | with arms (s) | overhead (ratio) | overhead (direct) |")
    print("|---|---|---|---|")
    print(
        f"| {a['median']:.2f} | {b['median']:.2f} | {100 * ratio['median']:+.1f} % "
        f"({100 * ratio['lo']:+.1f} to {100 * ratio['hi']:+.1f}) | {100 * direct['median']:.1f} % "
        f"({100 * direct['lo']:.1f}-{100 * direct['hi']:.1f}) |"
    )


if __name__ == "__main__":
    main()
