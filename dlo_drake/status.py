"""Named views of the status vectors that systems pass to each other and to a run's summary.

A status port is a plain vector (Drake logs, exports and fixes vector ports); these views name
its entries, so a reader writes ``PlanStatus(port.Eval(context)).kappa`` rather than ``[0]``.
Each view is a `pydrake.common.containers.namedview`: it wraps the array without copying it
(writes through), and ``view[:]`` is the array again. A flag port (``done``,
``shape_valid``, ``fault``) is one entry, 1.0 set and 0.0 clear: `flag` encodes it and
`is_set` decodes it.
"""

import numpy as np
from pydrake.common.containers import namedview

# planner.plan_status: the current target kappa (1-based), K planned shapes, and the control
# iterations counted so far in the whole run.
PlanStatus = namedview("PlanStatus", ["kappa", "num_shapes", "iterations"])

# controller.solver_status: the last OCP solve's time (s), whether it succeeded (flag), how
# many solves failed so far, how many ticks were held without a valid shape, and the age of the
# shape the last solve started from (s: t - shape_time; 0 for a shape of now).
SolverStatus = namedview(
    "SolverStatus", ["solve_time_s", "success", "failed_solves", "held_ticks", "shape_age_s"]
)

# joint_limit_status of the simulated arms: joint-limit violations counted, the largest joint
# speed seen as a fraction of its limit, and the number of joint samples checked.
JointLimitStatus = namedview("JointLimitStatus", ["violations", "max_speed_fraction", "samples"])


def flag(value: bool) -> np.ndarray:
    """The one-entry vector of a flag port: [1.0] when `value`, else [0.0]."""
    return np.array([1.0 if value else 0.0])


def is_set(vector) -> bool:
    """Whether a flag port's vector (one entry, 1.0 or 0.0) is set."""
    return bool(vector[0] > 0.5)
