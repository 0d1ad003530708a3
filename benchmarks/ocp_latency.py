"""OCP latency: the shipped program (built once, updated in place) against rebuilding it every
iteration, with Clarabel, SCS and OSQP, side by side with the same problem in CasADi + IPOPT
(the authors' hardware stack).

Inputs are realistic: the (points, target, Jacobian) of every tick of a real closed-loop run
(the Jacobian recomputed from the recorded points and gripper poses; the online Broyden
correction is left out). Each repeat passes over every tick and, at each tick, calls every
candidate in turn (the order rotates from tick to tick), so that all see the same inputs and the
same machine load. A call's latency is its whole wall time, from the inputs to the clipped step:
coefficient updates (or the build) plus the solve. Its thread CPU time is measured too, and
whether the thread was preempted during the call (an involuntary context switch): on a shared
machine the wall-time tail holds the time slices the scheduler gave other processes (~4 ms each
here), which the CPU time leaves out.

CasADi variants (sum of norms, in mm so that IPOPT's tolerances act at a sensible scale):
- `casadi_ipopt_smoothed`: objective sum_n sqrt(r_n^T r_n + eps^2), eps = 1e-7 m, box bounds on
  dr; built once as a parametric `nlpsol` (parameters: the error and the Jacobian). The
  smoothing moves the optimal value by at most N eps.
- `casadi_ipopt_opti_rebuilt`: the same, written with `casadi.Opti` and rebuilt every
  iteration, as a ROS node calling Opti per control tick would.
- `casadi_ipopt_epigraph`: t_n >= ||r_n|| as the smooth constraints t_n^2 >= r_n^T r_n,
  t_n >= 0, objective sum t_n; built once. Its constraint gradients vanish where r_n = 0, which a
  sum-of-norms optimum often has: IPOPT then stops at points that are not optimal.

    .venv/bin/python benchmarks/ocp_latency.py [--num-points 10 40] [--repeats 3]
"""

import argparse
import json
import resource
import time

import numpy as np
from common import controller_inputs, log, quiet_stdout, summarize

from dlo_drake.control.ocp import ShapeControlProblem

EPS = 1e-7  # m, smoothing of the norm in the CasADi formulation.
MM = 1e3  # CasADi works in mm.


class DrakeInPlace:
    """The shipped formulation: built once, coefficients updated in place every iteration."""

    built = "once, updated in place"

    def __init__(self, num_points, bounds, cost, solver):
        self.problem = ShapeControlProblem(num_points, bounds, cost, solver)

    def __call__(self, points, target, jacobian):
        solution = self.problem.solve(points, target, jacobian)
        return solution.step, solution.success


class DrakeRebuilt:
    """The same program built again (MathematicalProgram, constraints, cost) every iteration."""

    built = "every iteration"

    def __init__(self, num_points, bounds, cost, solver):
        self.arguments = (num_points, bounds, cost, solver)

    def __call__(self, points, target, jacobian):
        solution = ShapeControlProblem(*self.arguments).solve(points, target, jacobian)
        return solution.step, solution.success


_IPOPT_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _smoothed_norms(residual, num_points):
    import casadi

    squares = casadi.sum1(casadi.reshape(residual, 2, num_points) ** 2)
    return casadi.sum2(casadi.sqrt(squares + (MM * EPS) ** 2))


class CasadiSmoothed:
    """Sum of smoothed norms, a parametric nlpsol built once, IPOPT."""

    built = "once (parametric nlpsol)"

    def __init__(self, num_points, bounds, cost, solver):
        import casadi

        self.bounds = np.asarray(bounds, float)
        step = casadi.SX.sym("dr", 6)
        error = casadi.SX.sym("e", 2 * num_points)
        jacobian = casadi.SX.sym("J", 2 * num_points, 6)
        residual = MM * (error - casadi.mtimes(jacobian, step))
        nlp = {
            "x": step,
            "p": casadi.vertcat(error, casadi.vec(jacobian)),
            "f": _smoothed_norms(residual, num_points),
        }
        self.solver = casadi.nlpsol("ocp", "ipopt", nlp, _IPOPT_OPTIONS)

    def __call__(self, points, target, jacobian):
        error = (target - points).reshape(-1)
        parameters = np.concatenate([error, jacobian.reshape(-1, order="F")])
        solution = self.solver(x0=np.zeros(6), p=parameters, lbx=-self.bounds, ubx=self.bounds)
        step = np.clip(np.asarray(solution["x"]).ravel(), -self.bounds, self.bounds)
        return step, self.solver.stats()["return_status"] in _SUCCESS


class CasadiOptiRebuilt:
    """The same smoothed problem written with casadi.Opti, rebuilt every iteration."""

    built = "every iteration (Opti)"

    def __init__(self, num_points, bounds, cost, solver):
        self.num_points = num_points
        self.bounds = np.asarray(bounds, float)

    def __call__(self, points, target, jacobian):
        import casadi

        opti = casadi.Opti()
        step = opti.variable(6)
        error = casadi.DM((target - points).reshape(-1))
        residual = MM * (error - casadi.mtimes(casadi.DM(jacobian), step))
        opti.minimize(_smoothed_norms(residual, self.num_points))
        opti.subject_to(opti.bounded(-self.bounds, step, self.bounds))
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
        try:
            solution = opti.solve()
        except RuntimeError:
            return np.zeros(6), False
        step_value = np.clip(np.atleast_1d(solution.value(step)), -self.bounds, self.bounds)
        return step_value, solution.stats()["return_status"] in _SUCCESS


class CasadiEpigraph:
    """t_n^2 >= r_n^T r_n, t_n >= 0, min sum t_n: a parametric nlpsol built once, IPOPT."""

    built = "once (parametric nlpsol)"

    def __init__(self, num_points, bounds, cost, solver):
        import casadi

        self.num_points = num_points
        self.bounds = np.asarray(bounds, float)
        step = casadi.SX.sym("dr", 6)
        norms = casadi.SX.sym("t", num_points)
        error = casadi.SX.sym("e", 2 * num_points)
        jacobian = casadi.SX.sym("J", 2 * num_points, 6)
        residual = casadi.reshape(MM * (error - casadi.mtimes(jacobian, step)), 2, num_points)
        nlp = {
            "x": casadi.vertcat(step, norms),
            "p": casadi.vertcat(error, casadi.vec(jacobian)),
            "f": casadi.sum1(norms),
            "g": norms**2 - casadi.sum1(residual**2).T,
        }
        self.solver = casadi.nlpsol("ocp_epigraph", "ipopt", nlp, _IPOPT_OPTIONS)
        self.lbx = np.concatenate([-self.bounds, np.zeros(num_points)])
        self.ubx = np.concatenate([self.bounds, np.full(num_points, np.inf)])

    def __call__(self, points, target, jacobian):
        error = (target - points).reshape(-1)
        parameters = np.concatenate([error, jacobian.reshape(-1, order="F")])
        start = MM * np.linalg.norm(error.reshape(-1, 2), axis=1) + 1e-3  # strictly feasible
        solution = self.solver(
            x0=np.concatenate([np.zeros(6), start]),
            p=parameters,
            lbx=self.lbx,
            ubx=self.ubx,
            lbg=0.0,
            ubg=np.inf,
        )
        step = np.clip(np.asarray(solution["x"]).ravel()[:6], -self.bounds, self.bounds)
        return step, self.solver.stats()["return_status"] in _SUCCESS


# name: (class, cost, solver). The first of each cost group is its reference solution.
CANDIDATES = {
    "clarabel_socp_inplace": (DrakeInPlace, "sum_of_norms", "clarabel"),
    "clarabel_socp_rebuilt": (DrakeRebuilt, "sum_of_norms", "clarabel"),
    "scs_socp_inplace": (DrakeInPlace, "sum_of_norms", "scs"),
    "scs_socp_rebuilt": (DrakeRebuilt, "sum_of_norms", "scs"),
    "casadi_ipopt_smoothed": (CasadiSmoothed, "sum_of_norms", "ipopt"),
    "casadi_ipopt_opti_rebuilt": (CasadiOptiRebuilt, "sum_of_norms", "ipopt"),
    "casadi_ipopt_epigraph": (CasadiEpigraph, "sum_of_norms", "ipopt"),
    "clarabel_qp_inplace": (DrakeInPlace, "squared", "clarabel"),
    "clarabel_qp_rebuilt": (DrakeRebuilt, "squared", "clarabel"),
    "osqp_qp_inplace": (DrakeInPlace, "squared", "osqp"),
    "osqp_qp_rebuilt": (DrakeRebuilt, "squared", "osqp"),
}
SHIPPED = "clarabel_socp_inplace"
REFERENCE = {"sum_of_norms": "clarabel_socp_inplace", "squared": "clarabel_qp_inplace"}
# Pairs (rebuilt, in place) of the same solver.
REBUILT_PAIRS = {
    "clarabel_socp_rebuilt": "clarabel_socp_inplace",
    "scs_socp_rebuilt": "scs_socp_inplace",
    "clarabel_qp_rebuilt": "clarabel_qp_inplace",
    "osqp_qp_rebuilt": "osqp_qp_inplace",
    "casadi_ipopt_opti_rebuilt": "casadi_ipopt_smoothed",
}


def casadi_available() -> bool:
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


def objective(cost: str, points, target, jacobian, step) -> float:
    """The OCP objective at a step, in m (sum of norms) or m^2 (squared)."""
    residual = ((target - points).reshape(-1) - jacobian @ step).reshape(-1, 2)
    norms = np.linalg.norm(residual, axis=1)
    return float(norms.sum() if cost == "sum_of_norms" else (norms**2).sum())


def measure(scenario: str, num_points: int, repeats: int, stride: int = 1, names=None) -> dict:
    """Latency of every candidate over the ticks of one closed-loop run, and their agreement."""
    inputs = controller_inputs(scenario, num_points)
    ticks = inputs["ticks"][::stride]
    bounds = inputs["step_bounds"]
    names = list(names or CANDIDATES)
    if not casadi_available():
        log("ocp latency: casadi is not installed (pip install casadi): CasADi rows skipped")
        names = [name for name in names if not name.startswith("casadi")]
    candidates = {
        name: CANDIDATES[name][0](num_points, bounds, CANDIDATES[name][1], CANDIDATES[name][2])
        for name in names
    }
    times = {name: [[] for _ in range(repeats)] for name in names}
    cpu = {name: [[] for _ in range(repeats)] for name in names}
    preempted = dict.fromkeys(names, 0)
    steps = {name: [] for name in names}
    success = {name: [] for name in names}
    with quiet_stdout():
        for repeat in range(repeats):
            for k, (points, target, jacobian) in enumerate(ticks):
                order = names[k % len(names) :] + names[: k % len(names)]
                for name in order:
                    switches = resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw
                    start_cpu = time.thread_time()
                    start = time.perf_counter()
                    step, ok = candidates[name](points, target, jacobian)
                    times[name][repeat].append(time.perf_counter() - start)
                    cpu[name][repeat].append(time.thread_time() - start_cpu)
                    if resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw != switches:
                        preempted[name] += 1
                    if repeat == 0:
                        steps[name].append(np.asarray(step, float))
                        success[name].append(bool(ok))
    out = {
        "scenario": scenario,
        "num_points": num_points,
        "ticks": len(ticks),
        "repeats": repeats,
        "candidates": {},
    }
    for name in names:
        cls, cost, solver = CANDIDATES[name]
        per_repeat = times[name]
        row = {
            "cost": cost,
            "solver": solver,
            "built": cls.built,
            "p50": summarize(np.percentile(r, 50) for r in per_repeat),
            "p99": summarize(np.percentile(r, 99) for r in per_repeat),
            "pooled_p50": float(np.percentile(np.concatenate(per_repeat), 50)),
            "pooled_p99": float(np.percentile(np.concatenate(per_repeat), 99)),
            "max": float(np.max(np.concatenate(per_repeat))),
            "cpu_p50": summarize(np.percentile(r, 50) for r in cpu[name]),
            "cpu_p99": summarize(np.percentile(r, 99) for r in cpu[name]),
            "calls_over_1ms_wall": int(sum(np.sum(np.asarray(r) > 1e-3) for r in per_repeat)),
            "calls_over_1ms_cpu": int(sum(np.sum(np.asarray(r) > 1e-3) for r in cpu[name])),
            "calls": int(sum(len(r) for r in per_repeat)),
            "preempted_calls": preempted[name],
            "failures": int(len(success[name]) - sum(success[name])),
        }
        if SHIPPED in names:
            row["p50_over_shipped"] = summarize(
                np.percentile(a, 50) / np.percentile(b, 50)
                for a, b in zip(per_repeat, times[SHIPPED], strict=True)
            )
        pair = REBUILT_PAIRS.get(name)
        if pair in names:
            row["p50_over_inplace"] = summarize(
                np.percentile(a, 50) / np.percentile(b, 50)
                for a, b in zip(per_repeat, times[pair], strict=True)
            )
        reference = REFERENCE[cost]
        if reference in names:
            row.update(_agreement(name, reference, cost, ticks, steps, success))
        out["candidates"][name] = row
    return out


def _agreement(name, reference, cost, ticks, steps, success) -> dict:
    """Deviation of a candidate's steps and objective values from its cost group's reference,
    over the ticks where both succeeded."""
    linear, angular, excess, relative, values = [], [], [], [], []
    for k, (points, target, jacobian) in enumerate(ticks):
        if not (success[name][k] and success[reference][k]):
            continue
        delta = np.abs(steps[name][k] - steps[reference][k])
        linear.append(max(delta[[0, 1, 3, 4]]))
        angular.append(max(delta[[2, 5]]))
        mine = objective(cost, points, target, jacobian, steps[name][k])
        theirs = objective(cost, points, target, jacobian, steps[reference][k])
        excess.append(mine - theirs)
        relative.append((mine - theirs) / theirs if theirs > 0 else 0.0)
        values.append(mine)
    if not values:
        return {"reference": reference, "compared_ticks": 0}
    return {
        "reference": reference,
        "compared_ticks": len(values),
        "max_step_deviation_m": float(max(linear)),
        "max_step_deviation_rad": float(max(angular)),
        "max_objective_excess": float(max(excess)),
        "min_objective_excess": float(min(excess)),
        "max_objective_excess_relative": float(max(relative)),
        "mean_objective": float(np.mean(values)),
        "objective_unit": "m" if cost == "sum_of_norms" else "m^2",
    }


def benchmark(scenario: str, num_points: list[int], repeats: int, stride: int = 1) -> dict:
    results = {}
    for n in num_points:
        results[n] = measure(scenario, n, repeats, stride)
        shipped = results[n]["candidates"][SHIPPED]
        log(
            f"ocp latency N={n}: shipped p50 {shipped['p50']['median'] * 1e6:.0f} us, "
            f"p99 {shipped['p99']['median'] * 1e6:.0f} us"
        )
    return {"scenario": scenario, "stride": stride, "by_num_points": results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-points", type=int, nargs="+", default=[10, 40])
    parser.add_argument("--scenario", default="L1")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--stride", type=int, default=1, help="use every k-th tick")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    result = benchmark(args.scenario, args.num_points, args.repeats, args.stride)
    if args.out:
        with open(args.out, "w") as file:
            json.dump(result, file, indent=2)
    print("| N | candidate | built | p50 (us) | p99 (us) | p50 / shipped | max dr dev (m, rad) |")
    print("|---|---|---|---|---|---|---|")
    for n, r in result["by_num_points"].items():
        for name, row in r["candidates"].items():
            ratio = row.get("p50_over_shipped", {}).get("median", 1.0)
            deviation = (
                row.get("max_step_deviation_m", 0.0),
                row.get("max_step_deviation_rad", 0.0),
            )
            print(
                f"| {n} | {name} | {row['built']} | {row['p50']['median'] * 1e6:.0f} | "
                f"{row['p99']['median'] * 1e6:.0f} | {ratio:.2f} | "
                f"{deviation[0]:.1e}, {deviation[1]:.1e} |"
            )


if __name__ == "__main__":
    main()
