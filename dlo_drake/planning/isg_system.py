"""The planner as a Drake system: plans at start from the measured shape, then serves targets;
`retarget` re-plans to a new desired shape while the diagram runs."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from dlo_drake.planning.isg import generate_intermediary_shapes, number_of_shapes
from dlo_drake.planning.iteration_scheme import (
    Progress,
    SchemeSettings,
    advance,
    count_iteration,
    is_done,
    track_error,
)
from dlo_drake.status import PlanStatus, flag


@dataclasses.dataclass(frozen=True)
class Plan:
    """The planned shapes (K, N, 2) in m, the scheme's settings (its iteration budget depends
    on the plan) and how far the run has got through them."""

    shapes: np.ndarray
    settings: SchemeSettings
    progress: Progress

    def __post_init__(self):
        self.shapes.flags.writeable = False

    def __deepcopy__(self, memo):
        # Immutable (frozen, read-only array): Drake's state copies may share it.
        return self


class IntermediaryShapePlanner(LeafSystem):
    """Plans the intermediary shapes and outputs the target of each control iteration.

    At initialization it reads ``dlo_points`` (the settled initial shape, as the paper plans from
    the camera's first frame) and plans with ISG or a baseline. Every ``period`` seconds it counts
    one control iteration on the current target; the outputs depend on the current points, so
    that the controller at a tick already works on the target it advanced to. `retarget` plans
    anew, from the points measured then, to another desired shape (one running diagram can go on
    through a sequence of desired shapes).

    .. pydrake_system::

        name: IntermediaryShapePlanner
        input_ports:
        - dlo_points
        output_ports:
        - target_points
        - desired_points
        - done
        - plan_status
        - planned_shapes

    Ports: ``dlo_points`` and ``target_points``/``desired_points`` are [x1, y1, ...] in m (2N),
    ``desired_points`` the current plan's desired shape; ``done`` is a flag (dlo_drake.status),
    set once converged or out of iterations; ``plan_status`` is a `PlanStatus` [kappa (1-based),
    K, total iterations];
    ``planned_shapes`` (abstract) is the (K, N, 2) array of planned shapes in m, the last being
    the desired shape.

    Args:
        desired: the desired shape s planned to at initialization, (N, 2) in m.
        step: ISG step lambda in m.
        method: "isg", "linear" or "none".
        pivot: ISG pivot rule, "norm" or "y".
        period: the control period in s.
        intermediary_tolerance: see SchemeSettings, m.
        iterations_per_intermediary: see SchemeSettings.
        threshold: convergence threshold on e_mean, m.
        budget_per_shape: the iteration budget is this times K of the ISG plan (20 in the paper).
        stop: the stop rule on the final target, "threshold" or "settle" (SchemeSettings).
    """

    def __init__(
        self,
        desired: np.ndarray,
        *,
        step: float,
        method: str,
        pivot: str,
        period: float,
        intermediary_tolerance: float,
        iterations_per_intermediary: int,
        threshold: float,
        budget_per_shape: int,
        stop: str = "threshold",
    ):
        super().__init__()
        self._desired = np.array(desired, dtype=float)
        self._step = step
        self._method = method
        self._pivot = pivot
        self._intermediary_tolerance = intermediary_tolerance
        self._iterations_per_intermediary = iterations_per_intermediary
        self._threshold = threshold
        self._budget_per_shape = budget_per_shape
        self._stop = stop
        num_coordinates = self._desired.size
        self._points_port = self.DeclareVectorInputPort("dlo_points", num_coordinates)
        self._plan_index = self.DeclareAbstractState(
            AbstractValue.Make(
                Plan(self._desired[np.newaxis], self._scheme(budget_per_shape), Progress())
            )
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._make_plan)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._count_iteration)
        state_tickets = {self.all_state_ticket(), self._points_port.ticket()}
        # The target the loop works on now and whether it is done, computed once per context
        # change and shared by the outputs.
        self._current_entry = self.DeclareCacheEntry(
            description="current progress and done",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make((Progress(), False)).Clone,
                calc=lambda context, value: value.set_value(self._evaluate_current(context)),
            ),
            prerequisites_of_calc=state_tickets,
        )
        self.DeclareVectorOutputPort(
            "target_points", num_coordinates, self._calc_target, prerequisites_of_calc=state_tickets
        )
        self.DeclareVectorOutputPort(
            "desired_points",
            num_coordinates,
            lambda context, output: output.SetFromVector(self.plan(context).shapes[-1].reshape(-1)),
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)},
        )
        self.DeclareVectorOutputPort(
            "done", 1, self._calc_done, prerequisites_of_calc=state_tickets
        )
        self.DeclareVectorOutputPort(
            "plan_status",
            len(PlanStatus.get_fields()),
            self._calc_status,
            prerequisites_of_calc=state_tickets,
        )
        self.DeclareAbstractOutputPort(
            "planned_shapes",
            lambda: AbstractValue.Make(np.zeros((1, *self._desired.shape))),
            lambda context, output: output.set_value(self.plan(context).shapes),
            prerequisites_of_calc={self.abstract_state_ticket(self._plan_index)},
        )

    def plan(self, context) -> Plan:
        """The plan held in `context` (shapes and progress)."""
        return context.get_abstract_state(self._plan_index).get_value()

    def retarget(self, context, desired: np.ndarray) -> None:
        """Plan from the points measured in `context` (the planner's) to `desired` (N, 2) in m,
        with this planner's method and step, and start the plan's iteration scheme afresh
        (target 1, no iterations counted, a budget of `budget_per_shape` K of the new plan).

        Raises:
            ValueError: `desired` is not N finite points.
        """
        desired = np.array(desired, dtype=float)
        if desired.shape != self._desired.shape:
            raise ValueError(
                f"retarget: the desired shape must be {self._desired.shape[0]} [x, y] points, "
                f"got an array of shape {desired.shape}"
            )
        if not np.all(np.isfinite(desired)):
            raise ValueError("retarget: the desired shape has non-finite coordinates")
        context.get_mutable_abstract_state(self._plan_index).set_value(
            self._new_plan(self._points(context), desired)
        )

    def _points(self, context) -> np.ndarray:
        return self._points_port.Eval(context).reshape(-1, 2)

    def _scheme(self, iteration_budget: int) -> SchemeSettings:
        return SchemeSettings(
            intermediary_tolerance=self._intermediary_tolerance,
            iterations_per_intermediary=self._iterations_per_intermediary,
            threshold=self._threshold,
            iteration_budget=iteration_budget,
            stop=self._stop,
        )

    def _evaluate_current(self, context) -> tuple[Progress, bool]:
        plan = self.plan(context)
        points = self._points(context)
        progress = advance(plan.progress, plan.shapes, points, plan.settings)
        return progress, is_done(progress, plan.shapes, points, plan.settings)

    def _current(self, context) -> tuple[Plan, Progress, bool]:
        """The plan, the progress with the target of this tick, and whether the run is done."""
        progress, done = self._current_entry.Eval(context)
        return self.plan(context), progress, done

    def _new_plan(self, initial: np.ndarray, desired: np.ndarray) -> Plan:
        """The plan from `initial` to `desired` (N, 2), m, at its start."""
        shapes = generate_intermediary_shapes(
            initial, desired, self._step, self._method, self._pivot
        )
        isg_shapes = number_of_shapes(initial, desired, self._step, self._pivot)
        return Plan(shapes, self._scheme(self._budget_per_shape * isg_shapes), Progress())

    def _make_plan(self, context, state):
        state.get_mutable_abstract_state(self._plan_index).set_value(
            self._new_plan(self._points(context), self._desired)
        )

    def _count_iteration(self, context, state):
        plan, progress, done = self._current(context)
        if not done:
            progress = count_iteration(track_error(progress, plan.shapes, self._points(context)))
        state.get_mutable_abstract_state(self._plan_index).set_value(
            dataclasses.replace(plan, progress=progress)
        )

    def _calc_target(self, context, output: BasicVector):
        plan, progress, _ = self._current(context)
        output.SetFromVector(plan.shapes[progress.kappa].reshape(-1))

    def _calc_done(self, context, output: BasicVector):
        output.SetFromVector(flag(self._current(context)[2]))

    def _calc_status(self, context, output: BasicVector):
        plan, progress, _ = self._current(context)
        status = PlanStatus(np.zeros(len(PlanStatus.get_fields())))
        status.kappa = progress.kappa + 1
        status.num_shapes = len(plan.shapes)
        status.iterations = progress.total_iterations
        output.SetFromVector(status[:])
