"""Run every benchmark of issue 8 and write benchmarks/results.json, results.md and
iteration_cost.png (see benchmarks/README.md for what each measures and how to read it).

    .venv/bin/python benchmarks/run.py            # the full run (`make bench`), ~5-10 minutes
    .venv/bin/python benchmarks/run.py --quick    # ~1-2 minutes, fewer repeats and samples
    .venv/bin/python benchmarks/run.py --only ocp_latency plant_equilibrium

BLAS runs single-threaded (OPENBLAS_NUM_THREADS=1, unless already set): every problem here is
tiny, and on this shared 2-core machine OpenBLAS's threads cost far more than they give (scipy's
L-BFGS-B is ~10x slower with them); the `blas_threads` section measures that in subprocesses.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from common import ROOT, fmt, load, log, profile, summarize

HERE = Path(__file__).resolve().parent
SECTIONS = [
    "iteration_cost",
    "ocp_latency",
    "plant_equilibrium",
    "blas_threads",
    "vfp",
    "logging",
    "throughput",
]
SETTINGS = {
    "full": {
        "iteration_cost": {"scenarios": ["L1", "OC1"], "repeats": 5},
        "ocp_latency": {"scenario": "L1", "num_points": [10, 40], "repeats": 3, "stride": 1},
        "plant_equilibrium": {"repeats": 2, "max_steps": None, "ipopt_stride": 8},
        "blas_threads": {"pairs": 2},
        "vfp": {"repeats": 30},
        "logging": {"num_points": [10, 80, 200], "repeats": 7},
        "throughput": {"repeats": 3},
    },
    "quick": {
        "iteration_cost": {"scenarios": ["L1"], "repeats": 2},
        "ocp_latency": {"scenario": "L1", "num_points": [10, 40], "repeats": 1, "stride": 4},
        "plant_equilibrium": {"repeats": 1, "max_steps": 24, "ipopt_stride": 12},
        "blas_threads": {"pairs": 0},
        "vfp": {"repeats": 5},
        "logging": {"num_points": [10, 80], "repeats": 3},
        "throughput": {"repeats": 1},
    },
}
TARGETS = {
    "iteration_vs_fminunc": "one full control iteration at N = 10 at least 200x cheaper than "
    "the fminunc-style plant solve alone",
    "iteration_time": "one full control iteration at N = 10 at most about 1 ms",
    "ocp_p99": "OCP p99 below 1 ms at N = 10",
    "growth": "growth close to linear in N up to N = 200",
    "logging": "logging under 10% of an iteration",
    "vfp_speedup": "VFP at least 3x faster than the scikit-image pipeline (640x480)",
    "vfp_rate": "VFP above 200 frames/s at 640x480",
}


# ----------------------------------------------------------------------------------------------
# Sections.


def section_iteration_cost(settings: dict, out_dir: Path) -> dict:
    import iteration_cost

    result = iteration_cost.benchmark(
        settings["scenarios"], iteration_cost.NUM_POINTS, settings["repeats"]
    )
    iteration_cost.plot(result["rows"], result["growth"], out_dir / "iteration_cost.png")
    result["plot"] = "iteration_cost.png"
    return result


def section_ocp_latency(settings: dict, out_dir: Path) -> dict:
    import ocp_latency

    return ocp_latency.benchmark(
        settings["scenario"], settings["num_points"], settings["repeats"], settings["stride"]
    )


def section_plant_equilibrium(settings: dict, out_dir: Path) -> dict:
    import plant_equilibrium

    result = plant_equilibrium.measure(
        "L1", 10, settings["repeats"], settings["max_steps"], settings["ipopt_stride"]
    )
    ours = result["methods"]["ours"]["per_solve"]["median"]
    fminunc = result["methods"]["lbfgsb_fd"]["per_solve"]["median"]
    log(f"plant N=10: ours {ours * 1e6:.0f} us, fminunc-style {fminunc * 1e3:.1f} ms")
    return result


def section_blas_threads(settings: dict, out_dir: Path) -> dict:
    """The fminunc-style solve and a closed-loop iteration with OpenBLAS's default threads and
    with one, each in a fresh subprocess (the thread count is fixed at import)."""
    runs = {"default": [], "1": []}
    for _ in range(settings["pairs"]):
        for threads in runs:
            env = dict(os.environ)
            env.pop("OPENBLAS_NUM_THREADS", None)
            env.pop("OMP_NUM_THREADS", None)
            if threads != "default":
                env["OPENBLAS_NUM_THREADS"] = threads
            output = subprocess.run(
                [sys.executable, str(HERE / "plant_equilibrium.py"), "--probe"],
                env=env,
                capture_output=True,
                text=True,
                check=True,
                cwd=ROOT,
            ).stdout
            runs[threads].append(json.loads(output.strip().splitlines()[-1]))
    if not runs["1"]:
        return {"skipped": "quick mode"}
    out = {"pairs": settings["pairs"]}
    for threads, samples in runs.items():
        out[threads] = {
            key: summarize(s[key] for s in samples)
            for key in ("lbfgsb_fd_solve_s", "closed_loop_iteration_s")
        }
    for key in ("lbfgsb_fd_solve_s", "closed_loop_iteration_s"):
        out[f"{key}_default_over_1"] = out["default"][key]["median"] / out["1"][key]["median"]
    log(f"blas threads: L-BFGS-B default/1 = {out['lbfgsb_fd_solve_s_default_over_1']:.1f}x")
    return out


def section_vfp(settings: dict, out_dir: Path) -> dict:
    """The VFP per frame, ours (Guo-Hall) beside Zhang-Suen and scikit-image (vfp_cost.py)."""
    import vfp_cost

    return vfp_cost.measure(settings["repeats"])


def section_logging(settings: dict, out_dir: Path) -> dict:
    import logging_overhead

    rows = []
    for n in settings["num_points"]:
        rows.append(logging_overhead.measure("L1", n, settings["repeats"]))
        log(
            f"logging N={n}: timed {100 * rows[-1]['overhead_direct']['median']:.1f} %, "
            f"difference {100 * rows[-1]['overhead']['median']:+.1f} %"
        )
    return {"scenario": "L1", "rows": rows}


def section_throughput(settings: dict, out_dir: Path) -> dict:
    import throughput

    return throughput.measure(settings["repeats"], workers=2)


# ----------------------------------------------------------------------------------------------
# Targets, profiles and plans.


def evaluate_targets(results: dict) -> dict:
    targets = {}
    ic = results.get("iteration_cost")
    plant = results.get("plant_equilibrium")
    if plant:
        ratio = plant["methods"]["lbfgsb_fd"]["over_closed_loop_iteration"]
        tight = plant["methods"]["lbfgsb_fd_tight"]["over_closed_loop_iteration"]
        targets["iteration_vs_fminunc"] = {
            "measured": f"{ratio:.0f}x (tight-tolerance L-BFGS-B: {tight:.0f}x)",
            "value": ratio,
            "status": "met" if ratio >= 200 else "missed",
        }
    if ic:
        row = next(r for r in ic["rows"][ic["scenarios"][0]] if r["num_points"] == 10)
        value = row["total"]["median"]
        status = "met" if value <= 1e-3 else ("borderline" if value <= 1.2e-3 else "missed")
        targets["iteration_time"] = {
            "measured": f"{fmt(row['total'], 1e6)} us ({ic['scenarios'][0]}, N = 10)",
            "value": value,
            "status": status,
        }
        fits = ic["growth"][ic["scenarios"][0]]
        exponent = fits["total"]["exponent_n_ge_40"]
        stage_max = max(
            (fits[s]["exponent_n_ge_40"], s)
            for s in ("plant_equilibrium", "ocp_solve", "diagram_overhead")
            if fits[s]["exponent_n_ge_40"] is not None
        )
        targets["growth"] = {
            "measured": f"N^{fits['total']['exponent_all']:.2f} over N = 8-200, "
            f"N^{exponent:.2f} over N = 40-200 (steepest stage: {stage_max[1]} "
            f"N^{stage_max[0]:.2f})",
            "value": exponent,
            "status": "met" if exponent <= 1.1 and stage_max[0] <= 1.2 else "missed",
        }
    ocp = results.get("ocp_latency")
    if ocp:
        shipped = ocp["by_num_points"][10]["candidates"]["clarabel_socp_inplace"]
        wall, cpu = shipped["p99"]["median"], shipped["cpu_p99"]["median"]
        if wall < 1e-3:
            status = "met"
        elif cpu < 1e-3:
            status = "met on CPU time; wall p99 missed under load (preemption)"
        else:
            status = "missed"
        targets["ocp_p99"] = {
            "measured": f"wall {fmt(shipped['p99'], 1e6)} us, thread CPU time "
            f"{fmt(shipped['cpu_p99'], 1e6)} us (p50 wall {fmt(shipped['p50'], 1e6)} us); "
            f"calls over 1 ms: {shipped['calls_over_1ms_wall']} wall, "
            f"{shipped['calls_over_1ms_cpu']} CPU, of {shipped['calls']} "
            f"({shipped['preempted_calls']} preempted)",
            "value": wall,
            "status": status,
        }
    logging = results.get("logging")
    if logging:
        rows = logging["rows"]
        worst = max(rows, key=lambda r: r["overhead_direct"]["median"])
        first = rows[0]
        targets["logging"] = {
            "measured": f"{fmt(first['overhead_direct'], 100, '.0f')} % at N = "
            f"{first['num_points']} (timed logger; with-without difference "
            f"{fmt(first['overhead'], 100, '+.0f', spread=False)} %), worst "
            f"{fmt(worst['overhead_direct'], 100, '.0f', spread=False)} % at N = "
            f"{worst['num_points']}",
            "value": worst["overhead_direct"]["median"],
            "status": "met" if worst["overhead_direct"]["median"] < 0.10 else "missed",
        }
    vfp = results.get("vfp")
    if vfp:
        ours = vfp["640x480"]["guo_hall"]["ms"]["total"][0]
        speedup = vfp["640x480"]["skimage"]["ms"]["total"][0] / ours
        targets["vfp_speedup"] = {
            "measured": f"{speedup:.2f}x ({ours:.2f} ms vs "
            f"{vfp['640x480']['skimage']['ms']['total'][0]:.2f} ms a frame)",
            "value": speedup,
            "status": "met" if speedup >= 3 else "missed",
        }
        targets["vfp_rate"] = {
            "measured": f"{1e3 / ours:.0f} frames/s (median {ours:.2f} ms)",
            "value": 1e3 / ours,
            "status": "met" if 1e3 / ours > 200 else "missed",
        }
    for key, target in targets.items():
        target["target"] = TARGETS[key]
    return targets


def _closed_loop(num_points: int, runs: int = 3, log_path=None):
    from dlo_drake.simulation import run

    scenario = load("L1", num_points)
    run(scenario, name="L1")

    def work():
        for _ in range(runs):
            run(scenario, name="L1", log_path=log_path)

    return work


def profiles_for_misses(targets: dict) -> dict:
    """cProfile top entries of the code behind each missed target."""
    import tempfile

    out = {}
    missed = {key for key, t in targets.items() if t["status"] != "met"}
    if missed & {"iteration_vs_fminunc", "iteration_time"}:
        out["closed_loop_N10"] = profile(_closed_loop(10))
    if "growth" in missed:
        out["closed_loop_N200"] = profile(_closed_loop(200, runs=1))
    if "logging" in missed:
        with tempfile.TemporaryDirectory() as directory:
            out["closed_loop_N10_with_log"] = profile(
                _closed_loop(10, log_path=Path(directory) / "run.mcap"),
                focus=("io/mcap_", "mcap/", "metrics.py", "json/"),
            )
    if "ocp_p99" in missed:
        import ocp_latency

        inputs = ocp_latency.controller_inputs("L1", 10)
        problem = ocp_latency.ShapeControlProblem(10, inputs["step_bounds"])

        def solve_all():
            for _ in range(5):
                for tick in inputs["ticks"]:
                    problem.solve(*tick)

        out["ocp_N10"] = profile(solve_all)
    if missed & {"vfp_speedup", "vfp_rate"}:
        import vfp_cost

        out["vfp_640x480"] = profile(lambda: vfp_cost.run("640x480", 5), focus=("perception/vfp",))
    return out


# ----------------------------------------------------------------------------------------------
# Report.


def us(summary: dict) -> str:
    return fmt(summary, 1e6, ".0f")


def environment() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    import scipy

    try:
        casadi_version = version("casadi")
    except PackageNotFoundError:
        casadi_version = "not installed"

    def git(*args):
        try:
            return subprocess.run(
                ["git", *args], capture_output=True, text=True, cwd=ROOT, check=False
            )
        except OSError:
            return None

    head = git("rev-parse", "--short", "HEAD")
    dirty = git("diff", "--quiet", "HEAD", "--", "dlo_drake")
    return {
        "python": platform.python_version(),
        "drake": version("drake"),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "casadi": casadi_version,
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "git_head": head.stdout.strip() if head else None,
        "package_modified_since_head": (dirty.returncode == 1) if dirty else None,
    }


def markdown(results: dict) -> str:
    meta = results["meta"]
    lines = [
        "# Benchmark results",
        "",
        f"Mode **{meta['mode']}**, {meta['started']}, {meta['duration_s']:.0f} s in all. "
        f"Python {meta['environment']['python']}, Drake {meta['environment']['drake']}, "
        f"numpy {meta['environment']['numpy']}, scipy {meta['environment']['scipy']}, "
        f"CasADi {meta['environment']['casadi']}; {meta['environment']['cpus']} cores, "
        f"OPENBLAS_NUM_THREADS={meta['environment']['OPENBLAS_NUM_THREADS']}; "
        f"git {meta['environment']['git_head']}"
        + (
            " (package sources modified since)"
            if meta["environment"]["package_modified_since_head"]
            else ""
        )
        + ".",
        f"Load average (1 min) {meta['load_start'][0]:.1f} at the start, "
        f"{meta['load_end'][0]:.1f} at the end: the machine is shared, so absolute times are "
        "noisy; ratios are measured side by side (interleaved) in this run.",
        "",
        "Figures: median, then (lo-hi) = p10-p90 over samples when there are at least 10, "
        "else min-max over repeats. Times in us unless stated.",
        "",
    ]
    targets = results.get("targets", {})
    if targets:
        lines += ["## Targets", "", "| target | measured | status |", "|---|---|---|"]
        for t in targets.values():
            status = t["status"] if t["status"] == "met" else f"**{t['status']}**"
            lines.append(f"| {t['target']} | {t['measured']} | {status} |")
        lines.append("")
    lines += _md_iteration_cost(results.get("iteration_cost"))
    lines += _md_ocp(results.get("ocp_latency"))
    lines += _md_plant(results.get("plant_equilibrium"), results.get("blas_threads"))
    lines += _md_vfp(results.get("vfp"))
    lines += _md_logging(results.get("logging"))
    lines += _md_throughput(results.get("throughput"))
    lines += _md_misses(results)
    return "\n".join(lines) + "\n"


def _md_iteration_cost(ic) -> list[str]:
    if not ic:
        return []
    stages = ["plant_equilibrium", "ocp_solve", "jacobian", "jacobian_correction"]
    stages += ["planner_scheme", "diagram_overhead"]
    lines = [
        "## 1. Closed-loop iteration cost versus N",
        "",
        "Per control iteration (us): the total of an untimed run, and its breakdown by stage "
        f"from a timed run beside it; {ic['repeats']} repeats each (min-max).",
        "",
        "| scenario | N | iterations (outcome) | total | "
        + " | ".join(s.replace("_", " ") for s in stages)
        + " |",
        "|" + "---|" * (4 + len(stages)),
    ]
    for name, rows in ic["rows"].items():
        for r in rows:
            cells = [us(r["total"])] + [fmt(r[s], 1e6, ".0f", spread=False) for s in stages]
            lines.append(
                f"| {name} | {r['num_points']} | {r['iterations']} ({r['outcome']}) | "
                + " | ".join(cells)
                + " |"
            )
    lines.append("")
    for name, fit in ic["growth"].items():
        stage_fits = ", ".join(
            f"{s.replace('_', ' ')} N^{fit[s]['exponent_n_ge_40']:.2f}"
            for s in ["plant_equilibrium", "ocp_solve", "planner_scheme", "diagram_overhead"]
            if fit[s]["exponent_n_ge_40"] is not None
        )
        lines.append(
            f"- {name}: total ~ N^{fit['total']['exponent_all']:.2f} over N = 8-200, "
            f"N^{fit['total']['exponent_n_ge_40']:.2f} over N = 40-200; affine fit "
            f"{fit['affine_total']['fixed_s'] * 1e6:.0f} us + "
            f"{fit['affine_total']['per_point_s'] * 1e6:.1f} us per point. "
            f"Over N = 40-200: {stage_fits}."
        )
    check = ic["shape_fit"]
    if check["failures"]:
        lines.append(f"- Shape check: **{len(check['failures'])} shapes do not fit**:")
        lines += [f"  - {f}" for f in check["failures"][:20]]
    else:
        lines.append(
            f"- Shape check: every family ({', '.join(check['families'])}) at L = "
            f"{', '.join(str(x) for x in check['lengths_m'])} m, and all "
            f"{len(check['scenarios'])} scenarios of diagrams/mass_spring.yaml, fit N = "
            f"{', '.join(str(n) for n in check['num_points'])} points (the curves are long "
            "enough: shapes.py continues each family's curve by 5% past its nominal end)."
        )
    lines += ["", f"![iteration cost]({ic['plot']})", ""]
    return lines


def _md_ocp(ocp) -> list[str]:
    if not ocp:
        return []
    lines = [
        "## 2. OCP latency",
        "",
        f"Inputs: the (points, target, Jacobian) of {_every(ocp['stride'])} of a closed-loop "
        f"run of {ocp['scenario']} (diminishing-rigidity Jacobian from the recorded points and "
        "poses; the online Broyden correction is left out: it changes coefficients only). "
        "A latency is one whole call: coefficient update or build, solve, step. p50 and p99 "
        "over the ticks of each pass, then median (min-max) over passes; `p99 CPU` is the p99 "
        "of the calls' thread CPU time, which leaves out preemption by other processes (the "
        "~4 ms spikes of the wall-time tail on this shared machine come with an involuntary "
        "context switch; `preempted` counts those calls). `/shipped` is the "
        "ratio of p50s to the shipped Clarabel SOCP updated in place, `/in place` that of the "
        "rebuilt variant to its in-place one. Agreement: against the reference of the same "
        "cost (Clarabel in place), over the ticks where both succeeded: largest |dr| "
        "difference, and the largest objective excess (objective evaluated at each "
        "solver's step: m for the sum of norms, m^2 for the squared cost).",
        "",
        "| N | candidate | built | p50 | p99 | p99 CPU | preempted | /shipped | /in place | "
        "failed | max dr dev (m / rad) | max objective excess (abs / rel) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, block in ocp["by_num_points"].items():
        for name, row in block["candidates"].items():
            ratio = row.get("p50_over_shipped")
            rebuilt = row.get("p50_over_inplace")
            agreement = (
                f"{row['max_step_deviation_m']:.1e} / {row['max_step_deviation_rad']:.1e}"
                if "max_step_deviation_m" in row
                else "n/a"
            )
            excess = (
                f"{row['max_objective_excess']:.1e} / {row['max_objective_excess_relative']:.1e}"
                if "max_objective_excess" in row
                else "n/a"
            )
            lines.append(
                f"| {n} | {name} | {row['built']} | {us(row['p50'])} | {us(row['p99'])} | "
                f"{us(row['cpu_p99'])} | {row['preempted_calls']}/{row['calls']} | "
                f"{fmt(ratio, 1, '.2f', spread=False) if ratio else ''} | "
                f"{fmt(rebuilt, 1, '.2f', spread=False) if rebuilt else ''} | "
                f"{row['failures']}/{block['ticks']} | {agreement} | {excess} |"
            )
    lines += [
        "",
        "Mean objective over the run (sum of norms, m): "
        + ", ".join(
            f"N = {n}: {block['candidates']['clarabel_socp_inplace']['mean_objective']:.5f}"
            for n, block in ocp["by_num_points"].items()
            if "mean_objective" in block["candidates"].get("clarabel_socp_inplace", {})
        )
        + ". CasADi: IPOPT is the authors' hardware stack (ROS + CasADi); "
        "`casadi_ipopt_smoothed` uses the smoothed norm sqrt(r^T r + eps^2), eps = 1e-7 m "
        "(value moved by at most N eps), `casadi_ipopt_epigraph` the smooth constraints "
        "t_n^2 >= r_n^T r_n, t_n >= 0 (degenerate where r_n = 0).",
        "",
    ]
    return lines


def _every(stride: int) -> str:
    return "every tick" if stride == 1 else f"every {stride}th tick"


def _md_plant(plant, blas) -> list[str]:
    if not plant:
        return []
    lines = [
        "## 3. Plant equilibrium",
        "",
        f"{plant['steps']} gripper motions of a closed-loop run of {plant['scenario']} at N = "
        f"{plant['num_points']}, every method warm-started from the same previous equilibrium; "
        f"{plant['repeats']} passes (each step's time is its median over passes), then median "
        "(p10-p90) over the steps. Energies against ours (relative), points against ours (max "
        "abs). Ours replays the closed loop's own shapes to "
        f"{plant['replay_max_deviation_m']:.1e} m.",
        "",
        "| method | steps | per solve (us) | / ours | / closed-loop iteration | energy rel. "
        "diff (min / max) | max point dev (m) | notes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in plant["methods"].items():
        if name == "ours":
            lines.append(f"| ours | {row['steps']} | {us(row['per_solve'])} | 1 | | 0 | 0 | |")
            continue
        if "iterations" in row:
            notes = (
                f"{fmt(row['iterations'], spread=False)} iterations, "
                f"{fmt(row['energy_evaluations'], spread=False)} energy evaluations"
            )
        else:
            notes = f"solve only {us(row['solve_only'])} us; {row['failures']} failed"
        lines.append(
            f"| {name} | {row['steps']} | {us(row['per_solve'])} | "
            f"{fmt(row['over_ours'], 1, '.0f')} | {row['over_closed_loop_iteration']:.0f} | "
            f"{row['energy_relative_difference_min']:.1e} / "
            f"{row['energy_relative_difference_max']:.1e} | "
            f"{row['max_point_deviation_m']:.1e} | {notes} |"
        )
    lines += [
        "",
        f"Closed-loop iteration measured between the passes (same scenario, no log): "
        f"{us(plant['closed_loop_iteration'])} us.",
        "",
    ]
    if blas and "skipped" not in blas:
        lines += [
            "BLAS threads (fresh subprocesses, OpenBLAS default threads vs one, "
            f"{blas['pairs']} pairs): fminunc-style solve "
            f"{fmt(blas['default']['lbfgsb_fd_solve_s'], 1e3, '.1f')} ms vs "
            f"{fmt(blas['1']['lbfgsb_fd_solve_s'], 1e3, '.1f')} ms "
            f"({blas['lbfgsb_fd_solve_s_default_over_1']:.1f}x); closed-loop iteration "
            f"{us(blas['default']['closed_loop_iteration_s'])} us vs "
            f"{us(blas['1']['closed_loop_iteration_s'])} us "
            f"({blas['closed_loop_iteration_s_default_over_1']:.2f}x). The figures above use "
            "one thread, the fair setting for the baselines.",
            "",
        ]
    return lines


def _md_vfp(vfp) -> list[str]:
    lines = ["## 4. VFP per frame", ""]
    if not vfp:
        return [*lines, "Not run.", ""]
    lines += [
        f"`vfp_cost.py`: 8 synthetic frames per size (U, S, L, M; clean and noise sigma 5; "
        "busy: with a light gradient, a shadow band, the table's dark edge and two blobs), "
        f"{vfp['repeats']} calls each; OpenCV {vfp['opencv']}, {vfp['threads']} threads. "
        "ms per frame, median / p99; point error against the rendered truth in px.",
        "",
        "| size | pipeline | total | marker | segmentation | thinning | path | sampling "
        "| frames/s | / skimage | error mean / max px |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    stages = ("total", "marker", "segmentation", "thinning", "path", "sampling")
    for size in (size for size in ("640x480", "1280x720", "640x480_busy") if size in vfp):
        skimage = vfp[size]["skimage"]["ms"]["total"][0]
        for pipeline, row in vfp[size].items():
            cells = [f"{row['ms'][s][0]:.2f} / {row['ms'][s][1]:.2f}" for s in stages]
            total = row["ms"]["total"][0]
            lines.append(
                f"| {size} | {pipeline} | " + " | ".join(cells) + f" | {1e3 / total:.0f} | "
                f"{skimage / total:.2f}x | {row['error_px'][0]:.2f} / {row['error_px'][1]:.2f} |"
            )
    return [*lines, ""]


def _md_logging(logging) -> list[str]:
    if not logging:
        return []
    lines = [
        "## 5. Logging overhead",
        "",
        f"{logging['scenario']} with and without the MCAP log. Difference: alternating runs, "
        "overhead = ratio of each pair - 1 (noisy on a loaded machine). Timed: the logger's "
        "publish callback timed inside the loop of a third run, overhead = its time over the "
        "rest of that run's loop (the figure the target is judged on), and its time per sample.",
        "",
        "| N | without log (us/it) | with log (us/it) | difference overhead | timed overhead | "
        "logger per sample (us) | log size (kB/it) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in logging["rows"]:
        lines.append(
            f"| {r['num_points']} | {us(r['without_log'])} | {us(r['with_log'])} | "
            f"{fmt(r['overhead'], 100, '+.1f')} % | {fmt(r['overhead_direct'], 100, '.1f')} % | "
            f"{us(r['logger_per_sample_direct'])} | {r['log_bytes_per_iteration'] / 1e3:.1f} |"
        )
    return [*lines, ""]


def _md_throughput(tp) -> list[str]:
    if not tp:
        return []
    lines = [
        "## 6. Throughput",
        "",
        f"All {len(tp['scenarios'])} scenarios of diagrams/mass_spring.yaml (N = 10, "
        f"{tp['iterations_per_pass']} control iterations a pass), whole `run` calls, "
        f"{tp['repeats']} alternating passes; pool of {tp['workers']} processes, started and "
        f"warmed before timing (start-up {tp['pool_startup_s']:.1f} s).",
        "",
        "| | wall per pass (s) | control iterations / s | scenarios / min |",
        "|---|---|---|---|",
    ]
    for key in ("serial", "pool"):
        row = tp[key]
        lines.append(
            f"| {key} | {fmt(row['wall_s'], 1, '.2f')} | {fmt(row['iterations_per_s'])} | "
            f"{fmt(row['scenarios_per_min'])} |"
        )
    lines += ["", f"Pool speed-up (serial wall / pool wall): {fmt(tp['speedup'], 1, '.2f')}.", ""]
    return lines


def _md_misses(results: dict) -> list[str]:
    targets = results.get("targets", {})
    missed = [k for k, t in targets.items() if t["status"] != "met"]
    if not missed:
        return []
    lines = ["## Missed targets: profiles and plan", ""]
    ic = results.get("iteration_cost")
    plant = results.get("plant_equilibrium")
    if ic and plant and set(missed) & {"iteration_vs_fminunc", "iteration_time"}:
        row = next(r for r in ic["rows"][ic["scenarios"][0]] if r["num_points"] == 10)
        fminunc = plant["methods"]["lbfgsb_fd"]["per_solve"]["median"]
        budget = fminunc / 200
        total = row["total"]["median"]
        parts = ", ".join(
            f"{s.replace('_', ' ')} {row[s]['median'] * 1e6:.0f}"
            for s in (
                "plant_equilibrium",
                "ocp_solve",
                "jacobian",
                "jacobian_correction",
                "planner_scheme",
                "diagram_overhead",
            )
        )
        lines += [
            f"- Iteration at N = 10: {total * 1e6:.0f} us ({parts} us). The 200x target needs "
            f"<= {budget * 1e6:.0f} us (fminunc-style solve {fminunc * 1e3:.1f} ms / 200), a "
            f'{total / budget:.1f}x cut. Plan in benchmarks/README.md ("Plan for the missed '
            'targets").',
        ]
    for key in missed:
        if key in ("logging", "ocp_p99", "growth"):
            lines.append(f"- {targets[key]['target']}: {targets[key]['measured']}.")
    lines.append("")
    for name, prof in results.get("profiles", {}).items():
        lines += [
            f"cProfile `{name}` (total {prof['total_s']:.2f} s, profiler overhead included), top "
            "entries by own time:",
            "",
            "| own (s) | share | calls | function |",
            "|---|---|---|---|",
        ]
        for entry in prof["top"]:
            lines.append(
                f"| {entry['own_s']:.3f} | {100 * entry['own_share']:.0f} % | {entry['calls']} | "
                f"`{entry['function']}` |"
            )
        lines.append("")
        if "focus" in prof:
            lines += [
                f"Entries of {', '.join(prof['focus']['paths'])} by cumulative time:",
                "",
                "| cumulative (s) | share | calls | function |",
                "|---|---|---|---|",
            ]
            for entry in prof["focus"]["top"]:
                lines.append(
                    f"| {entry['cumulative_s']:.3f} | {100 * entry['cumulative_share']:.0f} % | "
                    f"{entry['calls']} | `{entry['function']}` |"
                )
            lines.append("")
    return lines


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        return float(value) if math.isfinite(value) else None
    return value


def _int_keys(value):
    """JSON's string keys back to the ints the sections use (e.g. by_num_points[10])."""
    if isinstance(value, dict):
        return {int(k) if k.isdigit() else k: _int_keys(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_int_keys(v) for v in value]
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 1-2 minute version")
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=SECTIONS)
    parser.add_argument("--out-dir", type=Path, default=HERE)
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the other sections of OUT_DIR/results.json (rerun only --only)",
    )
    args = parser.parse_args()
    mode = "quick" if args.quick else "full"
    settings = SETTINGS[mode]
    args.out_dir.mkdir(parents=True, exist_ok=True)
    started = time.time()
    load_start = os.getloadavg()
    results = {"meta": {"mode": mode, "settings": {k: settings[k] for k in args.only}}}
    previous = args.out_dir / "results.json"
    if args.merge and previous.is_file():
        kept = _int_keys(json.loads(previous.read_text()))
        results = {k: v for k, v in kept.items() if k in SECTIONS and k not in args.only}
        results["meta"] = kept["meta"]
        results["meta"]["settings"].update({k: settings[k] for k in args.only})
        results["meta"].setdefault("merged", []).append({"sections": args.only, "mode": mode})
    functions = {name: globals()[f"section_{name}"] for name in SECTIONS}
    for name in args.only:
        log(f"section {name} ({mode})")
        section_start = time.perf_counter()
        results[name] = functions[name](settings[name], args.out_dir)
        results[name]["section_wall_s"] = time.perf_counter() - section_start
        log(f"section {name} done in {results[name]['section_wall_s']:.0f} s")
    results["targets"] = evaluate_targets(results)
    log("profiles for missed targets")
    results["profiles"] = profiles_for_misses(results["targets"])
    run_info = {
        "started": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started)),
        "duration_s": time.time() - started,
        "load_start": load_start,
        "load_end": os.getloadavg(),
        "environment": environment(),
    }
    if "merged" in results["meta"]:  # This run redid some sections of an earlier one.
        results["meta"]["merged"][-1].update(run_info)
    else:
        results["meta"].update(run_info)
    results = _jsonable(results)
    (args.out_dir / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (args.out_dir / "results.md").write_text(markdown(results))
    log(f"wrote {args.out_dir / 'results.json'} and results.md in {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
