"""Helpers shared by the benchmarks: statistics, recorded closed-loop inputs, quiet solvers.

Every benchmark reports the median of its samples with a spread: p10-p90 when there are at
least 10 samples, else min-max (`summarize` says which in its "spread" field).
"""

import contextlib
import cProfile
import math
import os
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILE = ROOT / "diagrams" / "mass_spring.yaml"


def log(message: str) -> None:
    """Progress on stderr (stdout may be silenced while solvers run)."""
    print(f"[bench {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def summarize(values) -> dict:
    """Median and spread of samples: p10-p90 if there are >= 10 of them, else min-max."""
    values = [float(v) for v in values if v is not None and math.isfinite(v)]
    if not values:
        return {"median": float("nan"), "lo": float("nan"), "hi": float("nan"), "n": 0}
    array = np.asarray(values)
    many = len(values) >= 10
    return {
        "median": float(np.median(array)),
        "lo": float(np.percentile(array, 10) if many else array.min()),
        "hi": float(np.percentile(array, 90) if many else array.max()),
        "min": float(array.min()),
        "max": float(array.max()),
        "spread": "p10-p90" if many else "min-max",
        "n": len(values),
    }


def fmt(summary: dict, scale: float = 1.0, spec: str = ".0f", spread: bool = True) -> str:
    """'median (lo-hi)' of a `summarize` result, values multiplied by `scale`."""
    if not summary or summary.get("n", 0) == 0:
        return "n/a"
    text = format(summary["median"] * scale, spec)
    if spread and summary["n"] > 1:
        text += f" ({summary['lo'] * scale:{spec}}-{summary['hi'] * scale:{spec}})"
    return text


def ratio(numerator: dict, denominator: dict) -> float:
    """Ratio of two summaries' medians."""
    return numerator["median"] / denominator["median"]


def load(name: str, num_points: int | None = None):
    """A scenario of diagrams/mass_spring.yaml, optionally with N points."""
    from dlo_drake.scenario import load_scenario

    override = None if num_points is None else "{dlo: {num_points: %d}}" % num_points
    return load_scenario(SCENARIO_FILE, name, override)


def recorded_run(name: str, num_points: int):
    """Run a scenario once; return (scenario, RunResult)."""
    from dlo_drake.simulation import run

    scenario = load(name, num_points)
    return scenario, run(scenario, name=name)


def controller_inputs(name: str, num_points: int) -> dict:
    """The OCP inputs of every tick of a real closed-loop run.

    The diminishing-rigidity Jacobian is recomputed from the recorded points and gripper poses;
    the online Broyden correction (the shipped default adds it while the loop dwells on one
    target) is left out: it only changes the coefficients, not the problem's structure or size.
    """
    from dlo_drake.control.jacobian import diminishing_rigidity_jacobian

    scenario, result = recorded_run(name, num_points)
    record = result.record
    params = scenario.dlo_params()
    controller = scenario.controller
    speeds = np.array([controller.max_linear_speed] * 2 + [controller.max_angular_speed])
    ticks = [
        (
            np.asarray(record.points[k], dtype=float),
            np.asarray(record.targets[k], dtype=float),
            diminishing_rigidity_jacobian(
                record.points[k],
                record.gripper_poses[k],
                params.segment_length,
                controller.rigidity_decay,
            ),
        )
        for k in range(len(record.times))
    ]
    return {
        "scenario": name,
        "num_points": num_points,
        "ticks": ticks,
        "step_bounds": np.tile(speeds, 2) * controller.period,
        "summary": result.summary,
    }


@contextlib.contextmanager
def quiet_stdout():
    """Silence stdout at the file-descriptor level (OSQP's C code prints on every polish)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def profile(function, top: int = 15, focus: tuple[str, ...] = ()) -> dict:
    """cProfile `function()`: the top entries by own time and, if `focus` names parts of file
    paths, the top entries of those files by cumulative time."""
    profiler = cProfile.Profile()
    profiler.enable()
    function()
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = stats.total_tt

    def row(key, value):
        filename, line, name = key
        _, calls, own, cumulative, _ = value
        where = filename
        if str(ROOT) in filename:
            where = str(Path(filename).relative_to(ROOT))
        elif "site-packages" in filename:
            where = filename.split("site-packages/")[-1]
        return {
            "function": f"{where}:{line}({name})",
            "calls": calls,
            "own_s": own,
            "cumulative_s": cumulative,
            "own_share": own / total if total else float("nan"),
            "cumulative_share": cumulative / total if total else float("nan"),
        }

    items = list(stats.stats.items())
    out = {
        "total_s": total,
        "top": [row(*item) for item in sorted(items, key=lambda i: i[1][2], reverse=True)[:top]],
    }
    if focus:
        chosen = [item for item in items if any(part in item[0][0] for part in focus)]
        chosen.sort(key=lambda i: i[1][3], reverse=True)
        out["focus"] = {"paths": list(focus), "top": [row(*item) for item in chosen[:top]]}
    return out


def median(values) -> float:
    return float(statistics.median(values))
