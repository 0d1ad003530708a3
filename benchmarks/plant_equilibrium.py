"""Plant equilibrium per gripper motion: ours (banded Newton, analytic derivatives, tangent
predictor) against what one would write first.

- `lbfgsb_fd`: scipy `minimize(method="L-BFGS-B")` on the energy alone, gradients by finite
  differences (scipy's default for `jac=None`), default tolerances: a straightforward port of
  the authors' MATLAB `fminunc` prototype (energy only, no analytic gradient).
- `lbfgsb_fd_tight`: the same with its tolerances tightened (ftol 1e-15, gtol 1e-8, 20
  corrections) so that it reaches the same energy as ours.
- `drake_snopt`, `drake_ipopt`: the energy written as a Drake symbolic `Expression` of the free
  coordinates (the clamped points as constants), `MathematicalProgram.AddCost`, solved by SNOPT
  (what `pydrake.solvers.Solve` picks for this program) or IPOPT, the program built for each
  solve as a first try would. Their gradients come from Drake's automatic differentiation of
  the expression; both solvers then build a quasi-Newton Hessian.

Inputs: the gripper poses of every tick of a real closed-loop run. At each step every method
starts from the same guess, our previous equilibrium (ours keeps its own chain, which is the same
to round-off, so that its tangent predictor works as in the loop); the baselines get the guess
with its four clamped points moved to the new poses. Methods are called in turn at each step, so
they see the same machine load. Each step's time is the median over repeats; the figures are the
median and p10-p90 over the steps. Energies are compared with `MassSpringModel.energy`.

The figure for the targets, one closed-loop iteration against one fminunc-style solve, is
measured here too: between passes the same scenario runs closed loop (no logging).

    .venv/bin/python benchmarks/plant_equilibrium.py [--num-points 10] [--repeats 2]
    .venv/bin/python benchmarks/plant_equilibrium.py --probe   # one JSON line, for run.py
"""

import argparse
import itertools
import json
import os
import time

import numpy as np
from common import log, recorded_run, summarize
from scipy.optimize import minimize

from dlo_drake.plants.mass_spring import MassSpringModel, clamp_points


def _energy_function(params):
    """E(c) in plain vectorized numpy, as a port of the prototype would write it."""
    ks, kb, ls = params.ks, params.kb, params.segment_length

    def energy(c):
        e = c[1:] - c[:-1]
        length = np.sqrt(e[:, 0] ** 2 + e[:, 1] ** 2)
        cross = e[:-1, 0] * e[1:, 1] - e[:-1, 1] * e[1:, 0]
        dot = e[:-1, 0] * e[1:, 0] + e[:-1, 1] * e[1:, 1]
        gamma = np.arctan2(cross, dot)
        return 0.5 * ks * np.sum((length - ls) ** 2) + 0.5 * kb * np.sum(gamma**2)

    return energy


def _clamped_guess(guess, poses, params):
    c = np.array(guess, dtype=float)
    c[[0, 1, -2, -1]] = clamp_points(poses, params.segment_length)
    return c


class Lbfgsb:
    def __init__(self, params, **options):
        self.params = params
        self.options = options
        self.energy = _energy_function(params)

    def __call__(self, poses, guess):
        c = _clamped_guess(guess, poses, self.params)
        free = c[2:-2]

        def objective(x):
            free[...] = x.reshape(-1, 2)
            return self.energy(c)

        result = minimize(
            objective, free.reshape(-1).copy(), method="L-BFGS-B", options=self.options
        )
        free[...] = result.x.reshape(-1, 2)
        return c, {"iterations": int(result.nit), "evaluations": int(result.nfev)}


class DrakeSymbolic:
    """The energy as a symbolic Expression in a MathematicalProgram built for each solve."""

    def __init__(self, params, solver: str):
        from pydrake.solvers import IpoptSolver, SnoptSolver

        self.params = params
        self.solver = {"snopt": SnoptSolver, "ipopt": IpoptSolver}[solver]()

    def __call__(self, poses, guess):
        import pydrake.symbolic as sym
        from pydrake.solvers import MathematicalProgram

        params = self.params
        n, ls = params.num_points, params.segment_length
        start = time.perf_counter()
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(2 * (n - 4), "x")
        clamp = clamp_points(poses, ls)
        points = [clamp[0], clamp[1]]
        points += [(x[2 * i], x[2 * i + 1]) for i in range(n - 4)]
        points += [clamp[2], clamp[3]]
        segments = [
            (points[i + 1][0] - points[i][0], points[i + 1][1] - points[i][1]) for i in range(n - 1)
        ]
        energy = 0.0
        for ex, ey in segments:
            energy += 0.5 * params.ks * (sym.sqrt(ex * ex + ey * ey) - ls) ** 2
        for (ax, ay), (bx, by) in itertools.pairwise(segments):
            energy += 0.5 * params.kb * sym.atan2(ax * by - ay * bx, ax * bx + ay * by) ** 2
        prog.AddCost(energy)
        prog.SetInitialGuess(x, np.asarray(guess)[2:-2].reshape(-1))
        built = time.perf_counter()
        result = self.solver.Solve(prog)
        solved = time.perf_counter()
        c = _clamped_guess(guess, poses, params)
        c[2:-2] = result.GetSolution(x).reshape(-1, 2)
        return c, {
            "success": bool(result.is_success()),
            "build_s": built - start,
            "solve_s": solved - built,
        }


def sequence(scenario: str, num_points: int):
    """The poses of every tick of a closed-loop run, the settled start and the run's shapes."""
    loaded, result = recorded_run(scenario, num_points)
    record = result.record
    return {
        "scenario": loaded,
        "params": loaded.dlo_params(),
        "poses": np.asarray(record.gripper_poses, dtype=float),
        "points": np.asarray(record.points, dtype=float),
        "settled": np.asarray(result.summary.settled_initial_points, dtype=float),
    }


def closed_loop_iteration(scenario) -> float:
    """Wall time per control iteration of one closed-loop run of the scenario, s."""
    from dlo_drake.simulation import run

    summary = run(scenario, name="plant-benchmark").summary
    return summary.wall_time_s / max(summary.iterations, 1)


def measure(
    scenario_name: str,
    num_points: int,
    repeats: int,
    max_steps: int | None = None,
    ipopt_stride: int = 8,
) -> dict:
    data = sequence(scenario_name, num_points)
    params = data["params"]
    steps = range(1, len(data["poses"]))
    if max_steps is not None:
        steps = list(steps)[:max_steps]
    steps = list(steps)
    methods = {
        "lbfgsb_fd": Lbfgsb(params),
        "lbfgsb_fd_tight": Lbfgsb(params, ftol=1e-15, gtol=1e-8, maxcor=20),
        "drake_snopt": DrakeSymbolic(params, "snopt"),
        "drake_ipopt": DrakeSymbolic(params, "ipopt"),
    }
    ipopt_steps = set(steps[::ipopt_stride])
    times = {name: {k: [] for k in steps} for name in ["ours", *methods]}
    solve_only = {name: {k: [] for k in steps} for name in ("drake_snopt", "drake_ipopt")}
    energies = {name: {} for name in ["ours", *methods]}
    deviations = {name: {} for name in methods}
    info = {name: {} for name in methods}
    loop_iteration = []
    replay_deviation = 0.0
    for repeat in range(repeats):
        loop_iteration.append(closed_loop_iteration(data["scenario"]))
        model = MassSpringModel(params, max_iterations=1000)
        previous = data["settled"].copy()
        for k in steps:
            start = time.perf_counter()
            ours = model.solve_equilibrium(data["poses"][k], previous)
            times["ours"][k].append(time.perf_counter() - start)
            guess = previous
            previous = ours.points
            if repeat == 0:
                energies["ours"][k] = ours.energy
                if k < len(data["points"]):
                    deviation = float(np.max(np.abs(ours.points - data["points"][k])))
                    replay_deviation = max(replay_deviation, deviation)
            for name, method in methods.items():
                if name == "drake_ipopt" and (k not in ipopt_steps or repeat > 0):
                    continue
                start = time.perf_counter()
                points, details = method(data["poses"][k], guess)
                times[name][k].append(time.perf_counter() - start)
                if name in solve_only:
                    solve_only[name][k].append(details["solve_s"])
                if repeat == 0:
                    energies[name][k] = model.energy(points)
                    deviations[name][k] = float(np.max(np.abs(points - ours.points)))
                    info[name][k] = details
        loop_iteration.append(closed_loop_iteration(data["scenario"]))
    per_step = {
        name: {k: float(np.median(v)) for k, v in by_step.items() if v}
        for name, by_step in times.items()
    }
    out = {
        "scenario": scenario_name,
        "num_points": num_points,
        "steps": len(steps),
        "repeats": repeats,
        "replay_max_deviation_m": replay_deviation,
        "closed_loop_iteration": summarize(loop_iteration),
        "methods": {},
    }
    for name in ["ours", *methods]:
        ks = sorted(per_step[name])
        row = {"steps": len(ks), "per_solve": summarize(per_step[name][k] for k in ks)}
        if name != "ours":
            row["over_ours"] = summarize(per_step[name][k] / per_step["ours"][k] for k in ks)
            row["over_closed_loop_iteration"] = (
                row["per_solve"]["median"] / out["closed_loop_iteration"]["median"]
            )
            relative = [(energies[name][k] - energies["ours"][k]) / energies["ours"][k] for k in ks]
            row["energy_relative_difference_max"] = float(max(relative))
            row["energy_relative_difference_min"] = float(min(relative))
            row["max_point_deviation_m"] = float(max(deviations[name][k] for k in ks))
            if name.startswith("lbfgsb"):
                row["iterations"] = summarize(info[name][k]["iterations"] for k in ks)
                row["energy_evaluations"] = summarize(info[name][k]["evaluations"] for k in ks)
            else:
                row["failures"] = sum(not info[name][k]["success"] for k in ks)
                row["solve_only"] = summarize(
                    float(np.median(solve_only[name][k])) for k in ks if solve_only[name][k]
                )
        out["methods"][name] = row
    return out


def probe(num_points: int = 10, steps: int = 8) -> dict:
    """A short measurement for comparing BLAS thread settings in a subprocess: fminunc-style
    solves on the first steps of L1 and one closed-loop iteration."""
    data = sequence("L1", num_points)
    method = Lbfgsb(data["params"])
    model = MassSpringModel(data["params"], max_iterations=1000)
    previous = data["settled"].copy()
    solve = []
    for k in range(1, 1 + steps):
        start = time.perf_counter()
        method(data["poses"][k], previous)
        solve.append(time.perf_counter() - start)
        previous = model.solve_equilibrium(data["poses"][k], previous).points
    loop = [closed_loop_iteration(data["scenario"]) for _ in range(3)]
    return {
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "lbfgsb_fd_solve_s": float(np.median(solve)),
        "closed_loop_iteration_s": float(np.median(loop)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-points", type=int, default=10)
    parser.add_argument("--scenario", default="L1")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--ipopt-stride", type=int, default=8)
    parser.add_argument("--probe", action="store_true", help="print one probe() JSON line")
    args = parser.parse_args()
    if args.probe:
        print(json.dumps(probe()))
        return
    result = measure(
        args.scenario, args.num_points, args.repeats, args.max_steps, args.ipopt_stride
    )
    print(json.dumps(result, indent=2))
    log("done")


if __name__ == "__main__":
    main()
