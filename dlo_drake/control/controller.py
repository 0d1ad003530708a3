"""The shape controller as a Drake system: one OCP solve per control period."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from dlo_drake.control.jacobian import diminishing_rigidity_jacobian
from dlo_drake.control.jacobian_correction import broyden_update
from dlo_drake.control.ocp import ShapeControlProblem
from dlo_drake.status import SolverStatus, is_set

# With a shape time: the gripper poses are recorded this often, s, over the last HISTORY_S s
# (a shape older than that is predicted from the oldest record).
HISTORY_PERIOD_S = 0.01
HISTORY_S = 5.0


@dataclasses.dataclass(frozen=True)
class JacobianMemory:
    """What the last solve saw and used, for the online Jacobian correction (m, rad)."""

    points: np.ndarray  # (2N,)
    poses: np.ndarray  # (6,)
    target: np.ndarray  # (2N,)
    jacobian: np.ndarray  # (2N, 6), the one the OCP used.
    correction: np.ndarray  # (2N, 6), B.

    def __post_init__(self):
        for array in (self.points, self.poses, self.target, self.jacobian, self.correction):
            array.flags.writeable = False

    def __deepcopy__(self, memo):
        # Immutable (frozen, read-only arrays): Drake's state copies may share it.
        return self


class ShapeController(LeafSystem):
    """Every ``period`` seconds, solves the OCP towards ``target_points`` and holds the gripper
    velocity ``dr / period`` until the next solve. Holds still (zero velocity) when ``done``,
    when the solver fails, or when ``shape_valid`` is 0.0: the shape source has no fresh shape
    (a failed or missing camera frame), so the points are stale and nothing is solved on them.

    .. pydrake_system::

        name: ShapeController
        input_ports:
        - dlo_points
        - gripper_poses
        - target_points
        - done
        - shape_valid (optional)
        output_ports:
        - gripper_velocity_command
        - solver_status

    Ports: points are [x1, y1, ...] in m (2N); ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m
    and rad; ``done`` a flag (dlo_drake.status), set to stop; ``shape_valid`` a flag, set when
    ``dlo_points`` is a fresh measurement (unconnected: always); ``gripper_velocity_command`` (6)
    in m/s and rad/s; ``solver_status`` a `SolverStatus` [solve time in s, 1.0 if the last solve
    succeeded else 0.0, number of failed solves, number of ticks held without a valid shape, the
    age of the shape the last solve started from in s].

    Args:
        num_points: N.
        segment_length: l_s in m.
        period: control period dt in s.
        max_linear_speed: v_lin, bound on |dx|/dt and |dy|/dt in m/s.
        max_angular_speed: v_ang, bound on |dphi|/dt in rad/s.
        cost: "sum_of_norms" or "squared" (see control.ocp).
        solver: "clarabel", "osqp" or "scs".
        rigidity_decay: k of the Jacobian in 1/m.
        broyden_rate: gain of the online Jacobian correction (control.jacobian_correction);
            0 is the paper's controller.
        max_separation_m: keep the grippers at most this far apart, m (control.ocp's
            separation limit: a cable pulled taut strains it, the clamps and the arms); 0: no
            limit (the paper's controller).
        compensate_latency: declare the input ``shape_time`` (s on the diagram's clock, when
            ``dlo_points`` was measured) and predict the shape now from it: the points plus
            the Jacobian times the gripper motion since (docs/method.md section 3.5); the
            online correction then pairs each shape with the poses it was measured at.
    """

    def __init__(
        self,
        *,
        num_points: int,
        segment_length: float,
        period: float,
        max_linear_speed: float,
        max_angular_speed: float,
        cost: str = "sum_of_norms",
        solver: str = "clarabel",
        rigidity_decay: float = 1.0,
        broyden_rate: float = 0.0,
        max_separation_m: float = 0.0,
        compensate_latency: bool = False,
    ):
        super().__init__()
        self._segment_length = segment_length
        self._period = period
        self._rigidity_decay = rigidity_decay
        self._broyden_rate = broyden_rate
        speed_limits = np.array([max_linear_speed, max_linear_speed, max_angular_speed] * 2)
        self._problem = ShapeControlProblem(
            num_points, speed_limits * period, cost, solver, max_separation_m
        )
        self._points_port = self.DeclareVectorInputPort("dlo_points", 2 * num_points)
        self._poses_port = self.DeclareVectorInputPort("gripper_poses", 6)
        self._target_port = self.DeclareVectorInputPort("target_points", 2 * num_points)
        self._done_port = self.DeclareVectorInputPort("done", 1)
        self._shape_valid_port = self.DeclareVectorInputPort("shape_valid", 1)
        self._command_index = self.DeclareDiscreteState(6)
        self._status_index = self.DeclareDiscreteState(len(SolverStatus.get_fields()))
        self._memory_index = self.DeclareAbstractState(AbstractValue.Make(None))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._solve)
        self._shape_time_port = None
        if compensate_latency:
            self._shape_time_port = self.DeclareVectorInputPort("shape_time", 1)
            # Rows [t, poses], oldest first; t = -inf in rows not yet recorded.
            rows = int(np.ceil(HISTORY_S / HISTORY_PERIOD_S))
            empty = np.hstack([np.full((rows, 1), -np.inf), np.zeros((rows, 6))])
            self._history_index = self.DeclareDiscreteState(empty.reshape(-1))
            self.DeclarePeriodicUnrestrictedUpdateEvent(HISTORY_PERIOD_S, 0.0, self._record)
        self.DeclareStateOutputPort("gripper_velocity_command", self._command_index)
        self.DeclareStateOutputPort("solver_status", self._status_index)

    def _correction(self, memory: JacobianMemory | None, points, poses, target) -> np.ndarray:
        """B for this solve: zero on a new target, else the last one updated by what the last
        command did."""
        if memory is None or not np.array_equal(memory.target, target):
            return np.zeros((points.size, 6))
        return broyden_update(
            memory.correction,
            memory.jacobian,
            points - memory.points,
            poses - memory.poses,
            self._broyden_rate,
        )

    def _record(self, context, state):
        """Append [t, poses] to the pose history (the oldest row drops out)."""
        history = context.get_discrete_state(self._history_index).get_value()
        row = np.concatenate([[context.get_time()], self._poses_port.Eval(context)])
        state.get_mutable_discrete_state(self._history_index).SetFromVector(
            np.concatenate([history[7:], row])
        )

    def poses_at(self, context, time: float) -> np.ndarray:
        """The gripper poses recorded last at or before `time` (s): the oldest record for an
        older time, the poses now for a time after the last record."""
        rows = context.get_discrete_state(self._history_index).get_value().reshape(-1, 7)
        recorded = np.flatnonzero(rows[:, 0] <= time + 1e-9)
        if recorded.size == 0:
            known = np.flatnonzero(np.isfinite(rows[:, 0]))
            return self._poses_port.Eval(context) if known.size == 0 else rows[known[0], 1:]
        if recorded[-1] == len(rows) - 1 and time > rows[-1, 0] + 1e-9:
            return self._poses_port.Eval(context)
        return rows[recorded[-1], 1:]

    def _solve(self, context, state):
        command = state.get_mutable_discrete_state(self._command_index)
        status_vector = state.get_mutable_discrete_state(self._status_index)
        status = SolverStatus(status_vector.get_value().copy())
        if is_set(self._done_port.Eval(context)):
            command.SetZero()
            return
        port = self._shape_valid_port
        if port.HasValue(context) and not is_set(port.Eval(context)):
            command.SetZero()  # The Jacobian memory stays: the next fresh shape updates it.
            status.held_ticks += 1.0
            status_vector.SetFromVector(status[:])
            return
        measured = self._points_port.Eval(context)
        poses = self._poses_port.Eval(context)
        target = self._target_port.Eval(context)
        # The poses the shape was measured at: those of its time with a shape time, else now.
        measured_at = poses
        status.shape_age_s = 0.0
        if self._shape_time_port is not None:
            shape_time = float(self._shape_time_port.Eval(context)[0])
            measured_at = self.poses_at(context, shape_time)
            status.shape_age_s = context.get_time() - shape_time
        memory = context.get_abstract_state(self._memory_index).get_value()
        correction = self._correction(memory, measured, measured_at, target)
        points = measured
        if self._shape_time_port is not None:  # The shape now: the measured one moved on.
            points = measured + (
                correction
                + diminishing_rigidity_jacobian(
                    measured.reshape(-1, 2), measured_at, self._segment_length, self._rigidity_decay
                )
            ) @ (poses - measured_at)
        jacobian = correction + diminishing_rigidity_jacobian(
            points.reshape(-1, 2), poses, self._segment_length, self._rigidity_decay
        )
        solution = self._problem.solve(
            points.reshape(-1, 2), target.reshape(-1, 2), jacobian, poses
        )
        command.SetFromVector(solution.step / self._period)
        status.solve_time_s = solution.solve_time_s
        status.success = float(solution.success)
        status.failed_solves += 0.0 if solution.success else 1.0
        status_vector.SetFromVector(status[:])
        state.get_mutable_abstract_state(self._memory_index).set_value(
            JacobianMemory(measured.copy(), measured_at.copy(), target.copy(), jacobian, correction)
        )
