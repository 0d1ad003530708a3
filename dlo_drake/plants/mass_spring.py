"""Quasi-static mass-spring model of a deformable linear object (docs/method.md, Plant).

Model. The DLO lies in the table plane and is represented by N points ``c = [c_1 .. c_N]`` (an
``(N, 2)`` array, m) joined by N - 1 linear springs of rest length ``l_s = L / (N - 1)`` (m) and
stiffness ``ks`` (N/m), with N - 2 torsion springs of stiffness ``kb`` (N m / rad) at the inner
points (`dlo_drake.dlo.DloParams`). Its potential energy, in J, is

    E = E_s + E_b,
    E_s = sum_{n=2..N}   ks/2 (||c_n - c_{n-1}|| - l_s)^2,
    E_b = sum_{n=2..N-1} kb/2 gamma_n^2,
    gamma_n = atan2(cross(u, w), dot(u, w)),  u = c_n - c_{n-1},  w = c_{n+1} - c_n,

``gamma_n`` (rad, in (-pi, pi]) being the turning angle at ``c_n``. Two grippers clamp the ends:
the gripper poses ``[x1, y1, phi1, x2, y2, phi2]`` (m, m, rad, m, m, rad) fix the four points
``c_1, c_2, c_{N-1}, c_N`` (`clamp_points`; ``phi`` is the heading from the gripper into the
DLO). The model is quasi-static: for each pair of gripper poses the inner points
``c_3 .. c_{N-2}`` sit at a local minimum of ``E``, the one reached by descending from the
previous equilibrium. The shape depends on its history, and the solver follows the branch it
starts on.

Solver. Newton's method on the 2 (N - 4) free coordinates with the analytic gradient and Hessian
(vectorized over the points). The energy is a sum of terms over single segments and pairs of
adjacent segments, so in the flattened coordinates ``[x1, y1, x2, y2, ...]`` the Hessian is
banded with half-bandwidth 5, and each step is a banded Cholesky factorization and solve (LAPACK
``dpbtrf`` / ``dpbtrs``, O(N)). Globalization, for the Hessian is indefinite at compressed or
buckled shapes away from the minimum:

- if the Hessian is positive definite, the Newton step, with an Armijo backtracking line search
  on the energy; each trial point is also given a chord-Newton correction ``-H^-1 g(trial)``
  with the same factor (it removes most of the stretch a straight-line step adds to rotating
  segments), kept if it lowers the energy further; convergence is quadratic or better;
- otherwise (or if that line search fails) the step of a positive semi-definite approximation of
  the Hessian (compressed springs' negative transverse stiffness and the ``gamma Hess(gamma)``
  bending term dropped) plus a Levenberg shift ``mu I``, raised tenfold until the line search
  succeeds;
- after two indefinite iterations in a row (near a saddle, e.g. a straight compressed chain,
  where those steps crawl), also a step along the eigenvector of the most negative Hessian
  eigenvalue, keeping whichever of the two reaches the lower energy.

No point moves more than ``L / 10`` per step. The energy never increases (up to round-off), so
the iterates stay in the basin of the warm start instead of jumping to another branch (unless
that branch ends: a snap-through is then followed downhill, as it physically is). The iteration
stops when the largest absolute gradient component over the free coordinates is at most
``gradient_tolerance`` (N) at a point whose Hessian (or the previous iterate's) is positive
definite, or when a Newton step falls below the round-off of the coordinates. A stationary point
with an indefinite Hessian (an unstable equilibrium, e.g. a perfectly straight compressed chain)
is left along the direction of most negative curvature, whose sign is arbitrary.

Warm start. ``initial_guess`` (normally the previous equilibrium) is carried along with the
grippers by the tangent predictor: the first-order motion of the equilibrium for the motion
``dc`` of the clamped points, ``dx_f = -H_ff^-1 (g_f + H_fc dc)`` (the previous call's latest
Hessian factor is reused when the guess is that call's result). For large gripper motions, or
when the guess's Hessian is indefinite, the guess moved rigidly with each gripper (blended
linearly along the DLO) is also tried, and the lower-energy candidate wins. The four clamped
points are then set exactly. Warm-started from the previous equilibrium after a control step, a
call takes a few Newton iterations (its cost: `benchmarks/plant_equilibrium.py`).

Accuracy. A clamped segment's heading is the tangent at its midpoint, so the discrete rod behaves
like a continuous one clamped half a segment inside each end: its shape converges to the
continuum's at first order in ``l_s`` (e.g. the buckled clamped-clamped rod's mid-span height is
off by -8.9, -4.1, -2.0 and -1.0 % at N = 11, 21, 41, 81 for the elastica with m = 0.5; against
the elastica of length L - l_s and chord a - l_s it is below 0.2 % from N = 41). Cold starts far
from the equilibrium (a straight line for a shape that must wind around) converge slowly: a
Cartesian Newton step follows rotations of the chain poorly, and up to ~150 iterations have been
seen; pass a larger ``max_iterations`` for those.
"""

import dataclasses
import math

import numpy as np
from scipy.linalg import eig_banded, lapack

from dlo_drake.dlo import DloParams
from dlo_drake.errors import DloDrakeError
from dlo_drake.plants.mass_spring_clamps import (
    as_points,
    as_poses,
    clamp_points,
    gripper_poses_from_points,
)
from dlo_drake.plants.mass_spring_energy import HALF_BANDWIDTH, MassSpringEnergy, dense_hessian

__all__ = [
    "EquilibriumError",
    "EquilibriumResult",
    "MassSpringModel",
    "clamp_points",
    "gripper_poses_from_points",
]

_EPS = np.finfo(float).eps
# Armijo sufficient-decrease constant and step-halving limit of the line search.
_ARMIJO = 1e-4
_MAX_HALVINGS = 30
# Levenberg shift bounds, relative to the largest diagonal entry of the convexified Hessian.
_MU_MIN_RELATIVE = 1e-9
_MU_MAX_RELATIVE = 1e12
# Gripper motions (in L and rad) below which the tangent predictor alone is used.
_SMALL_MOTION = 0.05
# Newton steps below this many round-offs of the coordinates (relative to 1 m) end the iteration.
_ROUNDOFF_STEP = 16.0 * _EPS
# Largest displacement of any point in one step (or prediction), in units of the DLO length L.
_MAX_STEP_LENGTHS = 0.1


class EquilibriumError(DloDrakeError):
    """Newton found no equilibrium within its iteration limit."""


@dataclasses.dataclass(frozen=True)
class EquilibriumResult:
    """Outcome of `MassSpringModel.solve_equilibrium`.

    Attributes:
        points: ``(N, 2)`` shape in m: the equilibrium if ``converged``, else the last (lowest
            energy) iterate.
        iterations: number of Newton steps taken.
        energy: ``E_s + E_b`` at ``points``, J.
        gradient_norm: largest absolute gradient component over the free coordinates, N.
        converged: whether ``gradient_norm <= gradient_tolerance`` (or, should the tolerance be
            below the round-off floor of the gradient, a Newton step fell below the round-off of
            the coordinates).
    """

    points: np.ndarray
    iterations: int
    energy: float
    gradient_norm: float
    converged: bool


class MassSpringModel:
    """The quasi-static mass-spring DLO of docs/method.md, Plant.

    Args:
        params: the DLO; uses ``num_points`` N, ``segment_length`` l_s (m), ``ks`` (N/m) and
            ``kb`` (N m / rad).
        gradient_tolerance: convergence threshold on the largest absolute gradient component over
            the free coordinates, N. ``None`` (the default) means ``max(1e-9 N, 30 eps ks (1 m))``.
            The softest direction of an equilibrium has a stiffness of ~0.5 N/m (DLO2, N = 80)
            to ~30 N/m (DLO1, N = 10), so 1 nN leaves a position error of ~1e-9 m at most (in
            practice the residual lies in stiff directions and the error is far smaller). The
            second term keeps the threshold well above the round-off floor of the stretch
            forces, ~``eps ks |c|`` for coordinates of order 1 m (it matters for stiff wires or
            large N: 3.6 nN for DLO1 at N = 80).
        max_iterations: most Newton steps per call (warm-started calls take 2-3, cold starts from
            a rough guess 5-60, rarely more).

    The model keeps the Hessian factor of its last solve to warm-start the next one from that
    result: a pure speed-up (results agree to the tolerance whatever the call history), but it
    makes an instance unsafe to share between threads.

    Raises:
        ValueError: bad ``params``, ``gradient_tolerance`` or ``max_iterations``.
    """

    def __init__(
        self,
        params: DloParams,
        *,
        gradient_tolerance: float | None = None,
        max_iterations: int = 100,
    ):
        if not isinstance(params, DloParams):
            raise ValueError(f"params must be a DloParams, got {type(params).__name__}")
        if gradient_tolerance is None:
            gradient_tolerance = max(1e-9, 30.0 * _EPS * params.ks * 1.0)
        if not (
            isinstance(gradient_tolerance, (int, float))
            and math.isfinite(gradient_tolerance)
            and gradient_tolerance > 0
        ):
            raise ValueError(
                f"gradient_tolerance must be a finite number > 0, got {gradient_tolerance!r}"
            )
        if (
            isinstance(max_iterations, bool)
            or not isinstance(max_iterations, int)
            or max_iterations < 1
        ):
            raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        self.params = params
        self.gradient_tolerance = float(gradient_tolerance)
        self.max_iterations = max_iterations
        n = params.num_points
        self._n = n
        self._ls = params.segment_length
        self._kb = params.kb
        self._potential = MassSpringEnergy(params)
        # The free coordinates: points c_3 .. c_{N-2} (0-based rows 2 .. N-3), flattened.
        self._free = slice(4, 2 * n - 4)
        nfree = 2 * n - 8
        self._nfree = nfree
        self._kd = min(HALF_BANDWIDTH, nfree - 1)
        # Warm-start blend weights: 0 at c_2 (gripper 1's motion) to 1 at c_{N-1} (gripper 2's).
        self._blend = np.clip((np.arange(n) - 1.0) / (n - 3.0), 0.0, 1.0)
        self._clamped = np.array([0, 1, n - 2, n - 1])
        self._clamped_coords = np.array([0, 1, 2, 3, 2 * n - 4, 2 * n - 3, 2 * n - 2, 2 * n - 1])
        # H[free, clamped] entries: free (local) row, clamped (0 .. 7) column, banded flat index.
        coupling = [
            (j - 4, k, (HALF_BANDWIDTH + min(i, j) - max(i, j)) * 2 * n + max(i, j))
            for j in range(4, 2 * n - 4)
            for k, i in enumerate(self._clamped_coords)
            if abs(i - j) <= HALF_BANDWIDTH
        ]
        self._coupling_row, self._coupling_col, self._coupling_flat = np.array(coupling).T
        # (result, banded Hessian, factor) of the last call's latest (positive definite)
        # Hessian factorization, for the tangent predictor.
        self._last_factor = None

    # ----------------------------------------------------------------------------------------
    # Energy and its derivatives (`MassSpringEnergy`, restricted to the free coordinates).

    def _check_points(self, points) -> np.ndarray:
        return as_points(points, "points", self._n)

    def _free_band(self, ab: np.ndarray) -> np.ndarray:
        """The free coordinates' block of a banded Hessian, in banded storage."""
        return ab[HALF_BANDWIDTH - self._kd :, self._free]

    def energy(self, points: np.ndarray) -> float:
        """Potential energy ``E_s + E_b`` of a shape.

        Args:
            points: ``(N, 2)`` shape, m.

        Returns:
            The energy in J.

        Raises:
            ValueError: ``points`` is not a finite ``(N, 2)`` array.
        """
        return self._potential.energy(self._check_points(points))

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Gradient of the energy with respect to all point coordinates.

        Args:
            points: ``(N, 2)`` shape, m.

        Returns:
            ``(2N,)`` array ``dE/dc`` in N, flattened as ``[x1, y1, x2, y2, ...]``.

        Raises:
            ValueError: ``points`` is not a finite ``(N, 2)`` array.
        """
        terms = self._potential.terms(self._check_points(points))
        return self._potential.gradient_of(terms).reshape(-1)

    def hessian(self, points: np.ndarray) -> np.ndarray:
        """Dense Hessian of the energy with respect to all point coordinates (for tests).

        Args:
            points: ``(N, 2)`` shape, m.

        Returns:
            ``(2N, 2N)`` symmetric array ``d2E/dc2`` in N/m, coordinates ordered as in `gradient`.

        Raises:
            ValueError: ``points`` is not a finite ``(N, 2)`` array.
        """
        terms = self._potential.terms(self._check_points(points))
        return dense_hessian(self._potential.hessian_of(terms))

    # ----------------------------------------------------------------------------------------
    # Equilibrium.

    def _warm_start(self, poses: np.ndarray, guess: np.ndarray):
        """The guess carried along with the grippers, its clamped points set exactly.

        The tangent prediction, if available; for gripper motions beyond ``_SMALL_MOTION`` (L,
        rad), or without a tangent, also the guess moved by a blend of the two grippers' rigid
        motions, keeping the candidate of lower energy.

        Returns:
            ``(points, factored)``: ``factored`` is the guess's ``(banded Hessian, factor)`` if
            it was positive definite, else None.
        """
        clamp = clamp_points(poses, self._ls)
        dc = clamp - guess[self._clamped]
        tangent, factored = self._tangent(guess, clamp, dc)
        # Rotation of each gripper from the pose that clamps the guess.
        d1 = guess[1] - guess[0]
        d2 = guess[-2] - guess[-1]
        turn = (
            math.remainder(poses[2] - math.atan2(d1[1], d1[0]), 2.0 * math.pi),
            math.remainder(poses[5] - math.atan2(d2[1], d2[0]), 2.0 * math.pi),
        )
        small = (
            np.max(np.abs(dc)) <= _SMALL_MOTION * self.params.length
            and abs(turn[0]) <= _SMALL_MOTION
            and abs(turn[1]) <= _SMALL_MOTION
        )
        if tangent is not None and small:
            return tangent, factored
        w = self._blend[:, None]
        blended = np.zeros_like(guess)
        for k, (origin, target) in enumerate(((guess[0], clamp[0]), (guess[-1], clamp[3]))):
            ca, sa = math.cos(turn[k]), math.sin(turn[k])
            moved = (guess - origin) @ np.array([[ca, sa], [-sa, ca]]) + target
            blended += (w if k else 1.0 - w) * moved
        blended[self._clamped] = clamp
        energy = self._potential.energy
        if tangent is not None and energy(tangent) < energy(blended):
            return tangent, factored
        return blended, factored

    def _tangent(self, guess: np.ndarray, clamp: np.ndarray, dc: np.ndarray):
        """The tangent predictor ``x_f - H_ff^-1 (g_f + H_fc dc)``.

        If the guess is the last call's result, the Hessian factor of that call's latest
        factorization (at the result or an iterate just before it) is reused and the guess's
        gradient (below the tolerance) neglected.

        Returns:
            ``(prediction, (banded Hessian, factor))``, or ``(None, None)`` if ``H_ff`` is
            indefinite, or ``(None, (banded Hessian, factor))`` if the prediction moves a point
            more than ``_MAX_STEP_LENGTHS`` L.
        """
        cached = self._last_factor
        if cached is not None and np.array_equal(cached[0], guess):
            _, ab, factor = cached
            rhs = np.zeros(self._nfree)
        else:
            terms = self._potential.terms(guess)
            ab = self._potential.hessian_of(terms)
            factor, info = lapack.dpbtrf(self._free_band(ab), lower=0)
            if info != 0:
                return None, None
            rhs = self._potential.gradient_of(terms).reshape(-1)[self._free]
        rhs += np.bincount(
            self._coupling_row,
            weights=ab.reshape(-1)[self._coupling_flat] * dc.reshape(-1)[self._coupling_col],
            minlength=self._nfree,
        )
        step = lapack.dpbtrs(factor, -rhs, lower=0)[0]
        if not np.max(np.abs(step)) <= _MAX_STEP_LENGTHS * self.params.length:
            return None, (ab, factor)
        tangent = guess.copy()
        tangent.reshape(-1)[self._free] += step
        tangent[self._clamped] = clamp
        return tangent, (ab, factor)

    def solve_equilibrium(
        self, gripper_poses: np.ndarray, initial_guess: np.ndarray
    ) -> EquilibriumResult:
        """The equilibrium shape for the given gripper poses, reached from a warm start.

        Args:
            gripper_poses: ``[x1, y1, phi1, x2, y2, phi2]`` (m, m, rad, m, m, rad).
            initial_guess: ``(N, 2)`` shape, m; normally the previous equilibrium. It is carried
                along with the grippers (see the module docstring) and its clamped points set.

        Returns:
            An `EquilibriumResult`. If Newton does not converge within ``max_iterations`` steps
            (or stalls), ``converged`` is False and ``points`` is the last, lowest-energy iterate.

        Raises:
            ValueError: ``gripper_poses`` is not a finite ``(6,)`` array or ``initial_guess`` not a
                finite ``(N, 2)`` array.
        """
        poses = as_poses(gripper_poses)
        guess = as_points(initial_guess, "initial_guess", self._n)
        # `latest`: (banded Hessian, Cholesky factor) of the latest Hessian factorized, if it was
        # positive definite; kept for the next call's tangent predictor.
        c, latest = self._warm_start(poses, guess)
        free = self._free
        x = c.reshape(-1)  # a view: updating x[free] updates c
        tol = self.gradient_tolerance
        roundoff = _ROUNDOFF_STEP * (1.0 + float(np.max(np.abs(x))))
        terms = self._potential.terms(c)
        energy = self._potential.energy_of(terms)
        iterations = 0
        indefinite_streak = 0
        at_roundoff = False
        while True:
            g = self._potential.gradient_of(terms).reshape(-1)[free]
            gnorm = float(np.max(np.abs(g)))
            if iterations >= self.max_iterations or (gnorm <= tol and latest is not None):
                break
            ab_full = self._potential.hessian_of(terms)
            ab = self._free_band(ab_full)
            factor, info = lapack.dpbtrf(ab, lower=0)
            if gnorm <= tol:
                # The latest Hessian was indefinite: a minimum, or a saddle (an unstable
                # equilibrium, e.g. a straight compressed chain) to leave along the direction of
                # most negative curvature (of arbitrary sign)?
                if info == 0:
                    latest = (ab_full, factor)
                    break
                escape = self._negative_curvature_step(c, energy, g, ab)
                if escape is None:
                    break
                x[free], energy, terms = escape
                iterations += 1
                continue
            trial = None
            if info == 0:
                latest = (ab_full, factor)
                indefinite_streak = 0
                step = lapack.dpbtrs(factor, -g, lower=0)[0]
                if np.max(np.abs(step)) <= roundoff:
                    at_roundoff = True  # the gradient is at its round-off floor
                    break
                trial = self._line_search(c, energy, g, step, factor=factor)
            else:
                latest = None
                indefinite_streak += 1
            if trial is None:
                trial = self._convexified_step(c, terms, energy, g)
            if indefinite_streak >= 2:
                # Persistently indefinite: perhaps near a saddle (e.g. a straight compressed
                # chain), where the convexified steps crawl. Try the direction of most negative
                # curvature too and keep the lower energy.
                escape = self._negative_curvature_step(c, energy, g, ab)
                if escape is not None and (trial is None or escape[1] < trial[1]):
                    trial = escape
            if trial is None:
                break  # stalled: no descent step even with the largest shift
            x[free], energy, terms = trial
            iterations += 1
        self._last_factor = None if latest is None else (c.copy(), *latest)
        return EquilibriumResult(
            points=c,
            iterations=iterations,
            energy=energy,
            gradient_norm=gnorm,
            converged=gnorm <= tol or at_roundoff,
        )

    def _convexified_step(self, c: np.ndarray, terms, energy: float, g: np.ndarray):
        """A line-searched step of the convexified Hessian plus a growing Levenberg shift."""
        kd = self._kd
        ab = self._free_band(self._potential.hessian_of(terms, convex=True))
        scale = max(float(np.max(ab[kd])), _EPS)
        mu = _MU_MIN_RELATIVE * scale
        while mu <= _MU_MAX_RELATIVE * scale:
            shifted = ab.copy()
            shifted[kd] += mu
            factor, info = lapack.dpbtrf(shifted, lower=0)
            if info == 0:
                trial = self._line_search(c, energy, g, lapack.dpbtrs(factor, -g, lower=0)[0])
                if trial is not None:
                    return trial
            mu *= 10.0
        return None

    def _negative_curvature_step(self, c: np.ndarray, energy: float, g: np.ndarray, ab):
        """A line-searched step along the Hessian's lowest eigenvector, if its eigenvalue < 0."""
        eigenvalue, vector = eig_banded(
            ab, lower=False, select="i", select_range=(0, 0), check_finite=False
        )
        if not eigenvalue[0] < 0.0:
            return None
        v = vector[:, 0]
        largest = float(np.max(np.hypot(v[0::2], v[1::2])))
        if not largest > 0.0:
            return None
        tau = _MAX_STEP_LENGTHS * self.params.length / largest
        if g @ v > 0.0:
            tau = -tau
        return self._line_search(c, energy, g, tau * v, curvature=eigenvalue[0] * tau * tau)

    def _line_search(
        self,
        c: np.ndarray,
        energy: float,
        g: np.ndarray,
        step: np.ndarray,
        curvature=0.0,
        factor=None,
    ):
        """Backtracking along ``step`` (free coordinates) from ``c`` (left unchanged).

        Accepts ``alpha`` (1, 1/2, 1/4, ...) when
        ``E <= E0 + 1e-4 (alpha g.step + alpha^2 curvature / 2) + slack``: Armijo for
        ``curvature = 0``; a negative ``curvature = step.H.step`` credits the decrease along a
        direction of negative curvature. The step is first shortened so that no point moves more
        than ``_MAX_STEP_LENGTHS`` L. Given the Newton step's Cholesky ``factor``, each trial
        point is also corrected by ``-H^-1 g(trial)``, and the corrected point is taken if it
        meets the same bound with a lower energy.

        Returns:
            ``(free coordinates, energy, terms)`` of the accepted point, or None.
        """
        largest = float(np.max(np.hypot(step[0::2], step[1::2])))
        max_step = _MAX_STEP_LENGTHS * self.params.length
        if largest > max_step * (1.0 + 1e-12):
            ratio = max_step / largest
            step = step * ratio
            curvature *= ratio * ratio
        slope = float(g @ step)
        if not (slope < 0.0 or curvature < 0.0):
            return None
        # Round-off slack of the energy comparison, J (kb x 1 rad^2 sets the scale near E = 0):
        # near the minimum the predicted decrease falls below the energy's round-off, and the
        # (full) Newton step must still be taken.
        slack = 64.0 * _EPS * (abs(energy) + self._kb)
        x0 = c.reshape(-1)[self._free]
        trial_points = c.copy()
        xt = trial_points.reshape(-1)
        alpha = 1.0
        for _ in range(_MAX_HALVINGS):
            xt[self._free] = x0 + alpha * step
            terms = self._potential.terms(trial_points)
            trial = self._potential.energy_of(terms)
            bound = energy + _ARMIJO * alpha * (slope + 0.5 * alpha * curvature) + slack
            if factor is not None:
                # Chord-Newton correction with the same factor: it mostly removes the stretch a
                # straight-line step adds to rotating segments (and gives cubic convergence).
                correction = lapack.dpbtrs(
                    factor, -self._potential.gradient_of(terms).reshape(-1)[self._free], lower=0
                )[0]
                if np.max(np.abs(correction)) <= max_step:
                    corrected = trial_points.copy()
                    corrected.reshape(-1)[self._free] += correction
                    corrected_terms = self._potential.terms(corrected)
                    corrected_energy = self._potential.energy_of(corrected_terms)
                    if corrected_energy < trial and corrected_energy <= bound:
                        return corrected.reshape(-1)[self._free], corrected_energy, corrected_terms
            if trial <= bound:
                return xt[self._free], trial, terms
            alpha *= 0.5
        return None

    def equilibrium(self, gripper_poses: np.ndarray, initial_guess: np.ndarray) -> np.ndarray:
        """The equilibrium shape, as `solve_equilibrium`, but raising if Newton does not converge.

        Args:
            gripper_poses: ``[x1, y1, phi1, x2, y2, phi2]`` (m, m, rad, m, m, rad).
            initial_guess: ``(N, 2)`` shape, m; normally the previous equilibrium.

        Returns:
            ``(N, 2)`` equilibrium shape, m.

        Raises:
            ValueError: bad ``gripper_poses`` or ``initial_guess``.
            EquilibriumError: no convergence within ``max_iterations`` Newton steps.
        """
        result = self.solve_equilibrium(gripper_poses, initial_guess)
        if not result.converged:
            raise EquilibriumError(
                f"mass-spring equilibrium did not converge: gradient norm "
                f"{result.gradient_norm:.3g} N > tolerance {self.gradient_tolerance:.3g} N after "
                f"{result.iterations} Newton iterations"
            )
        return result.points
