"""The shape controller's optimization control problem (docs/method.md, Controller; paper eq. 13).

Each control iteration, with current points c, target shape c^kappa and Jacobian J:

    sum-of-norms (the paper's, an SOCP):  min_dr  sum_n || c^kappa_n - (c_n + J_n dr) ||
    squared (a QP):                       min_dr  sum_n || c^kappa_n - (c_n + J_n dr) ||^2
    subject to                            |dr_i| <= v_i dt
    and, with a separation limit D (m):   u . (dp2 - dp1) <= max(D - s, 0)

dr = (dx1, dy1, dphi1, dx2, dy2, dphi2) is the gripper motion over one control period (m, rad).
The separation limit (not the paper's) keeps the grippers from pulling the cable taut: s is
their distance now, u the unit vector from gripper 1 to gripper 2 and dp_m their steps
(`separation_constraint`).
The program is built once with Drake `MathematicalProgram` and its coefficients are updated in
place each iteration (cheaper than building it again; see benchmarks/).
"""

import dataclasses
import time

import numpy as np
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    OsqpSolver,
    ScsSolver,
    SolverOptions,
)

COSTS = ("sum_of_norms", "squared")
SOLVERS = {"clarabel": ClarabelSolver, "osqp": OsqpSolver, "scs": ScsSolver}
# Each solver's own status of a solve that met its tolerances. Drake reports SCS's and OSQP's
# "solved inaccurate" (what an iteration limit can give) as kSolutionFound; those are failures.
_ACCURATE = {
    "clarabel": ("status", "Solved"),
    "osqp": ("status_val", 1),  # OSQP_SOLVED
    "scs": ("scs_status", 1),  # SCS_SOLVED
}


@dataclasses.dataclass(frozen=True)
class OcpSolution:
    """One solve of the OCP.

    Attributes:
        step: dr, (6,) gripper motion over the period in m and rad, within the bounds exactly
            (clipped by the solver's tolerance); zeros when not success.
        success: whether the solver reported an optimal solution to its tolerances (not
            "solved inaccurate").
        status: the solver's result, e.g. "SolutionResult.kSolutionFound", followed by the
            solver's own status when that is not its accurate one.
        solve_time_s: wall time of the solver call, in s.
    """

    step: np.ndarray
    success: bool
    status: str
    solve_time_s: float


def separation_constraint(poses: np.ndarray, max_separation_m: float):
    """(a (1, 6), upper bound): the linear constraint a . dr <= bound that keeps the grippers'
    distance s (their `poses` [x1, y1, phi1, x2, y2, phi2], m and rad) from growing past
    `max_separation_m` over a step dr: along u, the unit vector from gripper 1 to gripper 2,
    the step's change of their distance, u . (dp2 - dp1), is at most max_separation_m - s, and
    at most 0 past the limit (a start with the cable straight is not pulled in: dr = 0 always
    meets it).

    A first-order model of the distance: a step sideways of u lengthens it by its square over
    2 s (about 0.1 mm for a 1 cm step 0.7 m apart), which the limit does not take back."""
    separation = poses[3:5] - poses[0:2]
    distance = float(np.linalg.norm(separation))
    if distance == 0.0:
        return np.zeros((1, 6)), np.inf
    u = separation / distance
    row = np.array([[-u[0], -u[1], 0.0, u[0], u[1], 0.0]])
    return row, max(max_separation_m - distance, 0.0)


class ShapeControlProblem:
    """The OCP for N points, built once; `solve` updates its coefficients and solves it.

    Args:
        num_points: N.
        step_bounds: (6,) the bounds v_i dt on |dr_i|, in m and rad (> 0).
        cost: "sum_of_norms" (the paper's SOCP) or "squared" (a QP).
        solver: "clarabel" (both costs), "scs" (both) or "osqp" (squared only).
        max_separation_m: D, the grippers' largest distance, m (`separation_constraint`);
            0: no limit (the paper's OCP).
    """

    def __init__(
        self,
        num_points: int,
        step_bounds: np.ndarray,
        cost: str = "sum_of_norms",
        solver: str = "clarabel",
        max_separation_m: float = 0.0,
    ):
        step_bounds = np.asarray(step_bounds, dtype=float)
        if step_bounds.shape != (6,) or not np.all(np.isfinite(step_bounds) & (step_bounds > 0)):
            raise ValueError(f"step_bounds must be 6 finite values > 0, got {step_bounds}")
        if cost not in COSTS:
            raise ValueError(f"controller.cost must be one of {COSTS}, got {cost!r}")
        if solver not in SOLVERS:
            raise ValueError(f"controller.solver must be one of {tuple(SOLVERS)}, got {solver!r}")
        if solver == "osqp" and cost != "squared":
            raise ValueError("controller.solver 'osqp' solves QPs only: use cost 'squared'")
        self._num_points = num_points
        self._cost = cost
        self._solver_name = solver
        self._solver = SOLVERS[solver]()
        self._options = SolverOptions()
        if solver == "scs":  # A first-order method: ask for accuracy comparable to the others.
            for option in ("eps_abs", "eps_rel"):
                self._options.SetOption(ScsSolver.id(), option, 1e-7)
        if solver == "osqp":  # Quiet: OSQP prints a polishing note on every solve otherwise.
            self._options.SetOption(OsqpSolver.id(), "verbose", 0)
            self._options.SetOption(OsqpSolver.id(), "polishing", 0)
        self._step_bounds = step_bounds
        self._result = MathematicalProgramResult()
        self._prog = MathematicalProgram()
        self._step = self._prog.NewContinuousVariables(6, "dr")
        self._prog.AddBoundingBoxConstraint(-step_bounds, step_bounds, self._step)
        if not (np.isfinite(max_separation_m) and max_separation_m >= 0):
            raise ValueError(f"max_separation_m must be finite and >= 0, got {max_separation_m}")
        self._max_separation_m = float(max_separation_m)
        self._separation = None
        if self._max_separation_m > 0:
            self._separation = self._prog.AddLinearConstraint(
                np.zeros((1, 6)), [-np.inf], [np.inf], self._step
            ).evaluator()
        if cost == "sum_of_norms":
            self._norms = self._prog.NewContinuousVariables(num_points, "t")
            self._prog.AddLinearCost(np.ones(num_points), self._norms)
            # t_n >= || e_n - J_n dr ||  as  [t_n; e_n - J_n dr] in the Lorentz cone.
            self._cone_A = np.zeros((3, 7), order="F")
            self._cone_A[0, 0] = 1.0
            self._cones = [
                self._prog.AddLorentzConeConstraint(
                    self._cone_A, np.zeros(3), np.concatenate([[self._norms[n]], self._step])
                ).evaluator()
                for n in range(num_points)
            ]
        else:
            self._quadratic = self._prog.AddQuadraticCost(
                np.eye(6), np.zeros(6), self._step, is_convex=True
            ).evaluator()

    @property
    def prog(self) -> MathematicalProgram:
        """The underlying program (for inspection and tests)."""
        return self._prog

    def solve(
        self,
        points: np.ndarray,
        target: np.ndarray,
        jacobian: np.ndarray,
        poses: np.ndarray | None = None,
    ) -> OcpSolution:
        """Solve for the gripper motion that best moves `points` towards `target`.

        Args:
            points: c, (N, 2) in m.
            target: c^kappa, (N, 2) in m.
            jacobian: J, (2N, 6).
            poses: the gripper poses now, (6,) in m and rad: needed with a separation limit.
        """
        if self._separation is not None:
            if poses is None:
                raise ValueError("a separation limit needs the gripper poses")
            row, bound = separation_constraint(
                np.asarray(poses, dtype=float), self._max_separation_m
            )
            self._separation.UpdateCoefficients(row, [-np.inf], [bound])
        error = (np.asarray(target) - np.asarray(points)).reshape(-1)  # (2N,)
        if self._cost == "sum_of_norms":
            cone_b = np.zeros(3)
            for n, cone in enumerate(self._cones):
                self._cone_A[1:, 1:] = -jacobian[2 * n : 2 * n + 2]
                cone_b[1:] = error[2 * n : 2 * n + 2]
                cone.UpdateCoefficients(self._cone_A, cone_b)
        else:
            # In mm^2 rather than m^2: the solvers' relative tolerances then stop near 1e-9 m.
            scale = 1e6
            self._quadratic.UpdateCoefficients(
                2.0 * scale * jacobian.T @ jacobian,
                -2.0 * scale * jacobian.T @ error,
                scale * error @ error,
                True,
            )
        start = time.perf_counter()
        self._solver.Solve(self._prog, None, self._options, self._result)
        solve_time = time.perf_counter() - start
        status = str(self._result.get_solution_result())
        success = self._result.is_success()
        if success:
            field, accurate = _ACCURATE[self._solver_name]
            own = getattr(self._result.get_solver_details(), field)
            if own != accurate:
                success = False
                status += f" ({self._solver_name} {field} {own}, not {accurate})"
        step = self._result.GetSolution(self._step) if success else np.zeros(6)
        # Solvers meet bounds to their tolerance; the command must meet them exactly.
        return OcpSolution(
            step=np.clip(np.asarray(step, dtype=float), -self._step_bounds, self._step_bounds),
            success=success,
            status=status,
            solve_time_s=solve_time,
        )
